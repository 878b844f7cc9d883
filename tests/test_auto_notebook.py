"""The automatic-deburring notebook (issue 10 part 2, issue 7): the supervisor's state
diagram drawn from its tables, the §9.4 layer selection, the ramp step search on a wall
(§9.1, Figure 9.3) finding a 1.20 mm peak and selecting 450, 450, 300 µm, the force below
the Table 8.3 limit with the states as spans, and the Appendix B form-error report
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
def test_automatic_notebook_searches_selects_layers_and_reports_form_error():
    outputs, text = executed_outputs(NAME)
    # the state diagram: rendered by dot where it exists, else its graphviz text printed
    svgs = [o for o in outputs if "image/svg+xml" in o.get("data", {})]
    if shutil.which("dot"):
        assert len(svgs) == 2 and "drawn with dot: True" in text   # states, diagram
    else:
        assert "digraph supervisor" in text and "drawn with dot: False" in text
    assert "peak 1.20 mm, last layer free: [450, 450, 300] um" in text
    # the search on the wall: 8 steps of 150 um up (§9.5), the peak and the selection (§9.4)
    assert re.search(r"^8 ramp steps at y =", text, re.M)
    levels = [float(v) for v in re.search(r"levels above the target line \(um\): \[([^\]]+)\]",
                                          text).group(1).split()]
    assert levels == pytest.approx([0, 150, 300, 450, 600, 750, 900, 1050], abs=1e-6)
    assert "peak found: 1200 um above the target line -> layers [450, 450, 300] um" in text
    # the force stayed below the limit of a 150 um cut (Table 8.3 x 1.1)
    peak_f, lim = map(float, re.search(r"max estimated resultant ([0-9.]+) N .*limit of a 150 um cut "
                                       r"([0-9.]+) N", text).groups())
    assert 0.5 * lim < peak_f <= lim      # the search did push against it
    # B.1's after-scan: max 16, mean 11.68 um, var 5.38 um^2 (tests/test_scan.py's hand check)
    assert re.search(r"appendix_b1_last_layer_150um.csv: form error \(btm - up\) after: n 31, "
                     r"max 16.00 um, mean 11.68 um, var 5.38 um\^2", text)
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 3   # forces with state spans, state timeline, B.1 scan: inline
