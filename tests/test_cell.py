"""The cell diagram: structure, port contract, and short simulations on its outputs."""

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from diagrams.cell import make_cell
from diagrams.scenario import load_scenario
from diagrams.teleop import build_teleop

INPUTS = {"hexapod.pose_command": 6, "piezo.command_voltage": 1, "knob.motor_torque_command": 1,
          "spindle.speed_command": 1, "display.normal_force": 1}
OUTPUTS = {"hexapod.pose_measured": 6, "hexapod.leg_lengths": 6, "hexapod.status": 1,
           "piezo.position_measured": 1, "piezo.amplifier_voltage": 1,
           "knob.angle_measured": 1, "knob.torque_measured": 1, "knob.motor_torque": 1,
           "ft_sensor.wrench": 6, "ft_sensor.status": 1, "spindle.speed_measured": 1,
           "spindle.load_current": 1, "spindle.load_percent": 1,
           "truth.forces": 2, "truth.depth_of_cut": 2, "truth.feed_rate": 1,
           "truth.material_removed": 1, "truth.tool_deflection": 4, "truth.piezo_position": 1,
           "truth.hand_torque": 1}


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("teleop_sine")


def test_structure_and_port_contract(scenario):
    cell = make_cell(scenario)
    d = cell.diagram
    for name in ("hexapod", "spindle", "piezo", "grinding", "tool", "ft_sensor", "knob", "human"):
        assert d.HasSubsystemNamed(name), name
    assert {d.get_input_port(i).get_name(): d.get_input_port(i).size()
            for i in range(d.num_input_ports())} == INPUTS
    assert {d.get_output_port(i).get_name(): d.get_output_port(i).size()
            for i in range(d.num_output_ports())} == OUTPUTS
    ctx = d.CreateDefaultContext()
    for name, size in INPUTS.items():
        d.GetInputPort(name).FixValue(ctx, np.zeros(size))
    for name, size in OUTPUTS.items():
        value = d.GetOutputPort(name).Eval(ctx)
        assert value.shape == (size,) and np.all(np.isfinite(value)), name


def test_hardware_build_is_refused_clearly(scenario):
    with pytest.raises(NotImplementedError, match="hardware"):
        make_cell(scenario, hardware=True)


def _simulate(scenario, seconds):
    tp = build_teleop(scenario)
    sim = Simulator(tp.diagram)
    ctx = sim.get_mutable_context()
    tp.diagram.SetRandomContext(ctx, RandomGenerator(scenario.operator.seed))
    sim.AdvanceTo(seconds)
    logs = {n: s.FindLog(ctx) for n, (s, _u) in tp.loggers.items()}
    return tp, ctx, {n: (lg.sample_times(), lg.data().T) for n, lg in logs.items()}


def test_no_force_without_contact(scenario):
    # 0.25 s: the knob has not yet brought the workpiece across the 300 µm gap
    _tp, _ctx, rec = _simulate(scenario, 0.25)
    t, f = rec["truth.forces"]
    assert np.all(f == 0.0)  # exactly zero: no engagement, no force (issue 2)
    _t, d = rec["truth.depth_of_cut"]
    assert np.all(d == 0.0)
