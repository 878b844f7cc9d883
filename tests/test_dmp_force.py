"""Tests of the local force DMP (thesis §6.1.2, eq. 6.6-6.9) and its piezo set-point map."""
import json

import numpy as np
import pytest

from models.dmp_force import LocalForceDMP

K_CONTACT = 2e5      # N/m, synthetic contact stiffness (tool/workpiece), test assumption
F_SET = 10.0         # N, the thesis's set-point (§6.3)


def reaction(F0=11.5, T_r=0.12, surface=2e-6, duration=0.8, dt=1e-3):
    """A human-like reaction: Fn relaxes critically damped from F0 to F_SET; the piezo
    carries Fn / k plus the surface the hand compensates (amplitude ``surface`` m)."""
    t = np.arange(0.0, duration + dt / 2, dt)
    Fn = F_SET + (F0 - F_SET) * (1 + t / T_r) * np.exp(-t / T_r)
    p = 1e-4 + Fn / K_CONTACT + surface * np.sin(2 * np.pi * 1.5 * t)
    return t, Fn, p


def test_replays_force_and_piezo_motion_of_the_demo():
    t, Fn, p = reaction()
    m = LocalForceDMP().fit(t, Fn, p, F_set=F_SET)
    assert m.scale_mode == "goal"            # |F_set - Fn0| = 1.5 N = the whole amplitude
    tt, F, P = m.rollout()
    np.testing.assert_allclose(tt, t - t[0], atol=1e-12)
    # force: 30 bases on a smooth 0.8 s reaction; measured RMSE ~1e-4 N, bound 1e-2 N
    # (1e-3 of the 10 N set-point)
    assert np.sqrt(np.mean((F - Fn) ** 2)) < 1e-2
    # piezo motion relative to the start: bound 2 % of its 9.5 um peak-to-peak
    dp = p - p[0]
    assert np.sqrt(np.mean((P - dp) ** 2)) < 0.02 * np.ptp(dp)
    assert P[0] == pytest.approx(0.0, abs=1e-9 * np.ptp(dp))   # relative to the start


def test_piezo_gain_is_the_inverse_contact_stiffness_without_surface():
    t, Fn, p = reaction(surface=0.0)
    m = LocalForceDMP().fit(t, Fn, p)
    # dp = dFn / k exactly: least squares returns c_F = 1/k, c_z = 0 (rounding only)
    assert m.piezo_gain == pytest.approx(1 / K_CONTACT, rel=1e-6)
    assert abs(m.piezo_lead) < 1e-9 / K_CONTACT
    # from another start the command is the static map of the new correction
    tt, F, P = m.rollout(Fn0=8.0, n_steps=3 * m.dmp.n_steps)     # 3 tau to settle
    assert F[-1] == pytest.approx(F_SET, abs=1e-3)               # attractor F_set (eq. 6.6)
    assert P[-1] == pytest.approx((F_SET - 8.0) / K_CONTACT, rel=1e-3)


def test_reaction_scales_with_the_force_correction():
    t, Fn, p = reaction(F0=11.5)
    m = LocalForceDMP().fit(t, Fn, p)
    _, F1, _ = m.rollout()
    _, F2, _ = m.rollout(Fn0=F_SET + 2 * 1.5)      # twice the disturbance
    # eq. 6.9 scales f_F by (F_set - Fn0) and the system is linear: twice the deviation
    np.testing.assert_allclose(F2 - F_SET, 2 * (F1 - F_SET), atol=1e-9)


def test_start_at_the_set_point_does_not_blow_up():
    t, Fn, p = reaction()
    m = LocalForceDMP().fit(t, Fn, p)
    _, F, P = m.rollout(Fn0=F_SET)
    # "goal" mode: (F_set - Fn0) = 0 switches f_F off and the initial rate scales to 0
    np.testing.assert_allclose(F, F_SET, atol=1e-12)
    np.testing.assert_allclose(P, 0.0, atol=1e-15)


def test_demo_that_starts_near_the_set_point_uses_amplitude_scale():
    # a dip-and-recover reaction: Fn(0) = 10.02 N ~ F_set, 1.5 N excursion
    t = np.arange(0.0, 0.6005, 1e-3)
    Fn = 10.02 - 1.5 * np.sin(np.pi * t / 0.6) ** 2
    p = 1e-4 + Fn / K_CONTACT
    m = LocalForceDMP().fit(t, Fn, p, F_set=F_SET)
    assert m.scale_mode == "amplitude"       # |10 - 10.02| = 0.02 < 0.1 x 1.5 N
    _, F, P = m.rollout()
    assert np.sqrt(np.mean((F - Fn) ** 2)) < 1e-2        # replays it (bound as above)
    for F0 in (F_SET, 9.0):
        _, F, P = m.rollout(Fn0=F0)
        assert np.all(np.isfinite(F)) and np.all(np.isfinite(P))
        # the dip is replayed at its demo size: deviation from the line between
        # Fn0 and F_set stays within 1.2 x the 1.5 N demo excursion
        assert np.abs(F - F_SET).max() <= abs(F0 - F_SET) + 1.2 * 1.5
        assert np.abs(P).max() <= 1.2 * (abs(F0 - F_SET) + 1.5) / K_CONTACT


def test_constant_p_input_shifts_the_equilibrium_by_P_over_alpha_beta():
    t, Fn, p = reaction()
    m = LocalForceDMP(alpha=20.0).fit(t, Fn, p)
    P_in = 5.0                                    # N, the P term of eq. 6.6
    _, F, _ = m.rollout(p_input=lambda tt: np.full_like(tt, P_in), n_steps=4 * m.dmp.n_steps)
    # steady state of eq. 6.6 with f_F -> 0: alpha beta (F_set - Fn) + P = 0
    ab = m.dmp.alpha * m.dmp.beta
    assert F[-1] == pytest.approx(F_SET + P_in / ab, abs=1e-6)


def test_step_and_piezo_setpoint_match_rollout():
    t, Fn, p = reaction()
    m = LocalForceDMP().fit(t, Fn, p)
    _, F, P = m.rollout(Fn0=12.0)
    s = m.initial_state(Fn0=12.0)
    Fs, Ps = [s[1]], [m.piezo_setpoint(s)]
    for _ in range(len(F) - 1):
        s = m.step(s, m.dmp.dt)
        Fs.append(s[1])
        Ps.append(m.piezo_setpoint(s))
    # same RK4 recursion, stepwise vs filtered: float rounding only
    np.testing.assert_allclose(Fs, F, atol=1e-9)
    np.testing.assert_allclose(Ps, P, atol=1e-15)


def test_json_roundtrip():
    t, Fn, p = reaction()
    m = LocalForceDMP(n_bases=20).fit(t, Fn, p)
    m2 = LocalForceDMP.from_dict(json.loads(json.dumps(m.to_dict())))
    for a, b in zip(m.rollout(Fn0=9.0), m2.rollout(Fn0=9.0)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)   # rounding only


def test_bad_input_raises_clear_errors():
    t, Fn, p = reaction()
    p_bad = p.copy()
    p_bad[40] = np.nan
    with pytest.raises(ValueError, match="piezo_position contains NaN/inf .*index 40"):
        LocalForceDMP().fit(t, Fn, p_bad)
    with pytest.raises(ValueError, match="piezo_position has 10 samples"):
        LocalForceDMP().fit(t, Fn, p[:10])
    with pytest.raises(ValueError, match="F_set"):
        LocalForceDMP().fit(t, Fn, p, F_set=np.nan)
    with pytest.raises(ValueError, match="kind"):
        LocalForceDMP.from_dict({"kind": "DMP"})
