"""Human operator: McRuer model, presets, the Drake diagram, and the closed force loop
human -> knob -> knob_to_piezo -> piezo -> linearised force plant -> display/feedback."""
import numpy as np
import pytest
import scipy.signal
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Gain, LogVectorOutput

from models import human_operator as ho
from models import knob as kn
from models import piezo as pz
from systems.human import make_human_operator
from systems.knob import Knob, make_force_feedback, make_knob_to_piezo
from systems.piezo import make_piezo

K_C = 27e3          # N/m, brief: ~25-30 N/mm near 10 N (force model on Table 8.3)
P_CONTACT = 0.3e-3  # m, piezo position where the tool starts to touch (test choice)


class _ForcePlant(LeafSystem):
    """Test-only linearised grinding force Fn = k_c·max(0, p + h(t) - p_contact), latched
    in state (like the cell's force model, it uses the last tick's position). A burr of
    ``burr`` N appears at ``burr_time`` as a step h = burr/k_c in the surface."""

    def __init__(self, burr_time=np.inf, burr=1.5):
        super().__init__()
        self._tb, self._h = burr_time, burr / K_C
        self._p = self.DeclareVectorInputPort("position", 1)
        s = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._update)
        self.DeclareStateOutputPort("normal_force", s)

    def _update(self, context, ds):
        p = self._p.Eval(context)[0] + (self._h if context.get_time() >= self._tb else 0.0)
        ds.get_mutable_vector(0).SetAtIndex(0, K_C * max(0.0, p - P_CONTACT))


def _closed_loop(participant, seed=0, t_end=20.0, burr_time=np.inf):
    knob = kn.KnobModel()
    b = DiagramBuilder()
    h = b.AddSystem(make_human_operator(participant))
    k = b.AddSystem(Knob(knob))
    k2p = b.AddSystem(make_knob_to_piezo(knob))
    ff = b.AddSystem(make_force_feedback(knob))
    piezo = b.AddSystem(make_piezo(pz.PiezoModel()))
    plant = b.AddSystem(_ForcePlant(burr_time=burr_time))
    push = b.AddSystem(Gain(-1.0, 1))  # the force on the piezo along +Z is -Fn
    b.Connect(h.GetOutputPort("hand_torque"), k.GetInputPort("hand_torque"))
    b.Connect(ff.get_output_port(), k.GetInputPort("motor_torque_command"))
    b.Connect(k.GetOutputPort("angle_measured"), k2p.get_input_port())
    b.Connect(k.GetOutputPort("angle_measured"), h.GetInputPort("knob_angle"))
    b.Connect(k.GetOutputPort("motor_torque"), h.GetInputPort("felt_torque"))
    b.Connect(k2p.get_output_port(), piezo.GetInputPort("command_voltage"))
    b.Connect(piezo.GetOutputPort("position"), plant.get_input_port())
    b.Connect(plant.get_output_port(), push.get_input_port())
    b.Connect(push.get_output_port(), piezo.GetInputPort("external_force"))
    b.Connect(plant.get_output_port(), h.GetInputPort("displayed_normal_force"))
    b.Connect(plant.get_output_port(), ff.get_input_port())
    log = LogVectorOutput(plant.get_output_port(), b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    d.SetRandomContext(sim.get_mutable_context(), RandomGenerator(seed))
    sim.AdvanceTo(t_end)
    lg = log.FindLog(sim.get_context())
    return lg.sample_times(), lg.data()[0]


# --- model ---------------------------------------------------------------------------

def test_presets_are_distinct_and_typical():
    ps = [ho.participant(n) for n in ("p1", "p2", "p3")]
    assert len({(p.crossover, p.visual_delay, p.remnant_std) for p in ps}) == 3
    for p in ps:
        assert 2.0 * 0.75 <= p.crossover <= 5.0     # field notes: 2-5 rad/s (p3 a bit slower)
        assert 0.15 <= p.visual_delay <= 0.35       # field notes: 0.15-0.35 s
        assert p.kinesthetic_delay < p.visual_delay  # brief: the kinesthetic cue is faster
        assert p.neuromuscular_lag == pytest.approx(0.1, abs=0.03)  # field notes: ~0.1 s
        assert p.band == (9.8, 10.5) and p.target == 10.0          # thesis §6.3
    with pytest.raises(ValueError, match="unknown participant"):
        ho.participant("p9")


@pytest.mark.parametrize("kwargs, field", [
    (dict(crossover=0.0), "crossover"),
    (dict(visual_delay=-0.1), "visual_delay"),
    (dict(kinesthetic_weight=1.5), "kinesthetic_weight"),
    (dict(lag_time=-1.0), "lag_time"),
    (dict(band=(10.2, 10.5)), "band"),
    (dict(name=""), "name"),
])
def test_bad_participant_raises(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ho.participant("p1", **kwargs)


def test_field_notes_reference_phase_margin():
    # Field notes §4: crossover 2 rad/s, delay 0.2 s, lag 0.1 s -> about 56° of phase
    # margin; analytically 90° - 0.4 rad - atan(0.2) = 55.8°.
    p = ho.participant("p1", kinesthetic_weight=0.0)
    wc, pm = ho.crossover_and_phase_margin(p)
    assert wc == pytest.approx(2.0 / np.sqrt(1 + 0.2**2), rel=1e-3)  # |L| = 1 with the lag
    assert pm == pytest.approx(90 - np.degrees(0.2 * wc) - np.degrees(np.arctan(0.1 * wc)), abs=0.05)
    assert pm == pytest.approx(56.0, abs=1.5)
    # ... and 4 rad/s with 0.3 s is close to unstable (field notes): PM below 10°.
    fast = ho.participant("p1", crossover=4.0, visual_delay=0.3, kinesthetic_weight=0.0)
    assert ho.crossover_and_phase_margin(fast)[1] < 10.0
    for name in ("p1", "p2", "p3"):
        assert ho.crossover_and_phase_margin(ho.participant(name))[1] > 45.0  # all presets robust


def test_effective_plant_gain():
    # K_c = 27e3 N/m · 1e-3 m / (π/3) rad = 25.8 N/rad; the wrist (3 N·m/rad) yields to
    # the feedback torque (0.0625 N·m/N): 25.8 / (1 + 25.8·0.0625/3) = 16.8 N/rad.
    assert ho.effective_plant_gain(1e12) == pytest.approx(27e3 * 1e-3 * 3 / np.pi, rel=1e-9)
    assert ho.effective_plant_gain(3.0) == pytest.approx(16.78, abs=0.01)


def test_discrete_mcruer_matches_continuous_step():
    # Independent implementation: scipy's continuous lsim of Yp (no delay) versus the ZOH
    # states of discrete_system driven by a constant force error. ZOH is exact for steps.
    p = ho.participant("p2", remnant_std=0.0, kinesthetic_weight=0.0)
    A, B, f0, C, D, y0 = ho.discrete_system(p, 1e-3)
    n = A.shape[0] - 2
    num, den = ho.mcruer_transfer_function(p)
    Am, Bm, Cm, _ = scipy.signal.tf2ss(num, den)
    t = np.arange(0, 2.0, 1e-3)
    _, y_ref, _ = scipy.signal.lsim((Am, Bm, Cm, np.zeros((1, 1))), np.full(t.shape, 1.5), t)
    x = np.zeros(A.shape[0])
    u = np.array([p.target - 1.5, 0.0, 0.0, 0.0])  # displayed force 8.5 N: error 1.5 N
    theta_i = []
    for _ in t:
        theta_i.append(Cm.ravel() @ x[:n])
        x = A @ x + B @ u + f0
    np.testing.assert_allclose(theta_i, y_ref, atol=1e-9)


# --- Drake diagram ---------------------------------------------------------------------

def test_port_contract():
    d = make_human_operator(ho.participant("p1"))
    ins = [d.get_input_port(i).get_name() for i in range(d.num_input_ports())]
    assert ins == ["displayed_normal_force", "felt_torque", "knob_angle"]
    assert [d.get_output_port(i).get_name() for i in range(d.num_output_ports())] == ["hand_torque"]
    c = d.CreateDefaultContext()
    for name, v in zip(ins, (10.0, 0.6, 0.7)):
        assert d.GetInputPort(name).size() == 1
        d.GetInputPort(name).FixValue(c, [v])
    assert d.GetOutputPort("hand_torque").Eval(c).shape == (1,)
    # Only the wrist spring feeds through (knob angle -> hand torque).
    assert d.HasDirectFeedthrough(2, 0)
    assert not d.HasDirectFeedthrough(0, 0) and not d.HasDirectFeedthrough(1, 0)
    # Wrist spring at rest: -K_w·θ.
    assert d.GetOutputPort("hand_torque").Eval(c)[0] == pytest.approx(-3.0 * 0.7 - 0.03 / 1e-3 * 0.7)


def _open_loop_run(seed, t_end=1.0, remnant_std=None):
    p = ho.participant("p1") if remnant_std is None else ho.participant("p1", remnant_std=remnant_std)
    b = DiagramBuilder()
    h = b.AddSystem(make_human_operator(p))
    for i, v in enumerate((10.0, 0.625, 0.0)):  # on target: only the remnant moves
        src = b.AddSystem(ConstantVectorSource([v]))
        b.Connect(src.get_output_port(), h.get_input_port(i))
    log = LogVectorOutput(h.get_output_port(0), b, 1e-3)
    d = b.Build()
    sim = Simulator(d)
    d.SetRandomContext(sim.get_mutable_context(), RandomGenerator(seed))
    sim.AdvanceTo(t_end)
    return log.FindLog(sim.get_context()).data()[0]


def test_remnant_reproducible_with_seed():
    a, b, c = _open_loop_run(5), _open_loop_run(5), _open_loop_run(6)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # The remnant's share of the hand torque is K_w·r (std K_w·remnant_std = 0.03 N·m in
    # the long run; 1 s at a 3 rad/s corner is ~0.5 correlation time, so only the order
    # of magnitude is checked). The deterministic part (start-up of the delay lines,
    # which start at zero) is removed with a remnant-free run.
    r = a - _open_loop_run(5, remnant_std=0.0)
    assert 0.1 * 0.03 < np.sqrt(np.mean(r**2)) < 3 * 0.03


def test_remnant_filter_statistics():
    p = ho.participant("p1")
    a, bn = ho.remnant_filter(p, 1e-3)
    w = np.random.default_rng(0).standard_normal(400_000)
    out = scipy.signal.lfilter([bn], [1.0, -a], w)  # r[k] = a r[k-1] + b w[k]
    # 400 s at a 3 rad/s corner: ~600 correlation times, std within ~10 %.
    assert np.std(out) == pytest.approx(p.remnant_std, rel=0.1)


# --- closed loop -----------------------------------------------------------------------

# Measured shares of 6 <= t < 20 s inside 9.8-10.5 N with seed 0 (this test's numbers):
# p1 0.887, p2 0.921, p3 0.871 (Fn std 0.16, 0.15, 0.18 N). Asserted 0.05 below each.
SHARES = {"p1": 0.887, "p2": 0.921, "p3": 0.871}


@pytest.mark.parametrize("name", ["p1", "p2", "p3"])
def test_participant_holds_the_band(name):
    t, f = _closed_loop(ho.participant(name), seed=0, t_end=20.0)
    window = t >= 6.0  # after the initial approach (contact at ~0.3 s, settled by ~3 s)
    inside = (f[window] >= 9.8) & (f[window] <= 10.5)
    share = inside.mean()
    print(f"{name}: in-band share {share:.3f}, mean {f[window].mean():.3f} N, std {f[window].std():.3f} N")
    assert share >= SHARES[name] - 0.05
    assert share < 1.0  # the remnant makes them leave the band sometimes (thesis §6.3)
    assert np.mean(f[window]) == pytest.approx(10.0, abs=0.1)  # integral: centred on 10 N


@pytest.mark.parametrize("name, max_return", [("p1", 1.6), ("p2", 1.6), ("p3", 1.6)])
def test_participant_reacts_to_a_burr(name, max_return):
    # Deterministic (no remnant) so that the reaction is measured, not the noise.
    p = ho.participant(name, remnant_std=0.0)
    t_burr = 8.0
    t, f = _closed_loop(p, t_end=13.0, burr_time=t_burr)
    before = (t > t_burr - 1.0) & (t < t_burr)
    assert np.max(np.abs(f[before] - 10.0)) < 0.05  # settled on target before the burr
    after = t >= t_burr + 2e-3  # the plant latches the burr one tick later
    # Nobody reacts faster than the kinesthetic delay: the full +1.5 N shows first.
    assert np.max(f[after]) == pytest.approx(11.5, abs=0.3)
    back = t[after][np.argmax(f[after] <= 10.5)] - t_burr
    print(f"{name}: back in band {back:.2f} s after a +1.5 N burr")  # 0.53, 0.38, 0.69 s
    # Field notes: crossover 2 rad/s / delay 0.2 s settles a step in 1.6 s; re-entering
    # the band (1/3 of this step) must be quicker than that, and slower than the delay.
    assert p.kinesthetic_delay < back < max_return
    # Integral action: back on 10 N (±0.05 N) 4 s after the burr.
    assert np.max(np.abs(f[t > t_burr + 4.0] - 10.0)) < 0.05
