"""Laser scans of the workpiece in the Appendix B format (thesis §8.2, §10.2, Appendix B).

The thesis scans the surface "in 30 sections in Y-direction and two different
X-directions" (§10.2.1): Appendix B lists 31 positions every 0.5 mm (0-15 mm) with the
heights of both scan lines before (``zb_up``, ``zb_btm``) and after (``za_up``,
``za_btm``) the process, in mm with 3 decimals. A file here has the same columns::

    # comment lines
    y_pos_mm,zb_up_mm,zb_btm_mm,za_up_mm,za_btm_mm
    0,1.126,1.147,1.084,1.093

:func:`read_scan` also takes a single profile (``y_pos_mm`` plus two height columns in
mm, the ``deburr run --profile`` format): it becomes the "after" lines. The form error is
``za_btm - za_up`` at each position (models/form_error.py conventions). It is the one
reader of this layout: ``diagrams.profiles.load_profile_csv``,
``models.surface.TwoLineSurface.from_csv`` and ``models.surface.load_appendix_b`` are
built on it (:attr:`Scan.profile`, :attr:`Scan.lines`).

:func:`scan_from_surface` samples a simulated :class:`~models.surface.TwoLineSurface` the
way the thesis's scan does: at the scan positions (point samples of both lines, linear
between the 10 µm grid cells), rounded to the scanner's reported resolution (1 µm, the
3 decimals in mm of Appendix B).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.form_error import FormErrorStats, form_error_stats
from models.surface import TwoLineSurface

#: Appendix B: 31 positions every 0.5 mm.
N_POSITIONS = 31
SPACING = 0.5e-3  # m
RESOLUTION = 1e-6  # m, Appendix B reports heights in mm with 3 decimals
COLUMNS = ("y_pos_mm", "zb_up_mm", "zb_btm_mm", "za_up_mm", "za_btm_mm")


class ScanError(ValueError):
    """A scan file is malformed; the message names the file and the line."""


@dataclass(frozen=True)
class Scan:
    """Heights (m) of both scan lines at positions ``y`` (m, strictly increasing).

    ``after``: (2, n) rows up, btm. ``before``: (2, n) or None. ``lines``: the file line
    of each position (:func:`read_scan`) or None.
    """

    y: np.ndarray
    after: np.ndarray
    before: np.ndarray | None = None
    lines: tuple[int, ...] | None = None

    def __post_init__(self):
        y = np.asarray(self.y, float)
        if y.ndim != 1 or y.size < 1:
            raise ValueError("scan positions y must be a non-empty 1-D array (m)")
        for name in ("after", "before"):
            a = getattr(self, name)
            if a is None:
                continue
            a = np.asarray(a, float)
            if a.shape != (2, y.size):
                raise ValueError(f"scan {name} must have shape (2, {y.size}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"scan {name} heights must be finite")
        if not np.all(np.isfinite(y)) or np.any(np.diff(y) <= 0):
            raise ValueError("scan positions y must be finite and strictly increasing")
        if self.lines is not None and len(self.lines) != y.size:
            raise ValueError(f"scan lines must number one per position ({y.size}), "
                             f"got {len(self.lines)}")

    @property
    def profile(self) -> np.ndarray:
        """(2, n) the surface as first scanned: the ``before`` lines if the scan has them
        (an Appendix B file), else the ``after`` lines (a single profile)."""
        return self.after if self.before is None else self.before

    @property
    def n(self) -> int:
        return int(np.asarray(self.y).size)

    def form_error(self, which: str = "after") -> FormErrorStats:
        """Statistics of ``h_btm - h_up`` of the ``after`` (or ``before``) lines."""
        h = self.after if which == "after" else self.before
        if h is None:
            raise ValueError(f"this scan has no {which!r} lines")
        return form_error_stats(h[0], h[1])


def form_error_summary(stats: FormErrorStats) -> dict:
    """``n``, ``max_um``, ``mean_um``, ``var_um2`` of a form error (the report keys)."""
    u = stats.in_um()
    # rounded to 1e-6 µm: the scan's own resolution is 1 µm, more digits are float noise
    return {"n": int(u["n"]), "max_um": round(float(u["max"]), 6),
            "mean_um": round(float(u["mean"]), 6), "var_um2": round(float(u["var"]), 6)}


# --------------------------------------------------------------------------- files
def read_csv_lines(path, error: type[ValueError] = ValueError) -> list[tuple[int, list[str]]]:
    """The non-blank, non-``#`` lines of a CSV file as ``(file line number, fields)``
    (fields stripped). ``error`` (one line naming the file) if it cannot be read or is
    not text. The one CSV lexer of the models' data files (scans, profiles, thesis tables)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text (CSV) file") from None
    return [(k, [f.strip() for f in next(csv.reader([line]))])
            for k, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]


def read_scan(path, up: str | None = None, btm: str | None = None, *,
              min_rows: int = 1) -> Scan:
    """Read a scan in the Appendix B format (module docstring) or a single profile.

    Columns: all of :data:`COLUMNS` (before and after lines); else ``y_pos_mm`` plus
    exactly two height columns in mm (``*_mm``), read as the ``after`` lines; ``up`` and
    ``btm`` name the two height columns to read instead (a single profile). The scan
    keeps the file line of each position (:attr:`Scan.lines`). Raises
    :class:`ScanError`, one line naming the file, the line and what was expected, for an
    unreadable, empty or binary file, a header without the columns, a row with another
    number of fields than the header, a value that is not a finite number, positions
    that do not increase strictly, or fewer than ``min_rows`` data lines.
    """
    path = Path(path)
    lines = read_csv_lines(path, ScanError)
    if not lines:
        raise ScanError(f"{path}: empty (expected a header line {','.join(COLUMNS)} "
                        f"or y_pos_mm plus two height columns in mm)")
    header_line, header = lines[0]
    if "y_pos_mm" not in header:
        raise ScanError(f"{path} line {header_line}: the header needs a 'y_pos_mm' column "
                        f"(positions in mm); it has {header}")
    if up is not None or btm is not None:
        heights = [h for h in header if h.endswith("_mm") and h != "y_pos_mm"]
        chosen = [up if up is not None else next((h for h in heights if h != btm), "<up>_mm"),
                  btm if btm is not None else next((h for h in heights if h != up), "<btm>_mm")]
        for name in chosen:
            if name not in header:
                raise ScanError(f"{path} line {header_line}: height column {name!r} missing; "
                                f"columns are {header}")
        use = ["y_pos_mm"] + chosen
    elif all(c in header for c in COLUMNS):
        use = list(COLUMNS)
    else:
        heights = [h for h in header if h.endswith("_mm") and h != "y_pos_mm"]
        if len(heights) != 2:
            raise ScanError(f"{path} line {header_line}: expected the columns {','.join(COLUMNS)} "
                            f"or y_pos_mm plus two height columns in mm; it has {header}")
        use = ["y_pos_mm"] + heights
    idx = [header.index(c) for c in use]
    rows = []
    for k, fields in lines[1:]:
        where = f"{path} line {k}"
        if len(fields) != len(header):
            raise ScanError(f"{where}: {len(fields)} fields, expected {len(header)} like the "
                            f"header (line {header_line})")
        vals = []
        for i, c in zip(idx, use):
            if fields[i] == "":
                raise ScanError(f"{where}: no value in column {c!r} (expected a number in mm)")
            try:
                v = float(fields[i])
            except ValueError:
                raise ScanError(f"{where}: {c} = {fields[i]!r} is not a number") from None
            if not math.isfinite(v):
                raise ScanError(f"{where}: {c} = {fields[i]!r} is not a finite number")
            vals.append(v)
        if rows and not vals[0] > rows[-1][1][0]:
            raise ScanError(f"{where}: y_pos_mm = {vals[0]:g} does not increase "
                            f"(previous {rows[-1][1][0]:g} mm)")
        rows.append((k, vals))
    if len(rows) < min_rows:
        raise ScanError(f"{path}: needs at least {min_rows} data line{'s' if min_rows > 1 else ''} "
                        f"after the header (line {header_line}), has {len(rows)}")
    a = np.array([v for _, v in rows]).T * 1e-3
    at = tuple(k for k, _ in rows)
    if len(use) == 5:
        return Scan(a[0], a[3:5], a[1:3], lines=at)
    return Scan(a[0], a[1:3], None, lines=at)


def write_scan(path, scan: Scan, comment: str = "") -> None:
    """Write ``scan`` in the Appendix B format (mm, 3 decimals like the thesis; a scan
    without ``before`` lines repeats the ``after`` lines there, and says so)."""
    before = scan.before
    lines = ["# Surface scan in the format of thesis Appendix B; heights in mm",
             "# zb_* = before, za_* = after; *_up and *_btm are the two scan lines"]
    if before is None:
        before = scan.after
        lines.append("# no 'before' scan: zb_* repeat za_*")
    if comment:
        lines += [f"# {c}" for c in comment.splitlines()]
    lines.append(",".join(COLUMNS))
    for i in range(scan.n):
        vals = [scan.y[i], before[0, i], before[1, i], scan.after[0, i], scan.after[1, i]]
        lines.append(",".join(_mm(v) for v in vals))
    Path(path).write_text("\n".join(lines) + "\n")


def _mm(v: float) -> str:
    s = f"{v * 1e3:.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


# ------------------------------------------------------------------------ sampling
def scan_positions(y0_m: float, n: int = N_POSITIONS, spacing_m: float = SPACING) -> np.ndarray:
    """``y0 + i·spacing``, i = 0..n-1 (m)."""
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"n (scan positions) must be an integer >= 1, got {n!r}")
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise ValueError(f"spacing_m must be > 0 m, got {spacing_m!r}")
    if not math.isfinite(y0_m):
        raise ValueError(f"y0_m must be finite (m), got {y0_m!r}")
    return y0_m + spacing_m * np.arange(n)


def scan_from_surface(surface: TwoLineSurface, y0_m: float, n: int = N_POSITIONS,
                      spacing_m: float = SPACING, before: TwoLineSurface | None = None,
                      resolution_m: float = RESOLUTION, line_scatter_m=None,
                      rng: np.random.Generator | None = None) -> Scan:
    """Scan ``surface`` (the "after" lines; ``before`` optionally) at ``n`` positions
    from ``y0_m`` every ``spacing_m`` (m, workpiece frame), rounded to ``resolution_m``
    (0 = no rounding).

    ``line_scatter_m``: std (m, scalar or one per position) of the form-error scatter the
    1 kHz simulation does not resolve (models/process_variability.py,
    :meth:`~models.process_variability.ProcessVariability.line_scatter`): half of a
    standard normal draw from ``rng`` is added to the btm line and half taken from the up
    line at each position. None: no scatter.
    """
    y = scan_positions(y0_m, n, spacing_m)
    after = surface.resample_at(y)
    if line_scatter_m is not None:
        if rng is None:
            raise ValueError("line_scatter_m needs a seeded rng (numpy Generator)")
        s = np.broadcast_to(np.asarray(line_scatter_m, float), y.shape)
        if not np.all(np.isfinite(s)) or np.any(s < 0):
            raise ValueError("line_scatter_m must be finite and >= 0 (m)")
        e = s * rng.standard_normal(y.size)
        after = after + np.stack([-0.5 * e, 0.5 * e])
    b = before.resample_at(y) if before is not None else None
    if resolution_m:
        if not (math.isfinite(resolution_m) and resolution_m > 0):
            raise ValueError(f"resolution_m must be >= 0 m, got {resolution_m!r}")
        after = np.round(after / resolution_m) * resolution_m
        if b is not None:
            b = np.round(b / resolution_m) * resolution_m
    return Scan(y, after, b)
