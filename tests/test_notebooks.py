"""Notebooks run top to bottom in a Jupyter kernel (nbclient) and compute what they say:
their cells assert on the physics (the cell tour: ports per device, the §6.3 band held,
the form error near Table 8.1's), and the test reads the executed outputs: the figures
printed and the plots shown inline (importing the package forces no backend)."""

import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _execute(path):
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    return nb


def _text(nb):
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.outputs if o.output_type == "stream")


_CACHE = {}


def executed(path):
    if path not in _CACHE:
        _CACHE[path] = _execute(path)  # a failing assert in a cell raises CellExecutionError
    return _CACHE[path]


#: notebooks whose execution takes over ~20 s on the project's 2-core machine
SLOW = {"automatic_deburring.ipynb"}


@pytest.mark.parametrize("path", [pytest.param(p, id=p.name, marks=[pytest.mark.slow] if p.name in SLOW else [])
                                  for p in NOTEBOOKS])
def test_notebook_runs_and_its_checks_hold(path):
    nb = executed(path)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    assert all(c.execution_count for c in nb.cells if c.cell_type == "code")


def test_cell_tour_computes_what_it_says():
    nb = executed(ROOT / "notebooks" / "cell_tour.ipynb")
    text = _text(nb)
    share = float(re.search(r"in band after 2 s: ([0-9.]+)", text).group(1))
    fe = float(re.search(r"max form error \(µm\): ([0-9.]+)", text).group(1))
    deep = [float(v) for v in re.search(r"deepest cut per line \(µm\): \[([^\]]+)\]", text).group(1).split()]
    assert 0.5 < share <= 1.0
    assert fe == pytest.approx(57.4, rel=0.08)                 # Table 8.1 at ~10 N
    assert deep[0] - deep[1] == pytest.approx(fe, rel=0.1)    # the tilt cuts 'up' deeper
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if "image/png" in o.get("data", {})]
    assert len(images) == 1   # the force plot, shown inline: no backend forced on import
    # the F/T sensor swapped for !NetFtRdt on the Net F/T emulator: the same exported
    # ports, the wrench set on the emulator read back within one count, the stream stopped
    assert "ft_sensor built by NetFtSensor instead of FtSensor" in text
    assert "the same names and sizes as the simulated build: True" in text
    counts = float(re.search(r"max \|read - set\| in counts: ([0-9.]+)", text).group(1))
    assert counts <= 1.0 and "stream stopped: True" in text
