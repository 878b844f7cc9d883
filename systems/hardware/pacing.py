"""Pacing of a hardware run: Drake's real-time rate, or one tick per DAQ sample clock edge.

Issue 9 part 2: "Pacing at 1 kHz (Drake's real-time rate, or clocked by the DAQ where
present)". A pacer advances a Simulator (the whole cell is discrete at the control
period, so one Simulator step is one control tick) and is driven by
diagrams/hardware.py ``run_watched``:

- :class:`RealtimePacer` ``(rate=1.0)``: ``Simulator.set_target_realtime_rate``; Drake
  sleeps when the simulation is ahead of the wall clock.
- :class:`SampleClockPacer` ``(daq, rate_hz, time_step, watchdog, timeout_s=0.1)``: the
  DAQ's hardware-timed sample clock (systems/hardware/daq.py) paces the loop, no
  real-time rate: after every tick (in the Simulator monitor, right after the
  watchdog's, so one ``AdvanceTo`` covers a whole chunk and no Python call per tick is
  added) the loop waits for the next edge. A late wait (the loop overran an edge) lets
  the next tick run at once, plus one catch-up tick without waiting per edge skipped
  entirely, so simulated time stays ``edges x period`` (the DAQ's sample k is the
  loop's tick k); the late ticks go to the watchdog
  (:meth:`systems.hardware.watchdog.Watchdog.count_late_ticks`). A wait with no edge
  within ``timeout_s`` (the clock stopped, the device removed) is a DaqError: the
  watchdog trips with it and the cell goes to its safe state.
"""
from __future__ import annotations

class RealtimePacer:
    """Drake's real-time rate (module docstring)."""

    def __init__(self, rate: float = 1.0):
        if not rate > 0:
            raise ValueError(f"real-time rate must be > 0, got {rate!r}")
        self.rate = float(rate)

    def begin(self, simulator) -> None:
        simulator.set_target_realtime_rate(self.rate)

    def wrap_monitor(self, monitor):
        return monitor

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
        self._k = 0           # the tick (simulated time / period) the last wait was for
        self._credit = 0      # catch-up ticks owed for skipped edges
        self._missed_seen = 0
        self.waits = 0

    def begin(self, simulator) -> None:
        simulator.set_target_realtime_rate(0.0)  # the clock paces, not Drake
        self._k = round(simulator.get_context().get_time() / self.dt)
        self._credit = 0
        self.daq.start_sample_clock(self.rate_hz, self.channel, self.source)
        self._missed_seen = self.daq.missed_sample_clocks
        self._wait(simulator.get_context().get_time())  # the first tick starts on an edge

    def _wait(self, t):
        late = self.daq.wait_for_next_sample_clock(self.timeout_s)
        self.waits += 1
        if late:
            missed = self.daq.missed_sample_clocks - self._missed_seen
            self._missed_seen += missed
            self._credit += missed
            self.watchdog.count_late_ticks(t, 1 + missed, missed)

    def wrap_monitor(self, monitor):
        """``monitor`` (the watchdog's), then the wait for the next edge; a DaqError of
        the clock trips the watchdog."""
        from pydrake.systems.framework import EventStatus

        wd, dt = self.watchdog, self.dt

        def paced_monitor(context):
            status = monitor(context)
            if wd.reason:
                return status
            t = context.get_time()
            k = round(t / dt)
            if k <= self._k:
                return status  # a step that ended between ticks: no edge to wait for
            self._k = k
            if self._credit:
                self._credit -= 1  # catch up a skipped edge without waiting
                return status
            try:
                self._wait(t)
            except Exception as e:  # the clock stopped or the device went: safe state
                wd.trip(f"error: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}", t)
                return EventStatus.ReachedTermination(None, wd.reason)
            return EventStatus.ReachedTermination(None, wd.reason) if wd.reason else status

        return paced_monitor

    def advance_to(self, simulator, t_end: float) -> None:
        simulator.AdvanceTo(t_end)

    def end(self) -> None:
        self.daq.stop_sample_clock()

    def report(self) -> dict:
        return {"pacing": "daq_clock", "rate_hz": self.rate_hz, "clock_waits": self.waits,
                "late_ticks": self.watchdog.late_ticks, "sample_clocks_missed": self.watchdog.missed_clocks}
