"""Single flattening pass (models/flattening_pass.py) against Tables 8.1 and 8.3."""
import math

import numpy as np
import pytest

from models import flattening_pass as fp
from models import grinding_force as gf

T1 = gf.table_8_1()


@pytest.fixture(scope="module")
def passes():
    return [fp.simulate_pass(d) for d in T1["depth"]]


def test_table_8_1_max_normal_force_and_form_error(passes):
    # Issue acceptance criterion: within 20 % (Table 8.3's own spread at 150 µm is
    # 7.0-9.0 N, i.e. about ±13 % around its mean, for conditions that should agree).
    for res, fn, err in zip(passes, T1["fn_max"], T1["form_error_max"]):
        assert res.fn_max == pytest.approx(fn, rel=0.20)
        assert res.form_error_max == pytest.approx(err, rel=0.20)


def test_pass_reaches_the_analytic_steady_state(passes):
    for res, d in zip(passes, T1["depth"]):
        ss = fp.steady_state(d, 0.2e-3, 30000 * gf.RPM)
        # Simulation and fixed point differ only by the 0.05 µm circle table and the
        # <= 25 nm bottom-cell offset: far below 0.1 %.
        assert res.fn[-1] == pytest.approx(ss.fn, rel=1e-3)
        assert res.depth[-1, 0] == pytest.approx(ss.d_up, abs=0.1e-6)
        assert res.depth[-1, 1] == pytest.approx(ss.d_btm, abs=0.1e-6)
        assert res.form_error_max == pytest.approx(ss.form_error, rel=1e-3)
        # No chatter: the last 500 ticks are steady (relative spread < 1e-4).
        assert np.ptp(res.fn[-500:]) < 1e-4 * ss.fn


def test_no_force_before_contact_and_removal_is_conserved(passes):
    res = passes[1]
    first = int(np.argmax(res.fn > 0))
    assert first > 0 and np.all(res.fn[:first] == 0.0)
    # The force rises continuously on entry: no jump larger than 2 % of steady state per tick.
    assert np.max(np.diff(res.fn)) < 0.02 * res.fn[-1]
    s = res.surface
    removed = float((1e-3 - s.heights).sum()) * s.dy
    assert res.removed[-1] == pytest.approx(removed, rel=1e-9)


def test_table_8_3_rms_with_the_pass_simulation():
    t3 = gf.table_8_3()
    errs = []
    for d, w, v, f in zip(t3["depth"], t3["omega"], t3["feed"], t3["f_max"]):
        res = fp.simulate_pass(d, v, w, travel=0.3e-3)  # steady within ~τ of the bottom entering
        errs.append(float(gf.DEFAULT_MODEL.resultant(res.fn_max)) / f - 1.0)
    assert math.sqrt(np.mean(np.square(errs))) <= 0.20  # issue acceptance criterion


def test_validation():
    with pytest.raises(ValueError, match="depth_cmd"):
        fp.simulate_pass(-1e-6)
    with pytest.raises(ValueError, match="feed"):
        fp.simulate_pass(1e-4, feed=0.0)
