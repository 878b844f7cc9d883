"""The deburring cell as one Drake Diagram with device-named ports (thesis Figure 6.4).

``make_cell(scenario, hardware=False) -> Cell`` follows manipulation/station.py: one
factory, the same exported port names in both builds, simulation-only ground truth
under ``truth.*``. The simulated build holds the physical world: hexapod, spindle,
tool compliance, grinding process and workpiece, piezo, F/T sensor, knob and the
simulated participant whose eyes read the ``display`` input and whose hand turns the
knob.

Exported ports (sizes; SI units):

inputs   hexapod.pose_command (6)  piezo.command_voltage (1)  knob.motor_torque_command (1)
         spindle.speed_command (1, rad/s)  display.normal_force (1, N)
outputs  hexapod.pose_measured (6)  hexapod.leg_lengths (6)  hexapod.status (1)
         piezo.position_measured (1)  piezo.amplifier_voltage (1)
         knob.angle_measured (1)  knob.torque_measured (1)  knob.motor_torque (1)
         ft_sensor.wrench (6)  ft_sensor.status (1)
         spindle.speed_measured (1)  spindle.load_current (1)  spindle.load_percent (1)
sim only truth.forces (2: Fn, Ft)  truth.depth_of_cut (2: up, btm)  truth.tool_deflection (4)
         truth.feed_rate (1)  truth.material_removed (1)  truth.piezo_position (1)
         truth.hand_torque (1)
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, Gain, MatrixGain

from diagrams import world
from systems.ft_sensor import FtSensor
from systems.grinding import GrindingProcess
from systems.hexapod import Hexapod
from systems.human import make_human_operator
from systems.knob import Knob
from systems.piezo import add_piezo
from systems.spindle import add_spindle
from systems.tool import ToolCompliance


class _Flat:
    """An element added as primitives straight into the cell (no nested sub-diagram, one
    Diagram level less per step): its ports by name, like a subsystem's."""

    def __init__(self, name, inputs, outputs):
        self._name, self.inputs, self.outputs = name, inputs, outputs

    def get_name(self):
        return self._name

    def GetOutputPort(self, name):
        return self.outputs[name]

    def connect(self, b, source, name):
        for p in self.inputs[name]:
            b.Connect(source, p)

    def export(self, b, name, exported):
        first, *rest = self.inputs[name]
        b.ExportInput(first, exported)
        for p in rest:
            b.ConnectInput(exported, p)


def _flat_names(element, main, parts):
    """Leaf names in the cell: the element's main primitive takes the element's name (so
    the cell still has a subsystem of that name), the others ``{element}.{part}``."""
    return {p: element if p == main else f"{element}.{p}" for p in parts}


@dataclass
class Cell:
    """The built cell and the handles a runner needs."""

    diagram: object
    models: "world.CellModels"
    grinding: object  # the GrindingProcess inside, to read the surface from a context

    def surface(self, root_context):
        ctx = self.grinding.GetMyContextFromRoot(root_context)
        return self.grinding.surface(ctx)


def make_cell(scenario, hardware: bool = False) -> Cell:
    """Build the cell for ``scenario``; ``hardware=True`` would swap in device drivers."""
    if hardware:
        raise NotImplementedError(
            "hardware=True: drivers for the real cell (systems/hardware/) are not part of this "
            "build yet; the simulated build exposes the same ports"
        )
    m = world.cell_models(scenario)
    dt = scenario.time_step_s
    b = DiagramBuilder()

    hexapod = b.AddNamedSystem("hexapod", Hexapod(m.hexapod, dt, initial_pose=m.initial_pose))
    spindle = _Flat("spindle", *add_spindle(b, m.spindle, dt, initial_speed=m.spindle_speed,
                                            names=_flat_names("spindle", "drive", (
                                                "speed_limit", "spindle_inputs", "drive",
                                                "spindle_outputs"))))
    # piezo and spindle go in as primitives (no nested Diagram: cheaper per step); the
    # servo LinearSystem and the drive keep the names "piezo" and "spindle"
    piezo = _Flat("piezo", *add_piezo(b, m.piezo, dt, names=_flat_names("piezo", "servo_plant", (
        "command_limit", "servo_inputs", "servo_plant", "servo_outputs", "amplifier",
        "strain_gauge_noise", "force_compliance", "servo_sum"))))
    # the stiff contact (piezo compliance, tool compliance, contact stiffness) is balanced
    # implicitly inside the grinding step (systems/grinding.py); the tool then reports the
    # deflection of that balanced force (tau = 0)
    grinding = b.AddNamedSystem("grinding", GrindingProcess(
        m.force, m.surface, m.geometry, dt, support_compliance=1.0 / m.piezo.stiffness,
        contact_stiffness=m.contact_stiffness, tool_model=m.tool, hardness=m.hardness))
    tool = b.AddNamedSystem("tool", ToolCompliance(m.tool, dt, tau=0.0))
    ft_sensor = b.AddNamedSystem("ft_sensor", FtSensor(m.ft_sensor, dt, seed=scenario.sensor.seed))
    knob = b.AddNamedSystem("knob", Knob(m.knob, dt))
    if m.participant is not None:
        human = b.AddNamedSystem("human", make_human_operator(m.participant, dt))
    else:  # an automatic controller drives the piezo: nobody holds the knob
        human = None
        hand = b.AddNamedSystem("no_hand", ConstantVectorSource([0.0]))

    # hexapod pose (x, y, z, u, v, w) -> undeflected tool bottom (y, z) in W
    sel = np.zeros((2, 6))
    sel[0, 1] = sel[1, 2] = 1.0
    tool_pos = b.AddNamedSystem("tool_position", AffineSystem(
        D=sel, y0=np.array([m.tool_offset_y, m.tool_offset_z])))
    b.Connect(hexapod.GetOutputPort("pose_measured"), tool_pos.get_input_port())
    b.Connect(tool_pos.get_output_port(), grinding.GetInputPort("tool_position"))
    b.Connect(piezo.GetOutputPort("position"), grinding.GetInputPort("workpiece_position"))
    b.Connect(tool.GetOutputPort("deflection"), grinding.GetInputPort("tool_deflection"))
    b.Connect(spindle.GetOutputPort("speed_measured"), grinding.GetInputPort("spindle_speed"))
    b.Connect(grinding.GetOutputPort("forces"), tool.GetInputPort("forces"))
    b.Connect(grinding.GetOutputPort("forces"), ft_sensor.GetInputPort("tool_forces"))
    # the normal force pushes the workpiece (and the piezo) along -Z; Ft loads the spindle
    push = b.AddNamedSystem("reaction_on_piezo", MatrixGain(np.array([[-1.0, 0.0]])))
    b.Connect(grinding.GetOutputPort("forces"), push.get_input_port())
    piezo.connect(b, push.get_output_port(), "external_force")
    ft_only = b.AddNamedSystem("spindle_load", MatrixGain(np.array([[0.0, 1.0]])))
    b.Connect(grinding.GetOutputPort("forces"), ft_only.get_input_port())
    spindle.connect(b, ft_only.get_output_port(), "tangential_force")
    # the simulated participant: eyes on the display, hand on the knob
    if human is not None:
        b.Connect(knob.GetOutputPort("motor_torque"), human.GetInputPort("felt_torque"))
        b.Connect(knob.GetOutputPort("angle_measured"), human.GetInputPort("knob_angle"))
        b.Connect(human.GetOutputPort("hand_torque"), knob.GetInputPort("hand_torque"))
        hand_out = human.GetOutputPort("hand_torque")
        display_in = human.GetInputPort("displayed_normal_force")
    else:
        b.Connect(hand.get_output_port(), knob.GetInputPort("hand_torque"))
        hand_out = hand.get_output_port()
        display_in = b.AddNamedSystem("display", Gain(1.0, 1)).get_input_port()  # a monitor

    b.ExportInput(hexapod.GetInputPort("pose_command"), "hexapod.pose_command")
    piezo.export(b, "command_voltage", "piezo.command_voltage")
    b.ExportInput(knob.GetInputPort("motor_torque_command"), "knob.motor_torque_command")
    spindle.export(b, "speed_command", "spindle.speed_command")
    b.ExportInput(display_in, "display.normal_force")
    for sysm, port in [(hexapod, "pose_measured"), (hexapod, "leg_lengths"), (hexapod, "status"),
                       (piezo, "position_measured"), (piezo, "amplifier_voltage"),
                       (knob, "angle_measured"), (knob, "torque_measured"), (knob, "motor_torque"),
                       (ft_sensor, "wrench"), (ft_sensor, "status"),
                       (spindle, "speed_measured"), (spindle, "load_current"),
                       (spindle, "load_percent")]:
        b.ExportOutput(sysm.GetOutputPort(port), f"{sysm.get_name()}.{port}")
    b.ExportOutput(grinding.GetOutputPort("forces"), "truth.forces")
    b.ExportOutput(grinding.GetOutputPort("depth_of_cut"), "truth.depth_of_cut")
    b.ExportOutput(grinding.GetOutputPort("feed_rate"), "truth.feed_rate")
    b.ExportOutput(grinding.GetOutputPort("material_removed"), "truth.material_removed")
    b.ExportOutput(tool.GetOutputPort("deflection"), "truth.tool_deflection")
    b.ExportOutput(piezo.GetOutputPort("position"), "truth.piezo_position")
    b.ExportOutput(hand_out, "truth.hand_torque")
    diagram = b.Build()
    diagram.set_name("cell")
    return Cell(diagram=diagram, models=m, grinding=grinding)
