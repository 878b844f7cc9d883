"""Tests of systems/force_pi.py: the baseline PI force controller (Drake primitives)."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (Adder, Gain, LinearSystem, LogVectorOutput,
                                        Saturation, TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from models.force_metrics import in_band_fraction, reaction_metrics
from systems.force_pi import make_force_pi, pi_gains_for_plant

H = 1e-3            # s, the thesis's 1 kHz (§6.2)
K = 27e3            # N/m, contact near 10 N (brief: 25-30 N per mm of piezo travel)
F_BW = 20.0         # Hz, piezo closed-loop bandwidth (field notes §3: 10-50 Hz)
SURFACE0 = 4e-4     # m, piezo position where contact starts (test assumption)


def _plant(b, steps, k=K, bw=F_BW, p0=SURFACE0 + 10.0 / K, T=10.0):
    """Test plant of C++ primitives: first-order piezo lag (ZOH-exact), contact start
    ``surface`` stepping by -dF/k at each (t, dF) of ``steps`` (a burr of +dF N), and
    Fn = k max(0, p - surface).  Returns (setpoint input, Fn output, piezo output)."""
    a = 1.0 - math.exp(-2 * math.pi * bw * H)
    lag = b.AddSystem(LinearSystem([[1 - a]], [[a]], [[1.0]], [[0.0]], H))
    lag.configure_default_state([p0])
    times = [0.0] + [s[0] for s in steps] + [T]
    heights = SURFACE0 - np.cumsum([0.0] + [s[1] for s in steps]) / k
    heights = np.append(heights, heights[-1])
    surf = b.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, heights[None, :])))
    neg = b.AddSystem(Gain(-1.0, 1))
    gap = b.AddSystem(Adder(2, 1))
    stiff = b.AddSystem(Gain(k, 1))
    contact = b.AddSystem(Saturation([0.0], [1e6]))
    b.Connect(surf.get_output_port(), neg.get_input_port())
    b.Connect(lag.get_output_port(), gap.get_input_port(0))
    b.Connect(neg.get_output_port(), gap.get_input_port(1))
    b.Connect(gap.get_output_port(), stiff.get_input_port())
    b.Connect(stiff.get_output_port(), contact.get_input_port())
    return lag.get_input_port(), contact.get_output_port(), lag.get_output_port()


def _closed_loop(steps, T, kp, ki, k=K, s0=SURFACE0 + 10.0 / K, **kw):
    b = DiagramBuilder()
    u, fn, _ = _plant(b, steps, k=k, p0=s0, T=T + 1)
    pi = b.AddSystem(make_force_pi(kp, ki, initial_setpoint=s0, **kw))
    b.Connect(fn, pi.GetInputPort("normal_force"))
    b.Connect(pi.GetOutputPort("piezo_setpoint"), u)
    log = LogVectorOutput(fn, b, H)
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(T)
    lg = log.FindLog(sim.get_context())
    return lg.sample_times(), lg.data()[0]


def test_ports_and_structure():
    kp, ki = pi_gains_for_plant(K, F_BW)
    d = make_force_pi(kp, ki)
    assert d.num_input_ports() == 1 and d.num_output_ports() == 1
    assert d.GetInputPort("normal_force").size() == 1
    assert d.GetOutputPort("piezo_setpoint").size() == 1
    c = d.CreateDefaultContext()
    d.GetInputPort("normal_force").FixValue(c, [10.0])
    assert d.GetOutputPort("piezo_setpoint").Eval(c)[0] == 0.0   # initial_setpoint
    # only C++ primitives: no Python LeafSystem subclass inside
    for s in d.GetSystems():
        assert type(s).__module__.startswith("pydrake"), type(s)
    assert d.HasSubsystemNamed("pi") and d.HasSubsystemNamed("setpoint_limit")
    # no direct feedthrough: safe in any feedback loop
    assert not d.HasAnyDirectFeedthrough()


def test_gains_for_the_plant():
    kp, ki = pi_gains_for_plant(27e3, 20.0)
    # kp = (1/3) / k; ki = (1/3) 2 pi 20 Hz / k (docstring numbers)
    assert kp == pytest.approx(1.2346e-5, rel=1e-4)
    assert ki == pytest.approx(1.5514e-3, rel=1e-4)
    assert kp / ki == pytest.approx(1 / (2 * math.pi * 20.0))   # zero on the piezo pole
    for bad in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="k_contact_N_per_m"):
            pi_gains_for_plant(bad, 20.0)
        with pytest.raises(ValueError, match="bandwidth_hz"):
            pi_gains_for_plant(27e3, bad)


def test_one_step_law():
    kp, ki = 2e-5, 3e-3
    s0 = 5e-4
    d = make_force_pi(kp, ki, initial_setpoint=s0)
    c = d.CreateDefaultContext()
    d.GetInputPort("normal_force").FixValue(c, [9.0])     # e = +1 N
    sim = Simulator(d, c)
    out = []
    for k in range(1, 4):
        sim.AdvanceTo(k * H)   # k ticks (t = 0 .. (k-1) H) have run
        out.append(d.GetOutputPort("piezo_setpoint").Eval(c)[0])
    # u_k = x_k + kp e, x_{k+1} = x_k + ki h e (unsaturated: back-calculation is 0)
    expect = [s0 + kp + j * ki * H for j in range(3)]
    np.testing.assert_allclose(out, expect, rtol=0, atol=1e-15)


def test_setpoint_limits_and_validation():
    d = make_force_pi(1e-3, 0.0, setpoint_limits=(0.0, 1e-3), initial_setpoint=5e-4)
    c = d.CreateDefaultContext()
    d.GetInputPort("normal_force").FixValue(c, [-100.0])
    Simulator(d, c).AdvanceTo(2 * H)
    assert d.GetOutputPort("piezo_setpoint").Eval(c)[0] == 1e-3
    with pytest.raises(ValueError, match="kp, ki"):
        make_force_pi(0.0, 0.0)
    with pytest.raises(ValueError, match="setpoint_limits"):
        make_force_pi(1e-5, 1e-3, setpoint_limits=(1e-3, 0.0))
    with pytest.raises(ValueError, match="initial_setpoint"):
        make_force_pi(1e-5, 1e-3, initial_setpoint=2e-3)
    with pytest.raises(ValueError, match="time_step"):
        make_force_pi(1e-5, 1e-3, time_step=0.0)


def _windup_run(tracking_time):
    """1 s with no contact (Fn = 0: the set point saturates at 1 mm), then 12 N: time (s)
    until the set point leaves the upper limit."""
    kp, ki = pi_gains_for_plant(K, F_BW)
    d = make_force_pi(kp, ki, initial_setpoint=5e-4, tracking_time=tracking_time)
    c = d.CreateDefaultContext()
    port = d.GetInputPort("normal_force")
    port.FixValue(c, [0.0])
    sim = Simulator(d, c)
    sim.AdvanceTo(1.0)
    assert d.GetOutputPort("piezo_setpoint").Eval(c)[0] == 1e-3
    port.FixValue(c, [12.0])
    for k in range(1, 3001):
        sim.AdvanceTo(1.0 + k * H)
        if d.GetOutputPort("piezo_setpoint").Eval(c)[0] < 1e-3:
            return k * H
    return math.inf


def test_back_calculation_prevents_windup():
    # with back-calculation the integrator sits at the limit: the set point leaves it
    # on the first tick of over-force (kp e = -25 um)
    assert _windup_run(None) <= 2 * H
    # without: the integrator wound up by ki * 10 N * 1 s = 15.5 mm and needs
    # ~14.5 mm / (ki * 2 N) = 4.7 s to unwind - more than the 3 s looked at
    assert _windup_run(math.inf) == math.inf


def test_closed_loop_holds_10_N_against_burrs():
    kp, ki = pi_gains_for_plant(K, F_BW)
    steps = [(0.3, 1.5), (0.8, -1.5), (1.3, -1.5), (1.8, 1.5)]
    t, fn = _closed_loop(steps, 2.3, kp, ki)
    tau_c = 1.0 / (ki * K)   # closed-loop time constant of the design, 24 ms
    for t0, dF in steps:
        m = reaction_metrics(t, fn, t0, t0 + 0.45)
        # first order: back into the band after tau ln(|dF| / margin) (margin 0.5 N above,
        # 0.2 N below) = 26 / 48 ms, measured 26 / 46 ms; 1.5 x for the tick delays
        margin = 0.5 if dF > 0 else 0.2
        assert m["settling_time_s"] < 1.5 * tau_c * math.log(abs(dF) / margin) + 2 * H
        assert m["overshoot_N"] < 0.05      # first-order design: no overshoot (measured 0)
        sel = (t > t0 + 0.3) & (t < t0 + 0.45)
        assert abs(np.mean(fn[sel]) - 10.0) < 1e-3   # integral action: no offset
    assert in_band_fraction(t, fn) > 0.9


def test_stiffer_contact_stays_stable():
    # 50 N/mm (almost twice the design) still settles: the loop gain doubles, the crossover
    # (2 x 6.7 Hz) stays below the 20 Hz lag; measured 14 ms, no overshoot
    kp, ki = pi_gains_for_plant(K, F_BW)
    t, fn = _closed_loop([(0.3, 1.5)], 1.0, kp, ki, k=50e3, s0=SURFACE0 + 10.0 / 50e3)
    m = reaction_metrics(t, fn, 0.3, 1.0)
    assert m["settling_time_s"] < 0.1 and m["overshoot_N"] < 0.3
    assert abs(fn[-1] - 10.0) < 0.05
