"""Watchdog of a hardware run: tick timing, device health, and the safe state.

``Watchdog(devices, max_late_s=0.005, clock=time.perf_counter)`` is a Simulator monitor
(``simulator.set_monitor(watchdog.monitor)``: called after every step, i.e. every control
tick of the discrete cell, with no system added to the diagram). Each tick it

- records the tick's wall-clock time: lateness = (wall - wall at the first tick) -
  (t - t at the first tick), and the period since the previous tick (statistics in
  :meth:`timing`);
- reads every device driver's ``fault`` (stale or saturated F/T data, a hexapod
  controller error or a lost link, a DAQ error; "" while healthy);
- honours a stop request (:meth:`request_stop`, e.g. from a Ctrl-C handler).

Paced by a DAQ sample clock (systems/hardware/pacing.py), the pacer also reports the
ticks that ran after their clock edge (:meth:`count_late_ticks`: a late wait and one
tick per edge the loop skipped); more than ``max_late_ticks_per_s`` of them within one
second of simulated time is a trip too (0: no such rule).

On the first fault, a stop request, or a tick later than ``max_late_s``, it moves the
cell to its safe state (:meth:`safe_state`: piezo retracted, spindle stopped, knob
torque zero, hexapod halted, in that order, so the workpiece leaves the tool first)
and ends the simulation with ``EventStatus.ReachedTermination`` carrying the reason;
:attr:`reason` keeps it. A driver's ``safe_stop()`` also latches it: later commands
are ignored.
"""
from __future__ import annotations

import time
from array import array
from collections import deque

import numpy as np
from pydrake.systems.framework import EventStatus

SAFE_ORDER = ("piezo", "spindle", "knob", "hexapod", "ft_sensor")


class Watchdog:
    """See module docstring. ``devices``: {device name: driver} (drivers have ``fault``
    and ``safe_stop()``)."""

    def __init__(self, devices: dict, max_late_s: float = 0.005, clock=None, max_late_ticks_per_s: int = 0):
        if not max_late_s > 0:
            raise ValueError(f"max_late_s must be > 0 s, got {max_late_s!r}")
        if max_late_ticks_per_s < 0:
            raise ValueError(f"max_late_ticks_per_s must be >= 0, got {max_late_ticks_per_s!r}")
        self._max_late_ticks = int(max_late_ticks_per_s)
        self._late_window = deque()  # (t, ticks) of late waits within the last second
        self._late_in_window = 0
        self.late_ticks = 0
        self.missed_clocks = 0
        self.devices = dict(devices)
        self._clock = clock or time.perf_counter
        self._max_late = float(max_late_s)
        self._stamps = array("d")
        self._times = array("d")
        self._stop_request = ""
        self.reason = ""
        self.tripped_at = None
        self.safe_results = {}

    def request_stop(self, reason: str) -> None:
        """Ask for the safe state at the next tick (thread- and signal-safe: a flag)."""
        self._stop_request = reason

    def monitor(self, context):
        """The Simulator monitor: one call per step (tick)."""
        now = self._clock()
        t = context.get_time()
        self._stamps.append(now)
        self._times.append(t)
        if self.reason:
            return EventStatus.ReachedTermination(None, self.reason)
        reason = self._stop_request
        if not reason:
            for name, dev in self.devices.items():
                fault = dev.fault
                if fault:
                    reason = f"{name}: {fault}"
                    break
        if not reason:
            late = (now - self._stamps[0]) - (t - self._times[0])
            if late > self._max_late:
                reason = (f"tick at t = {t:.3f} s was {late * 1e3:.2f} ms late "
                          f"(bound {self._max_late * 1e3:.2f} ms)")
        if reason:
            self.trip(reason, t)
            return EventStatus.ReachedTermination(None, reason)
        return EventStatus.DidNothing()

    def count_late_ticks(self, t: float, ticks: int, missed: int) -> None:
        """From a sample-clock pacer: at simulated time ``t`` the wait was late and
        ``ticks`` ticks run after their edges, ``missed`` of them for edges skipped
        entirely. Trips on more than ``max_late_ticks_per_s`` within 1 s."""
        self.late_ticks += int(ticks)
        self.missed_clocks += int(missed)
        if not self._max_late_ticks:
            return
        w = self._late_window
        w.append((t, int(ticks)))
        self._late_in_window += int(ticks)
        while w and w[0][0] <= t - 1.0:
            self._late_in_window -= w.popleft()[1]
        if self._late_in_window > self._max_late_ticks and not self.reason:
            self.trip(f"{self._late_in_window} ticks late on the DAQ sample clock within 1 s at t = {t:.3f} s "
                      f"({self.missed_clocks} sample clocks missed in all; bound {self._max_late_ticks} per s)", t)

    def trip(self, reason: str, t: float | None = None) -> None:
        """Record the reason (first one wins) and move every device to its safe state."""
        if not self.reason:
            self.reason = reason
            self.tripped_at = t
        self.safe_state()

    def safe_state(self) -> dict:
        """safe_stop() every device (piezo first); {device: True if it acknowledged}."""
        names = sorted(self.devices, key=lambda n: SAFE_ORDER.index(n) if n in SAFE_ORDER else len(SAFE_ORDER))
        for name in names:
            try:
                self.safe_results[name] = bool(self.devices[name].safe_stop())
            except Exception as e:  # a safe stop must reach every device even if one fails
                self.safe_results[name] = False
                self.devices[name].fault_on_stop = str(e)
        return dict(self.safe_results)

    def timing(self) -> dict:
        """Tick lateness and period statistics (ms) of the ticks so far."""
        stamps = np.frombuffer(self._stamps, dtype=float)
        times = np.frombuffer(self._times, dtype=float)
        if stamps.size < 2:
            return {"ticks": int(stamps.size)}
        late = ((stamps - stamps[0]) - (times - times[0])) * 1e3
        period = np.diff(stamps) * 1e3

        def stats(x):
            return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)),
                    "max": float(np.max(x))}

        return {"ticks": int(stamps.size), "lateness_ms": stats(late), "period_ms": stats(period),
                "ticks_late_over_1ms": int(np.count_nonzero(late > 1.0))}
