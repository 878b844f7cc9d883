"""Shared pytest set-up: headless plots, and the repository root on sys.path."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")
