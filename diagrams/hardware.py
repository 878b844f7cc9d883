"""Hardware glue: builders of the hardware driver tags, cell files, ``hardware check``,
the paced and watched run, and the emulators for a dry run.

The tags live in diagrams/drivers.py (``!NetFtRdt``, ``!PiGcsHexapod``, ``!NiDaqPiezo``,
``!NiDaqKnob``, ``!NiDaqSpindle``); their builder is :func:`build_hardware_driver`.

A **cell file** is YAML loaded with ``yaml_load_typed`` into :class:`CellFile`; its
``drivers:`` mapping replaces the scenario's (any mix of simulated and hardware tags;
a device it does not name keeps the scenario's driver):

```yaml
name: lab_cell
drivers:
  ft_sensor: !NetFtRdt {host: 192.168.1.1, port: 49152, counts_per_force: 1000000, counts_per_torque: 1000000}
  hexapod: !PiGcsHexapod {host: 192.168.1.10, port: 50000}
  piezo: !NiDaqPiezo {device: Dev1, channels: {command: ao0, position_monitor: ai0, amplifier_monitor: ai1}}
  knob: !NiDaqKnob {device: Dev1, channels: {encoder: ctr0, torque_sensor: ai2, motor: ao1}}
  spindle: !NiDaqSpindle {device: Dev1, channels: {speed_command: ao2, speed_monitor: ai3, load_current: ai4}}
watchdog: {max_late_ms: 5.0, max_late_ticks_per_s: 100}
pacing: !DaqClock {device: Dev1, rate_hz: 1000, channel: ai7}   # or !RealtimeRate {rate: 1.0}
```

``pacing`` (a tagged union, systems/hardware/pacing.py): ``!RealtimeRate {rate: 1.0}``
(the default: Drake's ``set_target_realtime_rate``) or ``!DaqClock {device, rate_hz,
channel, source, timeout_ms, emulated}``: one tick per edge of that DAQ's hardware-timed
sample clock (NI-DAQmx hardware-timed single point on ``channel``, a spare analog input;
``source`` "" = the device's timebase, or a terminal such as ``/Dev1/PFI0`` for an
external clock); ``rate_hz`` must be the scenario's control rate. Ticks that run after
their clock edge count against ``watchdog.max_late_ticks_per_s``.

``counts_per_force`` / ``counts_per_torque`` left at 0 are read from the box's
``netftapi2.xml`` over HTTP (``cfgcpf``, ``cfgcpt``, ``cfgfu``, ``cfgtu``; ATI manual
9620-05-NET FT). ``emulated: true`` on a NiDaq tag uses the in-process fake DAQ of
diagrams/emulators/daq.py instead of NI-DAQmx.
"""

import json
import signal
import threading
import time
import typing
import urllib.request
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict

import yaml

from diagrams import drivers as drv_tags

# this module stays light to import (no Drake, no models at import time): the recording
# writer process of hardware runs imports it

DEVICES = drv_tags.DEVICES


class CellFileError(ValueError):
    """A cell file is malformed or names a device it cannot drive (file and key named)."""


@dataclass
class WatchdogConfig:
    max_late_ms: float = 5.0  # docs/assumptions.md (A92)
    max_late_ticks_per_s: int = 100  # DAQ-clocked runs only; docs/assumptions.md (A158)


@dataclass
class RealtimeRate:
    """Pace with Drake's ``Simulator.set_target_realtime_rate(rate)``."""

    rate: float = 1.0


@dataclass
class DaqClock:
    """One tick per sample clock edge of the DAQ ``device`` (systems/hardware/pacing.py);
    ``emulated``: the in-process fake DAQ's clock (diagrams/emulators/daq.py)."""

    device: str = "Dev1"
    rate_hz: float = 1000.0
    channel: str = "ai7"  # a spare analog input owns the timed task; docs/assumptions.md (A159)
    source: str = ""
    timeout_ms: float = 100.0  # no edge within it: the clock stopped; docs/assumptions.md (A160)
    emulated: bool = False


Pacing = typing.Union[RealtimeRate, DaqClock]


@dataclass
class CellFile:
    name: str = "cell"
    drivers: Dict[str, drv_tags.DriverConfig] = field(default_factory=dict)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    pacing: Pacing = field(default_factory=RealtimeRate)


def load_cell_file(path) -> CellFile:
    """Load and check a cell file; CellFileError names the file and the key."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise CellFileError(f"{path}: cannot read the cell file: {e.strerror}") from None
    from pydrake.common.yaml import yaml_load_typed

    try:
        cell = yaml_load_typed(schema=CellFile, data=text, defaults=CellFile())
    except (RuntimeError, ValueError, yaml.YAMLError) as e:
        raise CellFileError(f"{path}: {str(e).splitlines()[0]}") from None
    problems = drv_tags.check_drivers(cell.drivers)
    if problems:
        raise CellFileError(f"{path}: {problems[0]}")
    if not cell.watchdog.max_late_ms > 0:
        raise CellFileError(f"{path}: watchdog.max_late_ms must be > 0 ms, got {cell.watchdog.max_late_ms}")
    if cell.watchdog.max_late_ticks_per_s < 0:
        raise CellFileError(f"{path}: watchdog.max_late_ticks_per_s must be >= 0, "
                            f"got {cell.watchdog.max_late_ticks_per_s}")
    pacing = cell.pacing
    if isinstance(pacing, RealtimeRate) and not pacing.rate > 0:
        raise CellFileError(f"{path}: pacing: !RealtimeRate rate must be > 0, got {pacing.rate}")
    if isinstance(pacing, DaqClock):
        if not pacing.rate_hz > 0:
            raise CellFileError(f"{path}: pacing: !DaqClock rate_hz must be > 0 Hz, got {pacing.rate_hz}")
        if not pacing.timeout_ms > 0:
            raise CellFileError(f"{path}: pacing: !DaqClock timeout_ms must be > 0 ms, got {pacing.timeout_ms}")
    return cell


def hardware_devices(drivers: dict) -> dict:
    """{device: tag} of the devices a ``drivers:`` mapping puts on hardware."""
    return {d: c for d, c in (drivers or {}).items() if isinstance(c, drv_tags.HARDWARE_DRIVERS)}


# -- Net F/T calibration over HTTP ------------------------------------------------------
_N_PER_FORCE_UNIT = {1: 4.4482216152605, 2: 1.0, 3: 4448.2216152605, 4: 1000.0, 5: 9.80665, 6: 0.00980665}
_NM_PER_TORQUE_UNIT = {1: 0.112984829, 2: 1.3558179483, 3: 1.0, 4: 0.001, 5: 0.0980665, 6: 1000.0}
"""ATI unit codes of ``cfgfu`` (lbf, N, klbf, kN, kgf, gf) and ``cfgtu`` (lbf·in, lbf·ft,
N·m, N·mm, kgf·cm, kN·m), manual 9620-05-NET FT, as N and N·m per unit."""


def parse_netft_calibration(xml_text: str) -> tuple[float, float]:
    """(counts per N, counts per N·m) from a netftapi2.xml document."""
    root = ET.fromstring(xml_text)

    def value(tag, conv=float):
        node = root.find(f".//{tag}")
        if node is None or not (node.text or "").strip():
            raise ValueError(f"netftapi2.xml has no <{tag}>")
        return conv(node.text.strip())

    cpf, cpt = value("cfgcpf"), value("cfgcpt")
    fu = value("cfgfu", int) if root.find(".//cfgfu") is not None else 2
    tu = value("cfgtu", int) if root.find(".//cfgtu") is not None else 3
    if fu not in _N_PER_FORCE_UNIT or tu not in _NM_PER_TORQUE_UNIT:
        raise ValueError(f"netftapi2.xml: unknown force/torque unit codes cfgfu={fu}, cfgtu={tu}")
    return cpf / _N_PER_FORCE_UNIT[fu], cpt / _NM_PER_TORQUE_UNIT[tu]


def read_netft_calibration(host: str, http_port: int = 80, timeout_s: float = 2.0) -> tuple[float, float]:
    url = f"http://{host}:{http_port}/netftapi2.xml"
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as r:
            return parse_netft_calibration(r.read().decode("utf-8", errors="replace"))
    except (OSError, ValueError, ET.ParseError) as e:
        raise CellFileError(f"ft_sensor: cannot read the calibration from {url}: {e}; "
                            "give counts_per_force and counts_per_torque in the cell file") from None


# -- builders -----------------------------------------------------------------------
@dataclass
class DeviceModels:
    """The device models a driver needs (diagrams.world.CellModels has the same
    attributes; these defaults serve a ``hardware check`` without a scenario)."""

    hexapod: object = None
    piezo: object = None
    knob: object = None
    spindle: object = None
    ft_sensor: object = None

    def __post_init__(self):
        from models import ft_sensor, hexapod, knob, piezo, spindle

        self.hexapod = self.hexapod or hexapod.HexapodModel()
        self.piezo = self.piezo or piezo.PiezoModel()
        self.knob = self.knob or knob.KnobModel()
        self.spindle = self.spindle or spindle.SpindleModel()
        self.ft_sensor = self.ft_sensor or ft_sensor.FtSensorModel()


_DAQS: dict = {}
"""(device name, emulated) -> the one open Daq all DAQ-wired drivers of a process share."""


def register_daq(device: str, emulated: bool, daq) -> None:
    """Use ``daq`` for every driver and clock naming ``device`` (and ``emulated``) until
    :func:`close_daqs`: a dry run or a test with its own fake DAQ (e.g. on a virtual clock)."""
    _DAQS[(device, bool(emulated))] = daq


def _daq(cfg, models):
    key = (cfg.device, cfg.emulated)
    daq = _DAQS.get(key)
    if daq is None:
        if cfg.emulated:
            from diagrams.emulators.daq import make_cell_daq

            daq = make_cell_daq(models.piezo, models.spindle)
        else:
            from systems.hardware.daq import NidaqmxDaq

            daq = NidaqmxDaq(cfg.device)
        _DAQS[key] = daq
    return daq


def _build_netft(cfg, models, dt):
    from systems.hardware.netft import NetFtSensor
    from systems.hardware.rdt import RdtClient

    cpf, cpt = cfg.counts_per_force, cfg.counts_per_torque
    if cpf <= 0 or cpt <= 0:
        cpf, cpt = read_netft_calibration(cfg.host, cfg.http_port)
    client = RdtClient(cfg.host, cfg.port, cpf, cpt)
    return NetFtSensor(client, dt, stale_after_s=cfg.stale_after_ms * 1e-3, bias_on_start=cfg.bias_on_start)


def _build_gcs(cfg, models, dt):
    from systems.hardware.gcs import GcsHexapodClient
    from systems.hardware.hexapod import PiGcsHexapod

    poll = cfg.poll_period_ms * 1e-3 if cfg.poll_period_ms > 0 else dt
    client = GcsHexapodClient(cfg.host, cfg.port, poll_period_s=poll, timeout_s=cfg.timeout_ms * 1e-3)
    # VLS = the model's velocity (the feed rate of a scenario, thesis §6.1.1)
    return PiGcsHexapod(client, models.hexapod, dt, velocity_m_per_s=models.hexapod.max_velocity,
                        stale_after_s=cfg.stale_after_ms * 1e-3)


def _build_nidaq(cls_name, model_name):
    def build(cfg, models, dt):
        from systems.hardware import analog

        return getattr(analog, cls_name)(_daq(cfg, models), getattr(models, model_name), dict(cfg.channels), dt)

    return build


BUILDERS = {
    drv_tags.NetFtRdt: _build_netft,
    drv_tags.PiGcsHexapod: _build_gcs,
    drv_tags.NiDaqPiezo: _build_nidaq("PiezoDaq", "piezo"),
    drv_tags.NiDaqKnob: _build_nidaq("KnobDaq", "knob"),
    drv_tags.NiDaqSpindle: _build_nidaq("SpindleDaq", "spindle"),
}
"""Hardware tag type -> builder(config, models, time_step) -> driver system."""


def build_hardware_driver(cfg, models, time_step: float):
    """The driver of a hardware tag; every error is a HardwareError naming the device."""
    from systems.hardware.daq import DaqError
    from systems.hardware.gcs import HardwareError

    device = drv_tags.DEVICE_OF[type(cfg)]
    try:
        return BUILDERS[type(cfg)](cfg, models, time_step)
    except (HardwareError, DaqError, CellFileError, ValueError, OSError) as e:
        msg = str(e)
        raise HardwareError(msg if msg.startswith(device) else f"{device}: {msg}") from None


def close_driver(driver) -> None:
    """Stop a driver's streams and threads and close its connection (best effort); a
    shared DAQ is closed by :func:`close_daqs`."""
    client = getattr(driver, "client", None)
    if client is not None:
        try:
            client.close()
        except OSError:
            pass


def close_daqs() -> None:
    for daq in _DAQS.values():
        daq.close()
    _DAQS.clear()


def driver_report(driver) -> dict:
    try:
        return driver.report()
    except Exception as e:  # a report must never hide the others
        return {"device": driver.get_name(), "error": str(e)}


# -- a paced, watched run -------------------------------------------------------------
class _SigintToWatchdog:
    """Ctrl-C asks the watchdog for the safe state instead of raising mid-tick."""

    def __init__(self, watchdog):
        self._wd = watchdog
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self._wd.request_stop("interrupted (Ctrl-C)")

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def make_watchdog(cell: CellFile, drivers: dict, clock=None):
    """The watchdog of ``cell`` over ``drivers`` (its ``watchdog:`` bounds)."""
    from systems.hardware.watchdog import Watchdog

    return Watchdog(drivers, max_late_s=cell.watchdog.max_late_ms * 1e-3, clock=clock,
                    max_late_ticks_per_s=cell.watchdog.max_late_ticks_per_s)


def check_pacing(cell: CellFile, time_step: float) -> None:
    """CellFileError if a ``!DaqClock`` does not tick at the control rate ``1 / time_step``."""
    p = cell.pacing
    if isinstance(p, DaqClock) and abs(p.rate_hz * time_step - 1.0) > 1e-9:
        raise CellFileError(f"cell {cell.name!r}: pacing: !DaqClock rate_hz {p.rate_hz:g} is not the control "
                            f"rate {1.0 / time_step:g} Hz (time_step_s {time_step:g})")


def make_pacer(cell: CellFile, watchdog, time_step: float, models=None):
    """The pacer of ``cell.pacing`` (systems/hardware/pacing.py); a ``!DaqClock`` uses the
    DAQ its devices share (the same ``device`` and ``emulated``). A clock rate that is not
    the control rate is a CellFileError."""
    from systems.hardware.pacing import RealtimePacer, SampleClockPacer

    pacing = cell.pacing
    if isinstance(pacing, RealtimeRate):
        return RealtimePacer(pacing.rate)
    check_pacing(cell, time_step)
    return SampleClockPacer(_daq(pacing, models or DeviceModels()), pacing.rate_hz, time_step, watchdog,
                            timeout_s=pacing.timeout_ms * 1e-3, channel=pacing.channel, source=pacing.source)


def run_watched(simulator, watchdog, duration_s: float, realtime_rate: float = 1.0, advance=None,
                pacer=None) -> dict:
    """Advance ``simulator`` to ``duration_s`` paced by ``pacer`` (default: Drake's
    real-time rate ``realtime_rate``; systems/hardware/pacing.py) with ``watchdog``
    (systems/hardware/watchdog.py) as its monitor; whatever ends the run (completion, a
    trip, Ctrl-C, an exception) the cell ends in its safe state. ``advance(simulator,
    t_end)`` replaces ``pacer.advance_to`` (a runner that drains recordings in chunks
    calls ``pacer.advance_to`` per chunk).

    Returns {"outcome": "completed" | "stopped", "stop_reason", "stopped_at_s",
    "safe_state": {device: acknowledged}, "timing": lateness and period stats and the
    pacing (mode; late ticks and missed sample clocks when clocked by the DAQ), "error"}.
    """
    from systems.hardware.pacing import RealtimePacer

    pacer = pacer or RealtimePacer(realtime_rate)
    simulator.set_monitor(pacer.wrap_monitor(watchdog.monitor))
    advance = advance or pacer.advance_to
    error = None
    with _SigintToWatchdog(watchdog):
        try:
            pacer.begin(simulator)
            simulator.ResetStatistics()  # pace from now on, not from Initialize (drivers took time to start)
            advance(simulator, duration_s)  # a watchdog trip ends it early, its reason recorded
        except KeyboardInterrupt:
            watchdog.trip("interrupted (Ctrl-C)", simulator.get_context().get_time())
        except Exception as e:  # a driver or the diagram failed: safe state first, then report
            error = e
            watchdog.trip(f"error: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}",
                          simulator.get_context().get_time())
        finally:
            pacer.end()
    simulator.clear_monitor()
    reason = watchdog.reason
    results = watchdog.safe_state()  # also at completion: piezo retracted, spindle stopped, ...
    return {"outcome": "stopped" if reason else "completed", "stop_reason": reason or None,
            "stopped_at_s": watchdog.tripped_at if reason else None, "safe_state": results,
            "timing": {**watchdog.timing(), **pacer.report()}, "error": None if error is None else str(error)}


# -- hardware check -------------------------------------------------------------------
def _hold_input(device, driver):
    """A constant input that keeps the device still during a check."""
    import numpy as np

    if device == "hexapod":
        return driver.client.latest().pose  # hold where it is
    return np.zeros(driver.get_input_port(0).size()) if driver.num_input_ports() else None


def check_cell(cell: CellFile, duration_s: float = 0.5, time_step: float = 1e-3, models=None) -> list:
    """Open every hardware device of ``cell``, run it paced for ``duration_s`` holding
    still, and report per device: identity, measured rate, status, lost packets, fault
    (``ok`` False on any); a device that cannot be opened reports why. Every opened
    device ends in its safe state. The last entry, ``device: "timing"``, has the ticks'
    lateness and period."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    models = models or DeviceModels()
    reports, drivers = [], {}
    try:
        for device, cfg in hardware_devices(cell.drivers).items():
            try:
                drivers[device] = build_hardware_driver(cfg, models, time_step)
            except Exception as e:
                reports.append({"device": device, "driver": type(cfg).__name__, "ok": False, "fault": str(e)})
        if not drivers:
            return reports
        b = DiagramBuilder()
        for device, drv in drivers.items():
            b.AddNamedSystem(device, drv)
            u = _hold_input(device, drv)
            if u is not None:
                src = b.AddSystem(ConstantVectorSource(u))
                b.Connect(src.get_output_port(), drv.get_input_port(0))
        wd = make_watchdog(cell, drivers)
        try:
            sim = Simulator(b.Build())
            sim.Initialize()
            run = run_watched(sim, wd, duration_s, pacer=make_pacer(cell, wd, time_step, models))
        except Exception as e:  # e.g. an unreferenced hexapod refused in initialization
            wd.trip(str(e))
            run = {"stop_reason": wd.reason, "timing": wd.timing()}
        stop = run.get("stop_reason") or ""
        for device, drv in drivers.items():
            rep = driver_report(drv)
            if drv.HasOutputPort("status"):  # the device's status port at the last tick
                rep["status"] = float(drv.GetOutputPort("status").Eval(drv.GetMyContextFromRoot(sim.get_context()))[0])
            fault = getattr(drv, "fault", "") or ""
            if stop.startswith(device) or (device in stop and not fault):
                fault = fault or stop
            rep.update({"ok": not fault, "fault": fault})
            reports.append(rep)
        reports.append({"device": "timing", "ok": not stop or any(stop.startswith(d) for d in drivers),
                        "stop_reason": stop or None, **run.get("timing", {})})
        return reports
    finally:
        for drv in drivers.values():
            close_driver(drv)
        close_daqs()


def format_check(reports: list) -> str:
    """One line per device for ``deburr hardware check``."""
    lines = []
    for r in reports:
        if r["device"] == "timing":
            lat = r.get("lateness_ms")
            timing = (f"lateness p50 {lat['p50']:.3f} / p99 {lat['p99']:.3f} / max {lat['max']:.3f} ms, "
                      f"{r['ticks_late_over_1ms']} over 1 ms" if lat else "no timing")
            if r.get("pacing") == "daq_clock":
                timing += (f"; DAQ clock {r['rate_hz']:g} Hz: {r['late_ticks']} late ticks, "
                           f"{r['sample_clocks_missed']} sample clocks missed")
            lines.append(f"{'timing':10s} {'ok' if r['ok'] else 'FAULT':5s} ticks {r.get('ticks', 0)}, {timing}"
                         + (f"; stopped: {r['stop_reason']}" if r.get("stop_reason") else ""))
            continue
        bits = [f"{k} {r[k]}" for k in ("identity", "address", "received", "lost_packets", "out_of_order",
                                        "polls", "status_word", "channels") if r.get(k) not in (None, "")]
        if r.get("rate_hz"):
            bits.append(f"rate {r['rate_hz']:.0f} Hz")
        lines.append(f"{r['device']:10s} {'ok' if r['ok'] else 'FAULT':5s} " + ", ".join(bits)
                     + (f"; {r['fault']}" if r.get("fault") else ""))
    return "\n".join(lines)


# -- emulators for a dry run ----------------------------------------------------------
def start_emulators(ft_port: int = 49152, gcs_port: int = 50000, http_port=None):
    """Start the RDT and GCS 2 emulators on 127.0.0.1; returns (netft, gcs)."""
    from diagrams.emulators.gcs import GcsEmulator
    from diagrams.emulators.netft import NetFtEmulator

    ft = NetFtEmulator(port=ft_port, http_port=http_port)
    try:
        gcs = GcsEmulator(port=gcs_port)
    except OSError:
        ft.close()
        raise
    return ft, gcs


def emulated_cell_yaml(ft, gcs, stale_after_ms: float = 10.0, max_late_ms: float = 5.0,
                       hexapod: bool = True, daq_clock: bool = False, max_late_ticks_per_s: int = 100) -> str:
    """A cell file driving every device through the running emulators (``ft``, ``gcs``:
    anything with their ``port``, ``cpf``, ``cpt``); ``hexapod=False`` leaves the
    hexapod simulated (no pipython needed); ``daq_clock=True`` paces the loop by the fake
    DAQ's sample clock (``pacing: !DaqClock {emulated: true}``)."""
    hexapod_line = (f"  hexapod: !PiGcsHexapod {{host: 127.0.0.1, port: {gcs.port}, "
                    f"stale_after_ms: {10 * stale_after_ms:g}}}\n") if hexapod else ""
    return (f"name: emulated\n"
            f"watchdog: {{max_late_ms: {max_late_ms:g}, max_late_ticks_per_s: {max_late_ticks_per_s:d}}}\n"
            + ("pacing: !DaqClock {emulated: true}\n" if daq_clock else "") +
            f"drivers:\n"
            f"  ft_sensor: !NetFtRdt {{host: 127.0.0.1, port: {ft.port}, counts_per_force: {ft.cpf:g}, "
            f"counts_per_torque: {ft.cpt:g}, stale_after_ms: {stale_after_ms:g}}}\n"
            + hexapod_line +
            f"  piezo: !NiDaqPiezo {{emulated: true}}\n"
            f"  knob: !NiDaqKnob {{emulated: true}}\n"
            f"  spindle: !NiDaqSpindle {{emulated: true}}\n")


# -- deburr run SCENARIO --cell CELL.yaml ---------------------------------------------
def _recording_writer(path, attrs, queue):
    """The writer process of :class:`RecordingProcess`: one diagrams.recording.Recording."""
    from diagrams.recording import Recording

    rec = Recording(path, attrs=attrs)
    try:
        while True:
            op, *args = queue.get()
            if op == "close":
                break
            getattr(rec, op)(*args)
    finally:
        rec.close()


class RecordingProcess:
    """diagrams.recording.Recording's interface (create, append, flush, close), written by
    a separate process: HDF5 appends of one simulated second cost 0.2-0.4 s on this
    project's machine, which in the control process would stall the 1 kHz loop (and trip
    the watchdog); handing the arrays over a queue costs about a millisecond."""

    def __init__(self, path, attrs=None):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")  # never fork a process with driver threads running
        self._queue = ctx.Queue()
        self._proc = ctx.Process(target=_recording_writer, args=(str(path), dict(attrs or {}), self._queue),
                                 name="recording-writer", daemon=True)
        self._proc.start()

    def create(self, name, size, units=""):
        self._queue.put(("create", name, size, units))

    def append(self, name, t, data):
        if len(t):
            self._queue.put(("append", name, t, data))

    def flush(self):
        self._queue.put(("flush",))

    def close(self, timeout_s: float = 60.0):
        """Finish writing (waits for the writer: the recording is complete on return)."""
        if self._proc is not None:
            self._queue.put(("close",))
            self._proc.join(timeout_s)
            self._proc = None


def scenario_on_cell(scenario, cell: CellFile):
    """``scenario`` with the cell file's drivers in place of its own (per device)."""
    import dataclasses

    return dataclasses.replace(scenario, drivers={**(scenario.drivers or {}), **cell.drivers})


def summarize_measured(scenario, series, sim_time, wall_time, outcome) -> dict:
    """The figures a run without ``truth.*`` can give (from the displayed forces, eq.
    6.1-6.4, and the measured signals), and the list of those it cannot."""
    import math

    import numpy as np

    from diagrams.outputs import json_safe
    from diagrams.run import SETTLE_S
    from models.force_metrics import BAND_N, first_contact_time, in_band_fraction

    td, f = series["display.forces"]
    t_contact = first_contact_time(td, f[:, 0])
    after = t_contact + SETTLE_S if math.isfinite(t_contact) else 0.0
    return json_safe({
        "scenario": scenario.name, "sim_time_s": float(sim_time), "wall_time_s": float(wall_time),
        "realtime_factor": float(sim_time / wall_time) if wall_time > 0 else float("nan"),
        "outcome": outcome,
        "max_normal_force_N": float(f[:, 0].max()) if len(f) else None,
        "max_resultant_force_N": float(np.hypot(f[:, 0], f[:, 1]).max()) if len(f) else None,
        "forces_from": "display.forces (measured wrench, eq. 6.1-6.4)",
        "normal_force_in_band_fraction": in_band_fraction(td, f[:, 0], BAND_N, after_s=after),
        "normal_force_band_N": list(BAND_N), "in_band_judged_after_s": float(after),
        "first_contact_s": t_contact,
        "unavailable": {"form_error_um": "needs the workpiece surface (simulated world only); "
                                         "measure the part after the run",
                        "ground_length_mm": "needs the simulated workpiece surface",
                        "truth.*": "ground truth exists in simulation only"},
    })


def run_on_cell(scenario, cell: CellFile, out_dir, progress: bool = True) -> dict:
    """Run ``scenario`` on the cell that ``cell`` describes (diagrams/run.py's outputs);
    with hardware devices, paced by ``cell.pacing`` under the watchdog, and the
    stop reason, tick timing and device reports under ``hardware`` in summary.json. The
    recording is flushed every simulated second and closed whatever ends the run."""
    import math

    import numpy as np
    from pydrake.systems.analysis import Simulator

    from diagrams import plots
    from diagrams.run import CHUNK_S, drain, run_scenario, summarize, write_dot
    from diagrams.scenario import dump_scenario
    from diagrams.software import build

    scenario = scenario_on_cell(scenario, cell)
    hw_devices = hardware_devices(scenario.drivers)
    if not hw_devices:
        return run_scenario(scenario, out_dir, progress=progress)
    check_pacing(cell, scenario.time_step_s)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(dump_scenario(scenario))
    built = None
    try:
        built = build(scenario)
        drivers = {d: built.cell.devices[d] for d in hw_devices}
        wd = make_watchdog(cell, drivers)
        pacer = make_pacer(cell, wd, scenario.time_step_s, built.cell.models)  # before any device moves
        write_dot(built.diagram, out)
        simulator = Simulator(built.diagram)
        context = simulator.get_mutable_context()
        built.seed(context, scenario)
        simulator.Initialize()  # drivers start: streaming, referencing check, VLS
    except Exception:
        if built is not None:
            for d in hw_devices:
                dev = built.cell.devices.get(d)
                if dev is not None and hasattr(dev, "safe_stop"):
                    dev.safe_stop()
                    close_driver(dev)
        close_daqs()
        raise
    rec = RecordingProcess(out / "recording.h5", attrs={"scenario": scenario.name, "cell": cell.name,
                                                        "hardware": ",".join(sorted(hw_devices))})
    for name, (sink, units) in built.loggers.items():
        rec.create(name, sink.get_input_port().size(), units)
    keep: dict = {}
    duration = float(scenario.duration_s)

    def advance(sim, t_end):
        for k in range(1, max(1, math.ceil(t_end / CHUNK_S - 1e-9)) + 1):
            pacer.advance_to(sim, min(t_end, k * CHUNK_S))
            drain(built.loggers, context, rec, keep)
            if wd.reason:
                break
            if progress:
                print(f"{scenario.name}: {sim.get_context().get_time():.0f} / {t_end:.0f} s", flush=True)

    wall0 = time.perf_counter()
    try:
        run = run_watched(simulator, wd, duration, advance=advance, pacer=pacer)
    finally:
        wall = time.perf_counter() - wall0
        try:
            drain(built.loggers, context, rec, keep)
        finally:
            rec.close()
        reports = {d: driver_report(drv) for d, drv in drivers.items()}
        for drv in drivers.values():
            close_driver(drv)
        close_daqs()
    series = {n: (np.concatenate([c[0] for c in ch]), np.concatenate([c[1] for c in ch], axis=1).T)
              for n, ch in keep.items()}
    outcome = run["outcome"]
    if "truth.forces" in series and built.cell.grinding is not None:
        summary = summarize(scenario, series, built.initial_surface, built.surface(context),
                            sim_time=context.get_time(), wall_time=wall, outcome=outcome)
    else:
        summary = summarize_measured(scenario, series, context.get_time(), wall, outcome)
    summary["hardware"] = {"cell": cell.name, "devices": sorted(hw_devices), "stop_reason": run["stop_reason"],
                           "stopped_at_s": run["stopped_at_s"], "safe_state": run["safe_state"],
                           "tick_timing": run["timing"], "device_reports": reports, "error": run["error"]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    plots.plot_forces(series, out / "forces.png", title=f"{scenario.name} on {cell.name}: normal force")
    plots.plot_knob_piezo(series, out / "knob_piezo.png")
    return summary
