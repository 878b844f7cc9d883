"""Band share, settling and overshoot on constructed signals with known answers."""

import numpy as np
import pytest

from models.force_metrics import first_contact_time, in_band_fraction, reaction_metrics


def test_in_band_fraction_counts_only_contact():
    t = np.arange(0, 10, 0.001)
    fn = np.where(t < 2, 0.0, 10.0)  # out of contact for the first 2 s
    fn[(t >= 6) & (t < 8)] = 11.0  # 2 s out of band of 8 s in contact
    assert in_band_fraction(t, fn) == pytest.approx(6 / 8, abs=1e-3)  # exact count, 1 sample slack
    assert first_contact_time(t, fn) == pytest.approx(2.0, abs=1e-9)
    assert np.isnan(in_band_fraction(t, np.zeros_like(t)))


def test_reaction_metrics_first_order_return():
    # a 1.5 N burr at t0 = 1 s answered by a damped oscillation that undershoots the target
    t = np.arange(0, 6, 0.001)
    fn = np.full_like(t, 10.0)
    s = t >= 1
    x = t[s] - 1
    g = 1.5 * np.exp(-x / 0.4) * np.cos(2 * np.pi * x / 1.5)
    fn[s] = 10 + g
    m = reaction_metrics(t, fn, 1.0)
    assert m["peak_force_N"] == pytest.approx(11.5, abs=1e-3)
    # settled once g stays inside [-0.2, +0.5] (band 9.8-10.5 N): the last sample outside, +1
    outside = np.flatnonzero((g > 0.5) | (g < -0.2))
    assert m["settling_time_s"] == pytest.approx(x[outside[-1] + 1], abs=1e-9)
    assert m["overshoot_N"] == pytest.approx(-g.min(), abs=1e-9)  # undershoot below 10 N
    assert m["overshoot_N"] > 0.2  # 1.5 e^{-0.75/0.4} = 0.23 N at the first trough
    with pytest.raises(ValueError, match="window"):
        reaction_metrics(t, fn, 10.0)
