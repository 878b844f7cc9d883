"""Drake diagram of the speed-regulated spindle (thesis §3.2, eq. 7.4), C++ primitives only.

``make_spindle(model, time_step=1e-3, initial_speed=0.0) -> Diagram``
    inputs  ``speed_command`` (1, rad/s; clipped to [0, max_speed]),
            ``tangential_force`` (1, N)
    outputs ``speed_measured`` (1, rad/s), ``load_current`` (1, A),
            ``load_percent`` (1, %, eq. 7.4)

Inside: Saturation -> Multiplexer -> discrete AffineSystem
(``models.spindle.discrete_matrices``) -> Demultiplexer. No direct feedthrough.
``initial_speed`` (rad/s) sets the default state, e.g. a spindle already running.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, Demultiplexer, Multiplexer, Saturation

from models import spindle as sp


def make_spindle(model: sp.SpindleModel, time_step: float = 1e-3, initial_speed: float = 0.0):
    """Build the spindle diagram (see module docstring for the ports)."""
    if not isinstance(model, sp.SpindleModel):
        raise ValueError(f"model must be a SpindleModel, got {type(model).__name__}")
    if not (np.isfinite(initial_speed) and 0 <= initial_speed <= model.max_speed):
        raise ValueError(f"initial_speed must be within [0, {model.max_speed:.6g}] rad/s, got {initial_speed!r}")
    A, B, f0, C, D, y0 = sp.discrete_matrices(model, time_step)
    b = DiagramBuilder()
    limit = b.AddNamedSystem("speed_limit", Saturation([0.0], [model.max_speed]))
    mux = b.AddNamedSystem("spindle_inputs", Multiplexer([1, 1]))
    drive = AffineSystem(A, B, f0, C, D, y0, time_step)
    drive.configure_default_state(np.array([initial_speed, 0.0]))
    drive = b.AddNamedSystem("drive", drive)
    demux = b.AddNamedSystem("spindle_outputs", Demultiplexer([1, 1, 1]))
    b.Connect(limit.get_output_port(), mux.get_input_port(0))
    b.Connect(mux.get_output_port(0), drive.get_input_port())
    b.Connect(drive.get_output_port(), demux.get_input_port(0))
    b.ExportInput(limit.get_input_port(), "speed_command")
    b.ExportInput(mux.get_input_port(1), "tangential_force")
    b.ExportOutput(demux.get_output_port(0), "speed_measured")
    b.ExportOutput(demux.get_output_port(1), "load_current")
    b.ExportOutput(demux.get_output_port(2), "load_percent")
    diagram = b.Build()
    diagram.set_name("spindle")
    return diagram
