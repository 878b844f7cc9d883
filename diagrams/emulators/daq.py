"""The cell's analog side in process: a :class:`systems.hardware.daq.FakeDaq` whose inputs
follow its outputs the way the settled devices would (``deburr emulate`` and the tests).

``make_cell_daq(piezo=PiezoModel(), spindle=SpindleModel(), scales=..., clock=None, sleep=None) -> FakeDaq``:

- piezo: the E-610 servo settled on its set point: the sensor monitor reads the command
  (0..10 V = 0..1 mm, the same map), the piezo-voltage monitor the amplifier voltage that
  holds that elongation without load (models/piezo.py, ``displacement_per_volt``), /10;
- spindle: the drive settled on its speed command, at zero load current;
- knob: encoder counts and torque-sensor volts stay where :meth:`FakeDaq.set_input` puts
  them (``knob.encoder``, ``knob.torque_sensor``): the hand is the test's;
- sample clock (``pacing: !DaqClock {emulated: true}``): edges at the configured rate on
  ``clock`` (default ``time.monotonic``), waited for with ``sleep``
  (systems.hardware.daq.MonotonicSampleClock); ``daq.sample_clock.stall(s)`` makes the
  next wait late on purpose, ``daq.sample_clock.overrun(s)`` every wait from then on.
"""
from __future__ import annotations

from models import piezo as pz
from models import spindle as sp
from systems.hardware.analog import PiezoScale, SpindleScale
from systems.hardware.daq import FakeDaq


def make_cell_daq(piezo: pz.PiezoModel | None = None, spindle: sp.SpindleModel | None = None,
                  piezo_scale: PiezoScale = PiezoScale(), spindle_scale: SpindleScale = SpindleScale(),
                  clock=None, sleep=None) -> FakeDaq:
    piezo = piezo or pz.PiezoModel()
    spindle = spindle or sp.SpindleModel()
    # command V -> elongation m -> monitor V; the voltage that holds it, through the /10 monitor
    m_per_cmd_v = piezo.setpoint_per_volt
    amp_per_cmd_v = m_per_cmd_v / piezo.displacement_per_volt / piezo_scale.amplifier_V_per_V
    zero_load_v = spindle.zero_load_current / spindle_scale.current_A_per_V

    def plant(out):
        y = {}
        if "piezo.command" in out:
            u = min(max(out["piezo.command"], 0.0), piezo.stroke / m_per_cmd_v)
            y["piezo.position_monitor"] = u * m_per_cmd_v / piezo_scale.monitor_m_per_V
            y["piezo.amplifier_monitor"] = u * amp_per_cmd_v
        if "spindle.speed_command" in out:
            y["spindle.speed_monitor"] = out["spindle.speed_command"]
            y["spindle.load_current"] = zero_load_v
        return y

    return FakeDaq(plant, clock=clock, sleep=sleep)
