"""The explore notebooks (issue 10) run top to bottom in a Jupyter kernel; each asserts on
what it computes in its cells (a failing assert fails the execution). They are executed
once per session: tests/test_notebooks.py runs every notebook and caches the executed
one, which these tests reuse (they execute it themselves when run alone)."""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ["teleop_participants.ipynb", "view_and_sweep.ipynb"]


def _executed(name):
    shared = sys.modules.get("test_notebooks")
    if shared is not None and hasattr(shared, "executed"):
        for path in shared.NOTEBOOKS:
            if path.name == name:
                return shared.executed(path)
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(ROOT / "notebooks" / name, as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    return nb


def executed_outputs(name):
    """(outputs, stream text) of the executed notebook ``name`` once no cell failed and
    every code cell ran (the shared checks of the notebook tests)."""
    pytest.importorskip("ipykernel")
    nb = _executed(name)
    outputs = _outputs(nb)
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert all(c.execution_count for c in nb.cells if c.cell_type == "code")
    return outputs, _stream(nb)


def _outputs(nb):
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def _stream(nb):
    return "".join(o.get("text", "") for o in _outputs(nb) if o.get("output_type") == "stream")


@pytest.mark.slow
def test_teleop_participants_compares_three_operators_inline():
    pytest.importorskip("ipykernel")
    nb = _executed("teleop_participants.ipynb")
    assert not [o for o in _outputs(nb) if o.get("output_type") == "error"]
    text = _stream(nb)
    for name in ("p1", "p2", "p3"):
        assert f"{name}: crossover" in text and f"{name}: completed" in text
    assert any("image/png" in o.get("data", {}) for o in _outputs(nb))  # plotted inline


@pytest.mark.slow
def test_view_and_sweep_writes_a_replay_and_resumes_its_sweep():
    pytest.importorskip("ipykernel")
    pytest.importorskip("dask")
    nb = _executed("view_and_sweep.ipynb")
    assert not [o for o in _outputs(nb) if o.get("output_type") == "error"]
    text = _stream(nb)
    assert "replay.html" in text and "4 runs, 0 failed" in text
    assert any("image/png" in o.get("data", {}) for o in _outputs(nb))
