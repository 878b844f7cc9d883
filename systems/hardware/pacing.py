"""Pacing of a hardware run: Drake's real-time rate, or one tick per DAQ sample clock edge.

Issue 9 part 2: "Pacing at 1 kHz (Drake's real-time rate, or clocked by the DAQ where
present)". A pacer advances a Simulator (the whole cell is discrete at the control
period, so one Simulator step is one control tick) and is driven by
diagrams/hardware.py ``run_watched``:

- :class:`RealtimePacer` ``(rate=1.0)``: ``Simulator.set_target_realtime_rate``; Drake
  sleeps when the simulation is ahead of the wall clock.
- :class:`SampleClockPacer` ``(daq, rate_hz, time_step, watchdog, timeout_s=0.1)``: the
  DAQ's hardware-timed sample clock (systems/hardware/daq.py) paces the loop, no
  real-time rate: each tick waits for the next edge, then advances one tick. A late
  wait (the loop overran an edge) runs the tick at once, plus one catch-up tick per edge
  skipped entirely, so simulated time stays ``edges x period`` (the DAQ's sample k is
  the loop's tick k); the late ticks go to the watchdog
  (:meth:`systems.hardware.watchdog.Watchdog.count_late_ticks`). A wait with no edge
  within ``timeout_s`` (the clock stopped, the device removed) raises DaqError: the
  run stops in the safe state.
"""
from __future__ import annotations

import math


class RealtimePacer:
    """Drake's real-time rate (module docstring)."""

    def __init__(self, rate: float = 1.0):
        if not rate > 0:
            raise ValueError(f"real-time rate must be > 0, got {rate!r}")
        self.rate = float(rate)

    def begin(self, simulator) -> None:
        simulator.set_target_realtime_rate(self.rate)

    def advance_to(self, simulator, t_end: float) -> None:
        simulator.AdvanceTo(t_end)

    def end(self) -> None:
        pass

    def report(self) -> dict:
        return {"pacing": "realtime_rate", "realtime_rate": self.rate}


class SampleClockPacer:
    """One control tick per DAQ sample clock edge (module docstring)."""

    def __init__(self, daq, rate_hz: float, time_step: float, watchdog, timeout_s: float = 0.1,
                 channel: str = "", source: str = ""):
        if not rate_hz > 0:
            raise ValueError(f"sample clock rate must be > 0 Hz, got {rate_hz!r}")
        if abs(rate_hz * time_step - 1.0) > 1e-9:
            raise ValueError(f"the DAQ sample clock at {rate_hz:g} Hz is not the control rate "
                             f"{1.0 / time_step:g} Hz (time step {time_step:g} s)")
        self.daq, self.rate_hz, self.dt = daq, float(rate_hz), float(time_step)
        self.watchdog = watchdog
        self.timeout_s = float(timeout_s)
        self.channel, self.source = channel, source
        self._k = 0
        self._missed_seen = 0
        self.waits = 0

    def begin(self, simulator) -> None:
        simulator.set_target_realtime_rate(0.0)  # the clock paces, not Drake
        self._k = round(simulator.get_context().get_time() / self.dt)
        self.daq.start_sample_clock(self.rate_hz, self.channel, self.source)
        self._missed_seen = self.daq.missed_sample_clocks

    def advance_to(self, simulator, t_end: float) -> None:
        n_end = math.floor(t_end / self.dt + 1e-9)
        daq, wd, dt = self.daq, self.watchdog, self.dt
        while self._k < n_end and not wd.reason:
            late = daq.wait_for_next_sample_clock(self.timeout_s)
            self.waits += 1
            ticks = 1
            if late:
                missed = daq.missed_sample_clocks - self._missed_seen
                self._missed_seen += missed
                ticks += missed
                wd.count_late_ticks(self._k * dt, ticks, missed)
            self._k = min(n_end, self._k + ticks)
            simulator.AdvanceTo(self._k * dt)  # catch-up ticks back to back
        if not wd.reason and simulator.get_context().get_time() < t_end - 1e-12:
            simulator.AdvanceTo(t_end)  # a t_end between two ticks (no event before it)

    def end(self) -> None:
        self.daq.stop_sample_clock()

    def report(self) -> dict:
        return {"pacing": "daq_clock", "rate_hz": self.rate_hz, "clock_waits": self.waits,
                "late_ticks": self.watchdog.late_ticks, "sample_clocks_missed": self.watchdog.missed_clocks}
