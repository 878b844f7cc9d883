"""Tests of the force-coupled ("modified") DMP of thesis §5.1 (eq. 5.1-5.2)."""
import json

import numpy as np
import pytest

from models.dmp import DMP
from models.dmp_coupled import ForceCoupledDMP
from models.dmp_fit import fit_dmp_parameters

FEED = 0.01      # m, feed travel of a synthetic pass
DEPTH = -2e-4    # m, depth change of the same pass
NOISE = 2e-7     # m, position noise (sub-micrometre, a precision cell; assumption)


def burr_force(t, rng, n_burrs=2):
    """Contact force (N): 3 N grinding base plus narrow burr peaks (8-15 ms, 4-8 N)."""
    T = t[-1]
    tc = np.sort(rng.uniform(0.25, 0.75, n_burrs)) * T
    amp = rng.uniform(4.0, 8.0, n_burrs)
    sig = rng.uniform(0.008, 0.015, n_burrs)
    return 3.0 + sum(a * np.exp(-((t - c) / w) ** 2) for a, c, w in zip(amp, tc, sig))


def expert_demo(seed, T=0.6, dt=1e-3, noise=NOISE):
    """A 2-D tool path (feed Y, depth Z) of an 'expert' whose internal model is eq. 5.1:
    alpha = 25, beta = 6.25, a smooth negative coupling r(x) on 5 bases: the feed slows
    (and the depth backs off) where the burr force rises.  Returns t, Y (N, 2) m, F (N,) N."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T + dt / 2, dt)
    F = burr_force(t, rng)
    m = ForceCoupledDMP(2, 5, alpha=25.0)
    m.y0, m.yd0 = np.zeros(2), np.zeros(2)
    m.goal = np.array([FEED, DEPTH])
    m.amplitude = np.abs(m.goal)
    m.scale_mode = ["goal", "goal"]
    m.tau, m.dt, m.n_steps = T, dt, t.size - 1
    m.weights = rng.uniform(-6.0, -2.0, (2, 5))
    _, Y, _, _ = m.rollout(F)
    return t, Y + noise * rng.standard_normal(Y.shape), F


def impedance_demo(seed, T=0.6, dt=1e-3):
    """A hand that follows a minimum-jerk plan through an impedance (4 Hz, zeta 0.7) while
    the burr force pushes it back (compliance 2e-4 m/N feed, 1e-5 m/N depth)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T + dt / 2, dt)
    F = burr_force(t, rng)
    s = t / T
    plan = np.c_[FEED, DEPTH] * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    plan_d = np.gradient(plan, t, axis=0)
    wn, zeta, comp = 2 * np.pi * 4, 0.7, np.array([2e-4, -1e-5])
    Y = np.zeros_like(plan)
    v = np.zeros(2)
    for k in range(t.size - 1):
        a = wn**2 * (plan[k] - Y[k] - comp * F[k]) + 2 * zeta * wn * (plan_d[k] - v)
        v = v + dt * a
        Y[k + 1] = Y[k] + dt * v
    return t, Y, F


PSO_KW = dict(n_bases=20, seed=0, n_particles=16, max_iter=30)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coupled_fit_error_does_not_exceed_standard_dmp(seed):
    t, Y, F = expert_demo(seed)
    std = fit_dmp_parameters(t, Y, "dmp", **PSO_KW)
    cpl = fit_dmp_parameters(t, Y, "coupled", force=F, **PSO_KW)
    # thesis §5.3: the modified DMP has the smaller MSE (feed 5.4e-5 vs 2.05e-3, depth
    # 1.03e-4 vs 1.22e-4).  Measured here (m^2): 1.0e-13 vs 2.1e-13, 1.2e-13 vs 2.0e-13,
    # 8.4e-14 vs 2.2e-12; the floor is the noise variance 4e-14.
    assert cpl.cost <= std.cost
    feed_std = np.mean((std.model.rollout()[1][:, 0] - Y[:, 0]) ** 2)
    feed_cpl = np.mean((cpl.model.rollout(F)[1][:, 0] - Y[:, 0]) ** 2)
    # as in the thesis the feed benefits most (measured ratios 3.1, 2.2, 44)
    assert feed_cpl < feed_std / 2


def test_pure_coupling_vs_baseline_on_impedance_demo():
    t, Y, F = impedance_demo(0)
    std = fit_dmp_parameters(t, Y, "dmp", **PSO_KW)
    base = fit_dmp_parameters(t, Y, "coupled", force=F, baseline=True, **PSO_KW)
    # a planned motion plus a force push-back needs f0(x) + F r(x) (the pure eq. 5.1 form
    # measured 1.6e-11 vs 1.35e-11 m^2 for the standard DMP here); with the baseline term
    # the model contains the standard DMP and resolves the burrs: measured 7.9e-14
    assert base.cost < std.cost / 5


def test_recovers_the_expert_on_noise_free_demo():
    t, Y, F = expert_demo(0, noise=0.0)
    m = ForceCoupledDMP(2, 30, alpha=25.0).fit(t, Y, F)
    _, Yr, _, _ = m.rollout(F)
    # true constants, 30 bases for a 5-basis r(x): RMSE < 1 % of the 0.2 mm depth move
    # and < 0.01 % of the 10 mm feed (measured 0.0014 um and 0.04 um)
    rmse = np.sqrt(np.mean((Yr - Y) ** 2, axis=0))
    assert rmse[0] < 1e-4 * FEED and rmse[1] < 1e-2 * abs(DEPTH)


def test_vanishing_force_is_handled():
    t, Y, F = expert_demo(1)
    F0 = F.copy()
    F0[: t.size // 2] = 0.0          # no contact in the first half
    m = ForceCoupledDMP(2, 20).fit(t, Y, F0)
    assert np.all(np.isfinite(m.weights))
    # kernels centred in the contact-free first half (phase x > x(T/2)) carry no data:
    # the ridge keeps them at ~0 instead of amplifying noise
    first_half = m.basis.centers > np.exp(-m.alpha_x * 0.5) + 0.05
    big = np.abs(m.weights).max()
    assert np.abs(m.weights[:, first_half]).max() < 1e-3 * big
    # no force at all: nothing to learn, the rollout is the plain spring to the goal
    m0 = ForceCoupledDMP(2, 20).fit(t, Y, np.zeros_like(F))
    np.testing.assert_array_equal(m0.weights, 0.0)
    _, Yr, _, _ = m0.rollout(lambda tt: np.zeros_like(tt), n_steps=3 * m0.n_steps)
    np.testing.assert_allclose(Yr[-1], Y[-1], atol=1e-9)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_step_matches_rollout(integrator):
    t, Y, F = expert_demo(0, T=0.3)
    m = ForceCoupledDMP(2, 15, integrator=integrator).fit(t, Y, F)
    Fc = 5.0 if integrator == "rk4" else F      # RK4 steps hold F: compare with constant F
    Fs = np.broadcast_to(Fc, t.shape)
    _, Yr, _, _ = m.rollout(Fs)
    s = m.initial_state()
    ys = [s[1:3]]
    for k in range(t.size - 1):
        s = m.step(s, m.dt, force=Fs[k])
        ys.append(s[1:3])
    np.testing.assert_allclose(np.array(ys), Yr, atol=1e-12)   # same recursion, rounding


def test_callable_force_and_json_roundtrip():
    t, Y, F = expert_demo(2, T=0.3)
    m = ForceCoupledDMP(2, 15, baseline=True).fit(t, Y, F)
    m2 = ForceCoupledDMP.from_dict(json.loads(json.dumps(m.to_dict())))
    f = lambda tt: 3.0 + 2.0 * np.sin(20 * tt)
    a, b = m.rollout(f), m2.rollout(f)
    for u, v in zip(a, b):
        np.testing.assert_allclose(u, v, rtol=1e-9, atol=1e-15)   # rounding only
    assert m2.baseline and m2.kind == "ForceCoupledDMP"
    assert not np.allclose(a[1], m.rollout(np.full(t.size, 3.0))[1])   # the force acts


def test_errors_name_the_force():
    t, Y, F = expert_demo(0, T=0.2)
    with pytest.raises(ValueError, match="force is required"):
        ForceCoupledDMP(2).fit(t, Y)
    with pytest.raises(ValueError, match="force must have 201 samples"):
        ForceCoupledDMP(2).fit(t, Y, F[:-1])
    Fb = F.copy()
    Fb[3] = np.inf
    with pytest.raises(ValueError, match="force contains NaN/inf"):
        ForceCoupledDMP(2).fit(t, Y, Fb)
    with pytest.raises(ValueError, match="method='ls' only"):
        ForceCoupledDMP(2, method="lwr")
    with pytest.raises(ValueError, match="kind"):
        ForceCoupledDMP.from_dict(DMP(1).to_dict())
