"""The automatic-deburring notebook (issue 10 part 2, issue 7): the supervisor's state
diagram drawn from its tables, the §9.4 layer selection (a 1.20 mm peak: 450, 450, 300),
the whole process on a small wall (ramp step search §9.1 / Figure 9.3, the layer from the
peak, the cleaning pass §8.2), the force below the Table 8.3 limit with the states as
spans, the simulated after-scan's form error and the Appendix B form-error report
(§10.2). Its cells assert on what they compute (a failing assert fails the execution);
this test reads the executed outputs. Executed once per session: tests/test_notebooks.py
runs every notebook and caches it, which this test reuses (it executes the notebook
itself when run alone)."""
import re
import shutil

import pytest
# the explore notebooks' runner: reuses tests/test_notebooks.py's cached execution
from test_explore_notebooks import executed_outputs

NAME = "automatic_deburring.ipynb"


@pytest.mark.slow
def test_automatic_notebook_runs_the_process_and_reports_form_error():
    outputs, text = executed_outputs(NAME)
    # the state diagram: rendered by dot where it exists, else its graphviz text printed
    svgs = [o for o in outputs if "image/svg+xml" in o.get("data", {})]
    if shutil.which("dot"):
        assert len(svgs) == 2 and "drawn with dot: True" in text   # states, diagram
    else:
        assert "digraph supervisor" in text and "drawn with dot: False" in text
    assert "peak 1.20 mm, last layer free: [450, 450, 300] um" in text
    # the process on the 0.3 mm wall: completed, the search climbs 150 um per step (§9.1)
    # up the wall (0.3 mm high, the target 50 um below the base) to a 300 um peak: one layer
    assert "outcome: completed" in text
    steps = re.search(r"(\d+) ramp steps at y = .* levels above the target line \(um\): \[([^\]]+)\]", text)
    levels = [float(v) for v in steps.group(2).split()]
    assert levels == pytest.approx([150.0 * k for k in range(int(steps.group(1)))], abs=1e-6)
    peak = float(re.search(r"peak found: (\d+) um above the target line", text).group(1))
    assert peak == 150.0 * len(levels) == 300.0
    assert "-> layers [300] um" in text and "passes 3 (search, layer, cleaning)" in text
    assert re.search(r"collisions 0\b", text)
    # force while searching below the limit of a 150 um cut (Table 8.3 x 1.1), pushed against it
    searching, lim = map(float, re.search(r"while searching ([0-9.]+) N \(limit of a 150 um cut ([0-9.]+) N\)",
                                          text).groups())
    assert 0.5 * lim < searching <= lim
    # and every cutting sample below the limit the supervisor applied (its logged series)
    ratio = float(re.search(r"max force / applied limit while cutting ([0-9.]+)", text).group(1))
    assert 0.5 < ratio <= 1.0
    # the simulated after-scan: 7 positions every 0.5 mm on 3 mm, the deflected tool's
    # form error of the order of Table 8.1's (57-66.5 um at most; here below that)
    m = re.search(r"simulated after_scan.csv: form error \(btm - up\) after: n (\d+), max ([0-9.]+) um", text)
    assert int(m.group(1)) == 7 and 0.0 < float(m.group(2)) < 66.5
    # where the layer cut below the target line (at P_end), no deeper than the piezo gives
    # under the largest cutting force (F / stiffness)
    below, give = map(float, re.search(r"deepest ([0-9.]+) um below the target line .* the piezo gives "
                                       r"([0-9.]+) um", text).groups())
    assert below <= give
    # B.1's after-scan: max 16, mean 11.68 um, var 5.38 um^2 (tests/test_scan.py's hand check)
    assert re.search(r"appendix_b1_last_layer_150um.csv: form error \(btm - up\) after: n 31, "
                     r"max 16.00 um, mean 11.68 um, var 5.38 um\^2", text)
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 4   # forces with state spans, state timeline, surface, B.1 scan: inline
