"""Drake diagram of the P-602 piezo with its E-610 PI servo (thesis §3.2), all C++ primitives.

``make_piezo(model, time_step=1e-3) -> Diagram``
    inputs  ``command_voltage`` (1, V; 0..10 V = 0..1 mm), ``external_force`` (1, N; force
            on the piezo along +Z, i.e. -Fn)
    outputs ``position_measured`` (1, m, strain gauge), ``position`` (1, m, true
            elongation; the cell exports it as ``truth.piezo_position``),
            ``amplifier_voltage`` (1, V)

Inside: Saturation (E-610 input range) -> Multiplexer -> discrete LinearSystem
(``models.piezo.servo_discrete``: PI loop + ZOH plant, D = 0) -> Demultiplexer; the
amplifier demand goes through a Saturation (-20..120 V) back into the LinearSystem. With
the default quasi-static force path (models/piezo.py) ``external_force`` reaches the
outputs through a MatrixGain (x = x_V + F/k); the command never feeds through, and the
grinding force that closes the loop through ``position`` is a state output, so the loop
has no algebraic cycle.

Sensor noise comes from a ``RandomSource``. Its samples are reproducible once the
context is seeded: ``diagram.SetRandomContext(context, RandomGenerator(seed))``
(pydrake.common.RandomGenerator); a default context uses the source's per-instance
seed, which depends on how many RandomSources the process built before.
"""
from __future__ import annotations

from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (Adder, ConstantVectorSource, Demultiplexer, LinearSystem,
                                        MatrixGain, Multiplexer, RandomSource,
                                        Saturation)

from models import piezo as pz


def make_piezo(model: pz.PiezoModel, time_step: float = 1e-3):
    """Build the piezo + servo diagram (see module docstring for the ports)."""
    if not isinstance(model, pz.PiezoModel):
        raise ValueError(f"model must be a PiezoModel, got {type(model).__name__}")
    A, B, C, D = pz.servo_discrete(model, time_step)
    b = DiagramBuilder()
    cmd_limit = b.AddNamedSystem("command_limit", Saturation([model.command_min], [model.command_max]))
    mux = b.AddNamedSystem("servo_inputs", Multiplexer([1, 1, 1, 1]))
    servo = b.AddNamedSystem("servo_plant", LinearSystem(A, B, C, D, time_step))
    demux = b.AddNamedSystem("servo_outputs", Demultiplexer([1, 1, 1]))
    amp = b.AddNamedSystem("amplifier", Saturation([model.amplifier_min], [model.amplifier_max]))
    if model.sensor_noise_std > 0:
        noise = b.AddNamedSystem("strain_gauge_noise",
                                 RandomSource(RandomDistribution.kGaussian, 1, time_step))
    else:
        noise = b.AddNamedSystem("strain_gauge_noise", ConstantVectorSource([0.0]))

    b.Connect(cmd_limit.get_output_port(), mux.get_input_port(0))
    b.Connect(noise.get_output_port(0), mux.get_input_port(1))
    b.Connect(amp.get_output_port(), mux.get_input_port(2))
    b.Connect(mux.get_output_port(0), servo.get_input_port())
    b.ExportInput(cmd_limit.get_input_port(), "command_voltage")
    # the exported input feeds the servo and (quasi-static) the compliance gain directly
    b.ExportInput(mux.get_input_port(3), "external_force")
    if model.force_response == "quasi_static":
        # x = x_V + F/k reaches the outputs directly (models/piezo.py, force_feedthrough)
        gain = b.AddNamedSystem("force_compliance", MatrixGain(pz.force_feedthrough(model)[:, None]))
        total = b.AddNamedSystem("servo_sum", Adder(2, 3))
        b.ConnectInput("external_force", gain.get_input_port())
        b.Connect(servo.get_output_port(), total.get_input_port(0))
        b.Connect(gain.get_output_port(), total.get_input_port(1))
        b.Connect(total.get_output_port(), demux.get_input_port(0))
    else:
        b.Connect(servo.get_output_port(), demux.get_input_port(0))
    b.Connect(demux.get_output_port(2), amp.get_input_port())

    b.ExportOutput(demux.get_output_port(1), "position_measured")
    b.ExportOutput(demux.get_output_port(0), "position")
    b.ExportOutput(amp.get_output_port(), "amplifier_voltage")
    diagram = b.Build()
    diagram.set_name("piezo")
    return diagram
