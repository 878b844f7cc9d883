"""Every code block of README.md runs as written (issue 6 §4).

Python blocks run from the repository root, in a fresh interpreter each. Shell blocks run
with ``bash -e`` in a scratch folder, with ``deburr`` a shim for ``python -m diagrams.cli``
of this checkout that adds ``--duration`` to ``deburr run`` (``README_TEST_DURATION_S``,
default 2 s) and ``deburr demos`` (6 s: the demonstrations' first burr is 2.5 s after
first contact, so shorter runs learn nothing) when the block gives none; an automatic
process cut short by that duration (outcome ``incomplete``, exit 1) passes. Only ``pip
install`` (the test runs in the installed environment) and ``python -m pytest`` (this very
suite) are skipped. The shell blocks run in order in one folder, as a reader would.
"""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from diagrams.cli import DEFAULT_SCENARIO

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DURATION_S = os.environ.get("README_TEST_DURATION_S", "2")
DEMOS_DURATION_S = "6"
SKIP = (re.compile(r"^pip install\b"), re.compile(r"^python -m pytest\b"))

SHIM = f"""#!{sys.executable}
import json, re, subprocess, sys
from pathlib import Path
args = sys.argv[1:]
sub = args[0] if args else ""
if "--duration" not in args and sub in ("run", "demos"):
    args += ["--duration", "{DURATION_S}" if sub == "run" else "{DEMOS_DURATION_S}"]
res = subprocess.run([sys.executable, "-m", "diagrams.cli", *args], stdout=subprocess.PIPE,
                     text=True)
sys.stdout.write(res.stdout)
code = res.returncode
found = re.search(r"^outputs in (.+?)/? \\(", res.stdout, re.M)
if code == 1 and sub == "run" and found:
    # an automatic process cut short by the test's own --duration is "incomplete"
    # (exit 1), not a failure of the block
    try:
        outcome = json.loads((Path(found.group(1)) / "summary.json").read_text())["outcome"]
    except (OSError, ValueError, KeyError):
        outcome = ""
    if outcome.startswith("incomplete: still in"):
        code = 0
sys.exit(code)
"""


def blocks(lang):
    """(first line number, code) of every fenced block of ``lang`` in the README."""
    out, lines = [], README.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == f"```{lang}":
            j = i + 1
            while lines[j].strip() != "```":
                j += 1
            out.append((i + 2, "\n".join(lines[i + 1:j])))
            i = j
        i += 1
    return out


def shell_commands(code):
    """The block's commands without the skipped ones (``a && b`` split, as bash would)."""
    kept = []
    for line in code.splitlines():
        parts = [p.strip() for p in line.split("&&") if p.strip()]
        parts = [p for p in parts if not any(rx.match(p) for rx in SKIP)]
        if parts:
            kept.append(" && ".join(parts))
    return kept


def test_readme_has_the_blocks_this_test_runs():
    assert len(blocks("python")) >= 1 and len(blocks("bash")) >= 3
    assert shell_commands("pip install -e . && deburr run") == ["deburr run"]
    assert shell_commands("pip install -e '.[test]' && python -m pytest -q") == []


@pytest.mark.parametrize("line, code", blocks("python"), ids=lambda v: f"line{v}" if isinstance(v, int) else "")
def test_python_block_runs(line, code):
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=600, env={**os.environ, "MPLBACKEND": "Agg",
                                           "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, f"README.md line {line}:\n{res.stderr[-3000:]}"


@pytest.mark.slow
def test_shell_blocks_run_in_order(tmp_path):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    shim = bindir / "deburr"
    shim.write_text(SHIM)
    shim.chmod(0o755)
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ['PATH']}",
           "PYTHONPATH": str(ROOT)}
    for line, code in blocks("bash"):
        script = "\n".join(shell_commands(code))
        if not script:
            continue
        res = subprocess.run(["bash", "-e", "-c", script], cwd=work, capture_output=True,
                             text=True, timeout=1200, env=env)
        assert res.returncode == 0, f"README.md line {line}: {script}\n{res.stderr[-3000:]}"
    # what the blocks promise: the default run, the demonstrations' database, the three
    # burr runs and their comparison
    first = json.loads((work / f"out/{DEFAULT_SCENARIO}/summary.json").read_text())
    assert first["kind"] == "auto" and first["outcome"].startswith("incomplete: still in")
    assert (work / "out/demos/reactions.sqlite").is_file()
    rows = json.loads((work / "out/compare/comparison.json").read_text())
    assert [r["kind"] for r in rows] == ["force_dmp", "force_pi", "teleop"]
    assert all(r["outcome"] == "completed" for r in rows)
