"""The supervisor state machine (models/supervisor_logic.py) and its LeafSystem
(systems/supervisor.py) on fixed inputs: the graph is the code, faults stop safely."""
import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from models.supervisor_logic import (CODE, STATES, TRANSITIONS, VOLTS_PER_METRE, Memory,
                                     ProcessPlan, SupervisorLogic, state_graph_dot)
from systems.supervisor import Supervisor

RPM = 2 * math.pi / 60


def test_state_graph_is_drawn_from_the_tables():
    dot = state_graph_dot()
    names = {n for _, n, _ in STATES}
    for _, n, _ in STATES:
        assert re.search(rf"^\s*{n} \[label=", dot, re.M), n
    for a, b, _ in TRANSITIONS:
        assert b in names and (a == "*" or a in names)
        if a != "*":
            assert f"{a} -> {b}" in dot
    assert len({c for c, _, _ in STATES}) == len(STATES)  # unique codes


def test_logic_refuses_a_transition_outside_the_table():
    lg = SupervisorLogic(ProcessPlan(y_start=0.0, y_end=1e-3), 1e-3)
    m = Memory(state="PREPARE")
    with pytest.raises(RuntimeError, match="not in TRANSITIONS"):
        lg._go(m, "GRIND", 0.0)


def _system(plan=None, **inputs):
    plan = plan or ProcessPlan(y_start=0.5e-3, y_end=4e-3, tool_offset=(10e-3, 0.0))
    sup = Supervisor(plan, 1e-3, initial_pose=np.zeros(6))
    ctx = sup.CreateDefaultContext()
    values = {"pose_measured": np.zeros(6), "hexapod_status": [0.0], "ft_status": [0.0],
              "forces": [0.0, 0.0], "spindle_speed": [30000 * RPM], "load_percent": [0.0],
              "piezo_position": [0.0]}
    values.update(inputs)
    for name, v in values.items():
        sup.GetInputPort(name).FixValue(ctx, np.asarray(v, float))
    return sup, ctx


def _advance(sup, ctx, t):
    sim = Simulator(sup, ctx)
    sim.AdvanceTo(t)
    return sup.memory_in(sim.get_context()), sim.get_context()


def test_prepare_raises_the_tool_and_starts_the_spindle():
    sup, ctx = _system()
    m, c = _advance(sup, ctx, 0.01)
    assert m.state == "PREPARE"
    cmd = sup.GetOutputPort("pose_command").Eval(c)
    assert cmd[2] == pytest.approx(0.5e-3)  # up by the piezo's working elongation
    assert sup.GetOutputPort("spindle_speed_command").Eval(c)[0] == pytest.approx(30000 * RPM)
    assert sup.GetOutputPort("piezo_command_voltage").Eval(c)[0] == 0.0  # not before the lift
    assert sup.GetOutputPort("state").Eval(c)[0] == CODE["PREPARE"]


@pytest.mark.parametrize("port, value, reason", [
    ("ft_status", [1.0], "F/T sensor saturated"),
    ("hexapod_status", [2.0], "hexapod refused")])
def test_fault_inputs_end_in_a_safe_stop_with_the_reason(port, value, reason):
    sup, ctx = _system(**{port: value})
    m, c = _advance(sup, ctx, 0.005)
    assert m.state == "SAFE_STOP" and reason in m.reason
    assert sup.GetOutputPort("piezo_command_voltage").Eval(c)[0] == 0.0  # piezo home
    assert sup.GetOutputPort("spindle_speed_command").Eval(c)[0] == 0.0  # spindle down
    assert sup.GetOutputPort("pose_command").Eval(c)[2] >= 1e-3  # tool up
    assert sup.GetOutputPort("state").Eval(c)[0] == CODE["SAFE_STOP"]


def test_fast_force_rise_is_a_collision():
    plan = ProcessPlan(y_start=0.5e-3, y_end=4e-3)
    lg = SupervisorLogic(plan, 1e-3)
    m = Memory(state="SEARCH", level=0.0, pass_end_y=4e-3, pass_depth=150e-6)
    args = (np.zeros(6), 0.0, 0.0)
    # 2 N in 10 ms is 200 N/s > 50 N/s
    m2 = lg.step(m, 1.0, *args, [2.0, 0.6], 30000 * RPM, 0.0, 0.5e-3, f_old=0.0)
    # while cutting it ends in a retract (the ramp step's back-and-up), counted apart
    assert m2.state == "RAMP_STEP" and m2.collisions == 1 and m2.excessive == 0
    # in the air (a backward motion) it is a safe stop with the reason
    air = Memory(state="BACKWARD", waypoints=((0.0, 1e-3),), level=0.0)
    m4 = lg.step(air, 1.0, *args, [2.0, 0.6], 30000 * RPM, 0.0, 0.5e-3, f_old=0.0)
    assert m4.state == "SAFE_STOP" and "collision" in m4.reason and m4.collisions == 1
    # the same force reached slowly is excessive force, not a collision: a ramp step
    m3 = lg.step(m, 1.0, *args, [9.0, 0.5], 30000 * RPM, 0.0, 0.5e-3, f_old=8.9)
    assert m3.state == "RAMP_STEP" and m3.excessive == 1
    assert m3.cmd[1] == pytest.approx(-150e-6) and m3.cmd[2] == pytest.approx(150e-6)


def test_piezo_voltage_map_is_the_e610_servo_range():
    assert 1e-3 * VOLTS_PER_METRE == pytest.approx(10.0)  # 0-10 V = 0-1 mm (§3.2)


# ------------------------------------------------------------------ the material map
def _map_logic(residual=lambda fn, ft: 10e-6 * fn):
    plan = ProcessPlan(y_start=0.5e-3, y_end=4e-3, residual=residual)
    lg = SupervisorLogic(plan, 1e-3)
    return lg, lg.initial(np.zeros(6))


def _set_map(lg, m, heights: dict, **kw):
    mat = list(m.material)
    for y, h in heights.items():
        mat[lg._bin(y)] = h
    import dataclasses
    return dataclasses.replace(m, material=tuple(mat), material_before=tuple(mat), **kw)


def test_depth_met_sees_a_face_ahead_through_the_tool_circle():
    lg, m = _map_logic()
    r = lg.plan.tool_radius
    # a face 300 um above the pass level at y = 2 mm; unknown (never passed) elsewhere
    m = _set_map(lg, m, {2.0e-3: 300e-6}, level=0.0, direction=1.0)
    # the circle (radius 2 mm) engages the face once its sag there is below 300 um,
    # i.e. within 1.07 mm; then the depth met is the face's height
    for x in (0.3e-3, 0.6e-3, 1.0e-3):
        assert r - math.sqrt(r * r - x * x) < 300e-6
        assert lg.depth_met(m, 2.0e-3 - x) == pytest.approx(300e-6, abs=1e-9)
    assert lg.depth_met(m, 2.0e-3 - 1.1e-3) == 0.0  # the circle is 330 um above it there
    assert lg.depth_met(m, 2.0e-3 - 1.2 * r) == 0.0  # beyond the circle's reach
    # under the tool the material the earlier passes left still counts (the tool cuts
    # it), and this pass's own records do not lower it
    assert lg.depth_met(m, 2.0e-3) == pytest.approx(300e-6, abs=1e-9)
    import dataclasses
    own = dataclasses.replace(m, material=(0.0,) * len(m.material), met_cache=())
    assert lg.depth_met(own, 2.0e-3) == pytest.approx(300e-6, abs=1e-9)
    assert lg.depth_met(m, 2.0e-3 + 0.2e-3) == 0.0  # past the face: nothing ahead or under
    # a -Y pass looks the other way
    import dataclasses
    back = dataclasses.replace(m, direction=-1.0, met_cache=())
    assert lg.depth_met(back, 2.5e-3) == pytest.approx(300e-6, abs=1e-9)
    assert lg.depth_met(back, 1.5e-3) == 0.0
    assert lg.depth_met(back, 2.0e-3) == pytest.approx(300e-6, abs=1e-9)


def test_the_limit_follows_the_depth_the_tool_meets():
    # a 150 um layer meeting a 300 um face is limited at the 300 um row of Table 8.3
    lg, m = _map_logic()
    p = lg.plan
    m = _set_map(lg, m, {2.0e-3: 300e-6}, level=0.0, direction=1.0, pass_depth=150e-6,
                 state="GRIND", pass_kind="layer", pass_end_y=4e-3)
    lg._fn = lg._ft = 0.0
    far = lg._s_grind(m, 1.0, 0.5e-3, 0.0, 0.0, 0.0, 0.0)
    assert far.depth_met_max == pytest.approx(150e-6)
    near = lg._s_grind(m, 1.0, 2.0e-3 - 0.1e-3, 0.0, 0.0, 0.0, 0.0)
    assert near.depth_met_max > 290e-6
    f = 0.99 * p.guard * p.limit(near.depth_met_max)
    assert f > p.guard * p.limit(150e-6)  # excessive for the nominal layer ...
    lg._fn = f
    stay = lg._s_grind(m, 1.0, 2.0e-3 - 0.1e-3, 0.0, f, 0.0, 0.0)
    assert stay.state == "GRIND"  # ... but not for the face it meets
    assert lg._s_grind(m, 1.0, 0.5e-3, 0.0, f, 0.0, 0.0).state == "RAMP_STEP"


def test_the_map_keeps_the_top_of_a_pass_and_the_lowest_of_passes():
    lg, m = _map_logic()
    import dataclasses
    y = 1.0e-3
    m = dataclasses.replace(m, material_before=m.material, pass_top=(-math.inf,) * len(m.material))
    lg._fn, lg._ft = 5.0, 5.0 / 3  # in contact: level + 50 um of deflection
    m1 = lg._record(m, y, 0.1e-3)
    assert m1.material[lg._bin(y)] == pytest.approx(0.15e-3)
    lg._fn = 2.0  # lower force later in the same bin: the pass's top stays
    m2 = lg._record(m1, y + 1e-6, 0.1e-3)
    assert m2.material[lg._bin(y)] == pytest.approx(0.15e-3)
    # a later pass higher up cannot raise what an earlier one left ...
    m3 = dataclasses.replace(m2, material_before=m2.material,
                             pass_top=(-math.inf,) * len(m2.material))
    lg._fn = 0.0  # ... and one in the air bounds the material by its level
    assert lg._record(m3, y, 0.3e-3).material[lg._bin(y)] == pytest.approx(0.15e-3)
    assert lg._record(m3, y, 0.12e-3).material[lg._bin(y)] == pytest.approx(0.12e-3)


def test_without_a_residual_model_the_map_is_off():
    lg = SupervisorLogic(ProcessPlan(y_start=0.5e-3, y_end=4e-3), 1e-3)
    m = lg.initial(np.zeros(6))
    assert m.material == () and lg.depth_met(m, 1e-3) == 0.0
    assert lg._record(m, 1e-3, 0.0) is m
