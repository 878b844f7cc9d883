"""A small DAQ interface for the cell's analog and counter channels, no Drake.

:class:`Daq` is what the piezo, knob and spindle drivers use: named analog outputs
(V), analog inputs (V) and quadrature-encoder counters (counts), one sample on demand.
Two backends:

- :class:`NidaqmxDaq`: NI's ``nidaqmx`` package (NI-DAQmx Python API documentation:
  ``Task.ao_channels.add_ao_voltage_chan``, ``Task.ai_channels.add_ai_voltage_chan``,
  ``Task.ci_channels.add_ci_ang_encoder_chan`` with ``EncoderType.X_4`` and
  ``AngleUnits.TICKS``; ``Task.read()`` / ``Task.write()`` on-demand single samples, one
  task per channel, software-paced by the control loop). ``nidaqmx`` imports without
  NI's driver, but creating a task then raises ``DaqNotFoundError``: that becomes a
  :class:`DaqError` naming what is missing.
- :class:`FakeDaq`: in process, for tests and dry runs; a ``plant`` callable may turn
  the outputs written so far into the inputs read (diagrams/emulators/daq.py).

**Sample clock** (the control loop clocked by the DAQ, issue 9 part 2): a backend may
run a hardware-timed task whose sample clock paces the loop.
:meth:`Daq.start_sample_clock` starts it; :meth:`Daq.wait_for_next_sample_clock` blocks
until its next edge and returns ``True`` when it was called too late (the loop overran
one or more edges); :attr:`Daq.missed_sample_clocks` counts the edges the loop skipped
entirely. NI-DAQmx (C API reference, ``DAQmxWaitForNextSampleClock(taskHandle, timeout,
bool32 *isLate)``; only for tasks in hardware-timed single-point mode,
``DAQmx_Val_HWTimedSinglePoint`` = ``nidaqmx.constants.AcquisitionType.HW_TIMED_SINGLE_POINT``
= 12522; error/warning 209802 "Wait for Next Sample Clock detected one or more missed
sample clocks since the last call"; properties ``RealTime.ConvLateErrorsToWarnings`` and
``RealTime.WaitForNextSampClkWaitMode``).
nidaqmx-python (1.7, NI's package) sets up that task (``Task.timing.cfg_samp_clk_timing(
rate, source, sample_mode=AcquisitionType.HW_TIMED_SINGLE_POINT)``) but has no Python
method for the wait or the RealTime properties; :class:`NidaqmxDaq` calls those C
functions through nidaqmx's own loaded library (``nidaqmx._lib.lib_importer``), as
nidaqmx's ``_library_interpreter`` calls every other DAQmx function.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass


class DaqError(RuntimeError):
    """A DAQ channel cannot be created, read or written (one line, names the channel)."""


@dataclass(frozen=True)
class Channel:
    """One channel: ``kind`` "ao", "ai" or "ci", its physical name (``Dev1/ao0``) and
    voltage range (V; unused for counters)."""

    kind: str
    physical: str
    min_v: float = -10.0
    max_v: float = 10.0


class Daq:
    """The interface (both backends): add channels by a logical name, then read/write."""

    def add(self, name: str, channel: Channel) -> None:
        raise NotImplementedError

    def write(self, name: str, volts: float) -> None:
        raise NotImplementedError

    def read(self, name: str) -> float:
        raise NotImplementedError

    def read_counts(self, name: str) -> int:
        raise NotImplementedError

    def close(self) -> None:
        pass

    # -- the sample clock (module docstring) ------------------------------------------
    missed_sample_clocks: int = 0
    """Edges of the sample clock the loop skipped entirely since :meth:`start_sample_clock`."""

    def start_sample_clock(self, rate_hz: float, channel: str = "", source: str = "") -> None:
        """Start a hardware-timed clock at ``rate_hz`` (Hz). ``channel``: the physical
        channel of the timed task (a spare analog input; its readings are not used);
        ``source``: the clock's terminal, "" for the device's own timebase."""
        raise DaqError(f"{type(self).__name__} has no sample clock")

    def wait_for_next_sample_clock(self, timeout_s: float = 0.1) -> bool:
        """Block until the next sample clock edge; True if late (an edge passed since the
        previous call before this call was made: the loop overran its period)."""
        raise DaqError(f"{type(self).__name__} has no sample clock")

    def stop_sample_clock(self) -> None:
        pass

    @staticmethod
    def clip(channel: Channel, volts: float) -> float:
        return min(max(float(volts), channel.min_v), channel.max_v)


class MonotonicSampleClock:
    """A sample clock for :class:`FakeDaq`: edges at ``t0 + k / rate_hz`` (k = 1, 2, ...)
    on ``clock`` (s, default ``time.monotonic``), ``t0`` when started; waits with
    ``sleep``. Tests pass a virtual clock and sleep so that timing is theirs, not the
    machine's; :meth:`stall` makes the next wait start that much later (the loop
    overran), :meth:`overrun` every wait, so late and missed edges can be produced on
    purpose.

    Semantics as NI-DAQmx's wait (module docstring): a call before the next edge
    sleeps until it and is on time; a call after an edge it has not waited for returns
    at once, late, and the edges before the newest one that passed are missed."""

    def __init__(self, rate_hz: float, clock=None, sleep=None):
        if not rate_hz > 0:
            raise DaqError(f"sample clock rate must be > 0 Hz, got {rate_hz!r}")
        self.period = 1.0 / float(rate_hz)
        self._clock = clock or time.monotonic
        self._sleep = sleep or time.sleep
        self._t0 = self._clock()
        self._edge = 0          # the newest edge a wait returned at
        self._stall = 0.0
        self._overrun = 0.0
        self.missed = 0
        self.late = 0

    def stall(self, seconds: float) -> None:
        """The next wait begins ``seconds`` later (sleeps them first)."""
        self._stall += float(seconds)

    def overrun(self, seconds: float) -> None:
        """Every wait from now on begins ``seconds`` later (a loop whose ticks take that
        much longer); 0 ends it."""
        self._overrun = float(seconds)

    def wait(self, timeout_s: float) -> bool:
        stall = self._stall + self._overrun
        if stall > 0:
            self._sleep(stall)
            self._stall = 0.0
        now = self._clock()
        passed = math.floor((now - self._t0) / self.period + 1e-9)  # edges up to now
        if passed > self._edge:  # called after an edge it has not waited for: late
            self.missed += passed - self._edge - 1
            self.late += 1
            self._edge = passed
            return True
        self._edge += 1
        wait = self._t0 + self._edge * self.period - now
        if wait > timeout_s:
            raise DaqError(f"sample clock: no edge within {timeout_s * 1e3:g} ms")
        if wait > 0:
            self._sleep(wait)
        return False


class FakeDaq(Daq):
    """In-process DAQ. ``plant(outputs: dict name -> V) -> dict name -> V or counts``
    supplies the inputs on each read; :meth:`set_input` overrides one, :meth:`fail`
    makes every later call raise (a device pulled out)."""

    def __init__(self, plant=None, clock=None, sleep=None):
        self.channels: dict[str, Channel] = {}
        self.outputs: dict[str, float] = {}
        self.inputs: dict[str, float] = {}
        self.writes = 0
        self._plant = plant
        self._failure = ""
        self._clock_fn, self._sleep_fn = clock, sleep
        self.sample_clock: MonotonicSampleClock | None = None

    def add(self, name, channel):
        if channel.kind not in ("ao", "ai", "ci"):
            raise DaqError(f"DAQ channel {name!r}: kind must be ao, ai or ci, got {channel.kind!r}")
        self.channels[name] = channel
        if channel.kind == "ao":
            self.outputs[name] = 0.0
        else:
            self.inputs.setdefault(name, 0.0)

    def set_input(self, name: str, value: float) -> None:
        self.inputs[name] = float(value)

    def fail(self, message: str = "device removed") -> None:
        self._failure = message

    def _check(self, name, kind):
        if self._failure:
            raise DaqError(f"DAQ channel {name!r}: {self._failure}")
        ch = self.channels.get(name)
        if ch is None or ch.kind != kind:
            raise DaqError(f"DAQ channel {name!r} is not an {kind} channel of this DAQ")
        return ch

    def write(self, name, volts):
        ch = self._check(name, "ao")
        self.outputs[name] = self.clip(ch, volts)
        self.writes += 1

    def _refresh(self):
        if self._plant is not None:
            self.inputs.update(self._plant(self.outputs))

    def read(self, name):
        ch = self._check(name, "ai")
        self._refresh()
        return self.clip(ch, self.inputs[name])

    def read_counts(self, name):
        self._check(name, "ci")
        self._refresh()
        return int(self.inputs[name])

    def start_sample_clock(self, rate_hz, channel="", source=""):
        if self._failure:
            raise DaqError(f"DAQ sample clock: {self._failure}")
        self.sample_clock = MonotonicSampleClock(rate_hz, self._clock_fn, self._sleep_fn)

    def wait_for_next_sample_clock(self, timeout_s=0.1):
        if self._failure:
            raise DaqError(f"DAQ sample clock: {self._failure}")
        if self.sample_clock is None:
            raise DaqError("DAQ sample clock was not started")
        return self.sample_clock.wait(timeout_s)

    @property
    def missed_sample_clocks(self):
        return self.sample_clock.missed if self.sample_clock is not None else 0

    def stop_sample_clock(self):
        self.sample_clock = None

    def close(self):
        self._failure = self._failure or "closed"


class NidaqmxDaq(Daq):
    """NI-DAQmx backend (module docstring). ``device`` prefixes channel names given
    without one (``ao0`` -> ``Dev1/ao0``)."""

    def __init__(self, device: str = "Dev1"):
        try:
            import nidaqmx  # noqa: F401
            from nidaqmx import constants
        except ImportError:
            raise DaqError("the NI DAQ backend needs nidaqmx: pip install -e '.[hardware]'") from None
        self._nidaqmx, self._c = nidaqmx, constants
        self.device = device
        self._tasks = {}
        self.channels: dict[str, Channel] = {}
        self._clock_task = None
        self._clock_wait = None
        self._clock_period = 0.0
        self._last_edge_at = None
        self.missed_sample_clocks = 0

    def _physical(self, ch):
        return ch.physical if "/" in ch.physical else f"{self.device}/{ch.physical}"

    def add(self, name, channel):
        nidaqmx, c = self._nidaqmx, self._c
        phys = self._physical(channel)
        try:
            task = nidaqmx.Task(f"deburr_{name}")
            if channel.kind == "ao":
                task.ao_channels.add_ao_voltage_chan(phys, min_val=channel.min_v, max_val=channel.max_v)
            elif channel.kind == "ai":
                task.ai_channels.add_ai_voltage_chan(phys, min_val=channel.min_v, max_val=channel.max_v)
            elif channel.kind == "ci":
                task.ci_channels.add_ci_ang_encoder_chan(phys, decoding_type=c.EncoderType.X_4,
                                                         units=c.AngleUnits.TICKS)
            else:
                raise DaqError(f"DAQ channel {name!r}: kind must be ao, ai or ci, got {channel.kind!r}")
            task.start()
        except DaqError:
            raise
        except Exception as e:  # nidaqmx.errors.DaqNotFoundError, DaqError: one line for the user
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise DaqError(f"DAQ channel {name!r} ({phys}): {type(e).__name__}: {msg}") from None
        self._tasks[name] = task
        self.channels[name] = channel

    def _task(self, name):
        t = self._tasks.get(name)
        if t is None:
            raise DaqError(f"DAQ channel {name!r} was not added")
        return t

    def write(self, name, volts):
        try:
            self._task(name).write(self.clip(self.channels[name], volts))
        except DaqError:
            raise
        except Exception as e:
            raise DaqError(f"DAQ channel {name!r}: write failed: {e}") from None

    def read(self, name):
        try:
            return float(self._task(name).read())
        except DaqError:
            raise
        except Exception as e:
            raise DaqError(f"DAQ channel {name!r}: read failed: {e}") from None

    def read_counts(self, name):
        v = self.read(name)
        return int(round(v)) if math.isfinite(v) else 0

    # -- sample clock: NI-DAQmx hardware-timed single point (module docstring) ---------
    WAIT_FOR_INTERRUPT = 12523
    """DAQmx_Val_WaitForInterrupt of RealTime.WaitForNextSampClkWaitMode: "the most CPU
    efficient" mode (NI-DAQmx property reference); the alternative, Poll (12524), would
    hold a core of this shared machine."""
    WARNING_MISSED_SAMPLE_CLOCKS = 209802
    """DAQmxWarningWaitForNextSampClkDetectedMissedSampClk (an error, -209802, unless
    RealTime.ConvLateErrorsToWarnings is set)."""

    def start_sample_clock(self, rate_hz, channel="", source=""):
        import ctypes

        nidaqmx, c = self._nidaqmx, self._c
        if not rate_hz > 0:
            raise DaqError(f"DAQ sample clock: rate must be > 0 Hz, got {rate_hz!r}")
        phys = self._physical(Channel("ai", channel or "ai7"))
        try:
            from nidaqmx._lib import c_bool32, lib_importer

            task = nidaqmx.Task("deburr_sample_clock")
            task.ai_channels.add_ai_voltage_chan(phys)
            task.timing.cfg_samp_clk_timing(float(rate_hz), source=source,
                                            sample_mode=c.AcquisitionType.HW_TIMED_SINGLE_POINT)
            lib = lib_importer.windll
            conv = lib.DAQmxSetRealTimeConvLateErrorsToWarnings  # late: a warning, not an error
            conv.argtypes = [lib_importer.task_handle, c_bool32]
            self._check_code(conv(task._handle, c_bool32(True)), "RealTime.ConvLateErrorsToWarnings")
            mode = lib.DAQmxSetRealTimeWaitForNextSampClkWaitMode  # sleep on the interrupt, not poll
            mode.argtypes = [lib_importer.task_handle, ctypes.c_int32]
            self._check_code(mode(task._handle, self.WAIT_FOR_INTERRUPT), "RealTime.WaitForNextSampClkWaitMode")
            wait = lib.DAQmxWaitForNextSampleClock
            wait.argtypes = [lib_importer.task_handle, ctypes.c_double, ctypes.POINTER(c_bool32)]
            task.start()
        except DaqError:
            raise
        except Exception as e:  # DaqNotFoundError without NI-DAQmx, a device without HWTSP ...
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise DaqError(f"DAQ sample clock ({phys}, {rate_hz:g} Hz): {type(e).__name__}: {msg}") from None
        self._clock_task, self._clock_wait = task, wait
        self._is_late = c_bool32(False)
        self._is_late_ref = ctypes.byref(self._is_late)
        self._clock_period = 1.0 / float(rate_hz)
        self._last_edge_at = None
        self.missed_sample_clocks = 0

    def _check_code(self, code, what):
        if code < 0 and code != -self.WARNING_MISSED_SAMPLE_CLOCKS:
            raise DaqError(f"DAQ sample clock: {what} failed with DAQmx error {code}")

    def wait_for_next_sample_clock(self, timeout_s=0.1):
        if self._clock_task is None:
            raise DaqError("DAQ sample clock was not started")
        code = self._clock_wait(self._clock_task._handle, float(timeout_s), self._is_late_ref)
        self._check_code(code, "DAQmxWaitForNextSampleClock")
        now = time.monotonic()
        late = bool(self._is_late.value) or abs(code) == self.WARNING_MISSED_SAMPLE_CLOCKS
        if late and self._last_edge_at is not None:
            # DAQmx says late, not how late: the edges skipped, from the time since the last one
            self.missed_sample_clocks += max(0, round((now - self._last_edge_at) / self._clock_period) - 1)
        self._last_edge_at = now
        return late

    def stop_sample_clock(self):
        if self._clock_task is not None:
            try:
                self._clock_task.stop()
                self._clock_task.close()
            except Exception:  # stopping is best effort
                pass
            self._clock_task = None

    def close(self):
        self.stop_sample_clock()
        for t in self._tasks.values():
            try:
                t.stop()
                t.close()
            except Exception:  # closing is best effort
                pass
        self._tasks.clear()
