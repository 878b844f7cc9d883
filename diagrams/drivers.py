"""Which driver builds each device of the cell: the ``drivers:`` mapping of a scenario.

Like ``model_drivers`` in manipulation's ``station.py``: a scenario (or a cell file) maps a
device name to a tagged driver config, e.g.

    drivers:
      ft_sensor: !SimFtSensor {}

and ``diagrams.cell.make_cell`` builds each device with the builder registered for its
config's type (``BUILDERS``). A device not named is simulated. Only simulated drivers
exist here; hardware drivers (``systems/hardware/``) add their tags to ``DriverConfig``
and their builders to ``BUILDERS`` with exactly the ports of the simulated twin (the
device table of ``docs/architecture.md``).
"""

import typing
from dataclasses import dataclass, field

#: The cell's devices, in build order.
DEVICES = ("hexapod", "piezo", "spindle", "knob", "ft_sensor")

#: Ports of a simulated device that only the simulated world connects (a hardware driver
#: has none of them): (inputs, outputs).
PHYSICAL_PORTS = {
    "hexapod": ((), ()),
    "piezo": (("tool_forces",), ("position",)),
    "spindle": (("tool_forces",), ()),
    "knob": (("hand_torque",), ("state",)),
    "ft_sensor": (("tool_forces",), ()),
}


@dataclass
class SimHexapod:
    """The simulated H-824 with the C-887's velocity-limited straight-line moves
    (systems/hexapod.py)."""


@dataclass
class SimPiezo:
    """The simulated P-602 with its E-610 PI servo (systems/piezo.py)."""


@dataclass
class SimSpindle:
    """The simulated speed-regulated spindle (systems/spindle.py)."""


@dataclass
class SimKnob:
    """The simulated 1-DOF haptic knob: motor, encoder, torque sensor (systems/knob.py)."""


@dataclass
class SimFtSensor:
    """The simulated ATI F/T sensor (systems/ft_sensor.py)."""


# --- hardware driver tags (issue 9; builders in diagrams/hardware.py) -------------------
@dataclass
class NetFtRdt:
    """ATI Net F/T over RDT/UDP (systems/hardware/netft.py). ``counts_per_force`` /
    ``counts_per_torque`` (counts per N, per N·m) left at 0 are read from the box's
    ``netftapi2.xml`` over HTTP (``http_port``)."""

    host: str = "192.168.1.1"
    port: int = 49152
    counts_per_force: float = 0.0
    counts_per_torque: float = 0.0
    http_port: int = 80
    stale_after_ms: float = 10.0  # docs/assumptions.md (A87)
    bias_on_start: bool = True


@dataclass
class PiGcsHexapod:
    """PI C-887 over GCS 2/TCP with pipython's socket gateway (systems/hardware/hexapod.py)."""

    host: str = "192.168.1.10"
    port: int = 50000
    timeout_ms: float = 250.0  # docs/assumptions.md (A88)
    stale_after_ms: float = 100.0  # docs/assumptions.md (A89)
    poll_period_ms: float = 5.0  # POS?/ONT? polling period, 0 = the control period; docs/assumptions.md (A157)


@dataclass
class NiDaqPiezo:
    """E-610 command, sensor monitor and piezo-voltage monitor on an NI DAQ
    (systems/hardware/analog.py PiezoDaq). ``emulated``: the in-process fake DAQ."""

    device: str = "Dev1"
    channels: typing.Dict[str, str] = field(default_factory=lambda: {
        "command": "ao0", "position_monitor": "ai0", "amplifier_monitor": "ai1"})
    emulated: bool = False


@dataclass
class NiDaqKnob:
    """Knob encoder (counter), torque sensor (AI) and motor command (AO) on an NI DAQ."""

    device: str = "Dev1"
    channels: typing.Dict[str, str] = field(default_factory=lambda: {
        "encoder": "ctr0", "torque_sensor": "ai2", "motor": "ao1"})
    emulated: bool = False


@dataclass
class NiDaqSpindle:
    """Spindle drive's speed command (AO), speed monitor and load current (AI) on an NI DAQ."""

    device: str = "Dev1"
    channels: typing.Dict[str, str] = field(default_factory=lambda: {
        "speed_command": "ao2", "speed_monitor": "ai3", "load_current": "ai4"})
    emulated: bool = False


HARDWARE_DRIVERS = (NetFtRdt, PiGcsHexapod, NiDaqPiezo, NiDaqKnob, NiDaqSpindle)
# --- end of the hardware driver tags ----------------------------------------------------

DriverConfig = typing.Union[SimHexapod, SimPiezo, SimSpindle, SimKnob, SimFtSensor,
                            NetFtRdt, PiGcsHexapod, NiDaqPiezo, NiDaqKnob, NiDaqSpindle]

#: The device each driver type serves.
DEVICE_OF = {SimHexapod: "hexapod", SimPiezo: "piezo", SimSpindle: "spindle",
             SimKnob: "knob", SimFtSensor: "ft_sensor",
             NetFtRdt: "ft_sensor", PiGcsHexapod: "hexapod", NiDaqPiezo: "piezo",
             NiDaqKnob: "knob", NiDaqSpindle: "spindle"}

#: The driver a device gets when the scenario names none.
DEFAULT_DRIVERS = {device: cls for cls, device in DEVICE_OF.items() if cls not in HARDWARE_DRIVERS}

#: Config type -> ``builder(config, models, scenario) -> System`` with the device's ports;
#: filled by diagrams/cell.py for the simulated drivers (it owns their construction).
BUILDERS: dict = {}


def _hardware_builder(config, models, scenario):
    """Hardware tags build through diagrams/hardware.py (imported only when used)."""
    from diagrams.hardware import build_hardware_driver

    return build_hardware_driver(config, models, scenario.time_step_s)


BUILDERS.update({cls: _hardware_builder for cls in HARDWARE_DRIVERS})


def is_simulated(config) -> bool:
    return type(config) in (SimHexapod, SimPiezo, SimSpindle, SimKnob, SimFtSensor)


def driver_for(scenario, device: str):
    """The driver config of ``device`` in ``scenario`` (the simulated one by default)."""
    cfg = (getattr(scenario, "drivers", None) or {}).get(device)
    return cfg if cfg is not None else DEFAULT_DRIVERS[device]()


def check_drivers(drivers: dict) -> list:
    """Messages for device names that do not exist and drivers given to the wrong device."""
    problems = []
    for device, cfg in (drivers or {}).items():
        if device not in DEVICES:
            problems.append(f"unknown device 'drivers.{device}'; expected one of: {', '.join(DEVICES)}")
            continue
        served = DEVICE_OF.get(type(cfg))
        if served is not None and served != device:
            problems.append(f"'drivers.{device}': !{type(cfg).__name__} drives the {served}, "
                            f"not the {device}")
    return problems
