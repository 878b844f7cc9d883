"""Form error statistics (models/form_error.py) on Appendix B and on surfaces."""
import csv

import numpy as np
import pytest

from models import form_error as fe
from models.surface import DATA, APPENDIX_B_FILES, TwoLineSurface


def _raw(fig):
    # Independent reading of the CSV (csv module, mm).
    with open(DATA / APPENDIX_B_FILES[fig]) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head, data = rows[0], np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(head)}


@pytest.mark.parametrize("fig", [1, 2, 3])
def test_appendix_b_statistics_match_hand_computation(fig):
    raw = _raw(fig)
    e_um = (raw["za_btm_mm"] - raw["za_up_mm"]) * 1000.0
    st = fe.appendix_b_form_error(fig).in_um()
    assert st["n"] == 31
    assert st["max"] == pytest.approx(np.max(np.abs(e_um)), abs=1e-9)
    assert st["mean"] == pytest.approx(np.mean(e_um), abs=1e-9)
    assert st["var"] == pytest.approx(np.var(e_um), abs=1e-7)


def test_appendix_b_values():
    # Hand values read off the CSV (µm): za_btm - za_up ranges B1 5..16, B2 24..36, B3 17..40.
    assert fe.appendix_b_form_error(1).max == pytest.approx(16e-6, abs=1e-12)
    assert fe.appendix_b_form_error(2).max == pytest.approx(36e-6, abs=1e-12)
    assert fe.appendix_b_form_error(3).max == pytest.approx(40e-6, abs=1e-12)
    # The "after" form error is smaller than the ~Table 8.1 single-pass values (57-66.5 µm).
    for fig in (1, 2, 3):
        assert fe.appendix_b_form_error(fig).max < 57e-6


def test_region_restriction_and_signed_values():
    y = np.linspace(0, 1e-3, 11)
    hu = np.zeros(11)
    hb = np.linspace(-2e-6, 8e-6, 11)
    st = fe.form_error_stats(hu, hb)
    assert st.max == pytest.approx(8e-6) and st.min_signed == pytest.approx(-2e-6)
    sub = fe.form_error_stats(hu, hb, y, region=(0.0, 0.2e-3))
    assert sub.n == 3 and sub.max == pytest.approx(2e-6)  # max is of |e|
    assert sub.max_signed == pytest.approx(0.0, abs=1e-18)


def test_surface_statistics_on_grid_and_resampled():
    s = TwoLineSurface.flat(2e-3, 1e-3)
    h = s.heights.copy()
    h[1] += 30e-6
    s.set_heights(h)
    st = fe.surface_form_error(s, y_positions=np.arange(0, 2.01e-3, 0.5e-3))
    assert st.n == 5 and st.mean == pytest.approx(30e-6) and st.var == pytest.approx(0.0, abs=1e-24)
    assert fe.surface_form_error(s, region=(0.5e-3, 1e-3)).n == 51


def test_errors():
    with pytest.raises(ValueError, match="region"):
        fe.form_error_stats([0, 1], [0, 1], [0, 1], region=(5, 6))
    with pytest.raises(ValueError, match="equal length"):
        fe.form_error_stats([0, 1], [0])
    with pytest.raises(ValueError, match="which"):
        fe.appendix_b_form_error(1, which="during")
    with pytest.raises(ValueError, match="figure"):
        fe.appendix_b_form_error(4)
