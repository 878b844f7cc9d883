"""The learning notebook (issue 10): a DMP fitted to a minimum-jerk demonstration and rolled
out to a new goal (thesis eq. 4.1-4.7), force reactions (eq. 6.6-6.9) learnt into a DMP
database and the best reaction for a disturbance rolled out (§6.3). Its cells assert on
what they compute (a failing assert fails the execution); this test reads the executed
outputs. Executed once per session: tests/test_notebooks.py runs every notebook and caches
it, which this test reuses (it executes the notebook itself when run alone)."""
import re

import pytest
# the explore notebooks' runner: reuses tests/test_notebooks.py's cached execution
from test_explore_notebooks import executed_outputs

NAME = "learning_dmps.ipynb"


def test_learning_notebook_fits_stores_and_queries_dmps_inline():
    outputs, text = executed_outputs(NAME)
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 1            # plotted inline (%matplotlib inline), not to a file
    # what the cells printed agrees with what they assert
    assert float(re.search(r"reproduction RMSE: ([0-9.]+) µm", text).group(1)) < 10.0
    assert float(re.search(r"new goal: ([0-9.]+) µm", text).group(1)) < 100.0
    assert re.search(r"6 reactions stored", text)
    m = re.search(r"query \+1\.70 N -> DMP \d+ \(LocalForceDMP\): disturbance ([+-][0-9.]+) N", text)
    assert m and abs(float(m.group(1)) - 1.7) <= 0.5      # the database's 0.5 N tolerance
    # the stored reaction replays with its stored eq. 4.14 MSE, below (0.07 N)^2
    got, stored = map(float, re.search(r"MSE ([0-9.e+-]+) N\^2 \(stored ([0-9.e+-]+) N\^2\)", text).groups())
    assert got == pytest.approx(stored, rel=0.01) and got < 0.07 ** 2
