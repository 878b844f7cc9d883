"""The teleoperation diagram of thesis §6.2 (Figure 6.4): the cell plus its software.

Software around the cell (the same in a simulated and a hardware build):
- the hexapod is commanded to the end of the feed move once; its controller moves at
  the set velocity (the C-887's VLS), i.e. the feed rate (§6.1.1: "constant velocity
  control is performed by the controller of the hexapod");
- the spindle runs at the scenario's speed;
- the F/T wrench is decomposed into Fn, Ft (eq. 6.1-6.4) -> ``display.forces``;
- Fn goes to the display (the participant's eyes) and, amplified, to the knob motor
  (force feedback, §6.2);
- the knob angle maps to the piezo command (60° = 1 mm, no motion counter-clockwise).

``build_teleop(scenario) -> Teleop`` with the diagram, the logged signals (name ->
(logger, units)) and the handles to read the surface. Every signal goes through one
``Multiplexer`` into ONE shared ``VectorLogSink`` (``add_signal_loggers``: one sink
instead of one per signal costs ~35 µs/step less at 1 kHz); each logger is a
``SignalLogger`` view whose ``FindLog(context)`` / ``FindMutableLog(context)`` give that
signal's ``sample_times()`` and ``data()`` only and whose ``get_input_port().size()`` is
the signal's size. ``Clear()`` on a view clears the SHARED log (every signal): clear
once per drain, after reading all signals (``diagrams.run._drain``).
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, MatrixGain, Multiplexer,
                                        VectorLogSink)

from diagrams.cell import make_cell
from systems.force_estimator import ForceEstimator
from systems.knob import make_force_feedback, make_knob_to_piezo

UNITS = {
    "hexapod.pose_measured": "m, m, m, rad, rad, rad",
    "hexapod.leg_lengths": "m",
    "hexapod.status": "0 on target, 1 moving, 2 refused",
    "piezo.position_measured": "m",
    "piezo.amplifier_voltage": "V",
    "knob.angle_measured": "rad",
    "knob.torque_measured": "N*m",
    "knob.motor_torque": "N*m",
    "ft_sensor.wrench": "N, N, N, N*m, N*m, N*m",
    "ft_sensor.status": "0 healthy, 1 saturated",
    "spindle.speed_measured": "rad/s",
    "spindle.load_current": "A",
    "spindle.load_percent": "%",
    "truth.forces": "N (Fn, Ft)",
    "truth.depth_of_cut": "m (up, btm)",
    "truth.feed_rate": "m/s",
    "truth.material_removed": "m^2",
    "truth.tool_deflection": "m (dz_up, dz_btm, dy_up, dy_btm)",
    "truth.piezo_position": "m",
    "truth.hand_torque": "N*m",
    "display.forces": "N (Fn, Ft) from eq. 6.1-6.4",
    "piezo.command_voltage": "V",
}


class _SignalLog:
    """One signal's rows of a shared ``VectorLog`` (the interface of a VectorLog)."""

    __slots__ = ("_log", "_rows")

    def __init__(self, log, rows: slice):
        self._log, self._rows = log, rows

    def sample_times(self):
        return self._log.sample_times()

    def data(self):
        return self._log.data()[self._rows]

    def num_samples(self):
        return self._log.num_samples()

    def get_input_size(self):
        return self._rows.stop - self._rows.start

    def Clear(self):
        """Clear the SHARED log (all signals of its sink)."""
        self._log.Clear()


class SignalLogger:
    """A logged signal in a shared ``VectorLogSink`` (``sink``), rows ``rows``: the
    ``FindLog`` / ``FindMutableLog`` / ``get_input_port`` of a one-signal sink."""

    def __init__(self, sink, rows: slice, input_port):
        self.sink, self.rows, self._port = sink, rows, input_port

    def FindLog(self, context):
        return _SignalLog(self.sink.FindLog(context), self.rows)

    def FindMutableLog(self, context):
        return _SignalLog(self.sink.FindMutableLog(context), self.rows)

    def get_input_port(self):
        """The multiplexer input of this signal (its size is the signal's)."""
        return self._port


def add_signal_loggers(b, signals, period):
    """Log every ``(name, output_port, units)`` of ``signals`` at ``period`` through one
    Multiplexer into one VectorLogSink; returns ``{name: (SignalLogger, units)}``."""
    signals = list(signals)
    sizes = [p.size() for _n, p, _u in signals]
    mux = b.AddNamedSystem("log_signals", Multiplexer(sizes))
    sink = b.AddNamedSystem("log", VectorLogSink(sum(sizes), period))
    b.Connect(mux.get_output_port(0), sink.get_input_port())
    loggers, row = {}, 0
    for i, (name, port, units) in enumerate(signals):
        b.Connect(port, mux.get_input_port(i))
        loggers[name] = (SignalLogger(sink, slice(row, row + sizes[i]), mux.get_input_port(i)), units)
        row += sizes[i]
    return loggers


@dataclass
class Teleop:
    diagram: object
    cell: object
    loggers: dict = field(default_factory=dict)

    @property
    def initial_surface(self):
        return self.cell.models.surface

    def surface(self, root_context):
        """The workpiece surface as ground so far in ``root_context``."""
        return self.cell.surface(root_context)


def add_cell_software(b, cell, time_step):
    """Add ``cell`` to builder ``b`` with the software every use of it shares: the
    hexapod's feed move, the spindle speed, and the F/T decomposition (eq. 6.1-6.4) whose
    Fn goes to the display. Returns ``(cell_system, estimator, normal_force_system)``."""
    m = cell.models
    cell_sys = b.AddNamedSystem("cell", cell.diagram)
    port = cell_sys.GetInputPort
    end_pose = np.array(m.initial_pose, dtype=float)
    end_pose[1] = m.end_y - m.tool_offset_y
    hex_cmd = b.AddNamedSystem("feed_move", ConstantVectorSource(end_pose))
    b.Connect(hex_cmd.get_output_port(), port("hexapod.pose_command"))
    speed = b.AddNamedSystem("spindle_speed", ConstantVectorSource([m.spindle_speed]))
    b.Connect(speed.get_output_port(), port("spindle.speed_command"))
    estimator = b.AddNamedSystem("force_estimator", ForceEstimator(m.ft_sensor, time_step))
    b.Connect(cell_sys.GetOutputPort("ft_sensor.wrench"), estimator.GetInputPort("wrench"))
    fn_only = b.AddNamedSystem("normal_force", MatrixGain(np.array([[1.0, 0.0]])))
    b.Connect(estimator.GetOutputPort("forces"), fn_only.get_input_port())
    b.Connect(fn_only.get_output_port(), port("display.normal_force"))
    return cell_sys, estimator, fn_only


def build_teleop(scenario, hardware: bool = False) -> Teleop:
    """The §6.2 teleoperation diagram for ``scenario`` (see module docstring)."""
    b = DiagramBuilder()
    cell = make_cell(scenario, hardware=hardware)
    m = cell.models
    cell_sys, estimator, fn_only = add_cell_software(b, cell, scenario.time_step_s)
    port = cell_sys.GetInputPort
    out = cell_sys.GetOutputPort
    feedback = b.AddNamedSystem("force_feedback", make_force_feedback(m.knob))
    b.Connect(fn_only.get_output_port(), feedback.get_input_port(0))
    b.Connect(feedback.get_output_port(0), port("knob.motor_torque_command"))
    knob_map = b.AddNamedSystem("knob_to_piezo", make_knob_to_piezo(m.knob))
    b.Connect(out("knob.angle_measured"), knob_map.get_input_port(0))
    b.Connect(knob_map.get_output_port(0), port("piezo.command_voltage"))

    signals = [(p.get_name(), p, UNITS.get(p.get_name(), ""))
               for p in (cell_sys.get_output_port(i) for i in range(cell_sys.num_output_ports()))]
    signals.append(("display.forces", estimator.GetOutputPort("forces"), UNITS["display.forces"]))
    signals.append(("piezo.command_voltage", knob_map.get_output_port(0), "V"))
    loggers = add_signal_loggers(b, signals, scenario.time_step_s)
    diagram = b.Build()
    diagram.set_name(f"teleop:{scenario.name}")
    return Teleop(diagram=diagram, cell=cell, loggers=loggers)
