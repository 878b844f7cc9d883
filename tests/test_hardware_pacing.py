"""Pacing by the DAQ's sample clock (issue 9 part 2) against the fake DAQ on a virtual clock:
ticks follow the clock, late and missed edges are counted and feed the watchdog."""
import json

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams import cli  # noqa: E402
from diagrams import hardware as hw  # noqa: E402
from diagrams.emulators.daq import make_cell_daq  # noqa: E402
from models import piezo as pz  # noqa: E402
from systems.hardware.analog import PiezoDaq  # noqa: E402
from systems.hardware.daq import DaqError, FakeDaq, NidaqmxDaq  # noqa: E402
from systems.hardware.pacing import RealtimePacer, SampleClockPacer  # noqa: E402
from systems.hardware.watchdog import Watchdog  # noqa: E402
from tests.hardware_helpers import VirtualClock  # noqa: E402

DT = 1e-3
CH = {"command": "ao0", "position_monitor": "ai0", "amplifier_monitor": "ai1"}


def test_the_fake_sample_clock_ticks_at_its_rate_and_reports_late_and_missed_edges():
    clk = VirtualClock()
    daq = FakeDaq(clock=clk, sleep=clk.sleep)
    with pytest.raises(DaqError, match="not started"):
        daq.wait_for_next_sample_clock()
    daq.start_sample_clock(1000.0)
    t0 = clk.t
    assert [daq.wait_for_next_sample_clock() for _ in range(5)] == [False] * 5
    assert clk.t == pytest.approx(t0 + 5e-3, abs=1e-12)  # waited to edge 5
    clk.sleep(0.4e-3)  # work within the period: still on time, waits to edge 6
    assert daq.wait_for_next_sample_clock() is False and clk.t == pytest.approx(t0 + 6e-3, abs=1e-12)
    daq.sample_clock.stall(3.5e-3)  # the loop overran: edges 7, 8, 9 passed before the call
    assert daq.wait_for_next_sample_clock() is True
    assert daq.missed_sample_clocks == 2  # 7 and 8 skipped; 9 is this (late) tick's edge
    assert clk.t == pytest.approx(t0 + 9.5e-3, abs=1e-12)  # returned at once
    assert daq.wait_for_next_sample_clock() is False and clk.t == pytest.approx(t0 + 10e-3, abs=1e-12)
    daq.fail("USB device removed")
    with pytest.raises(DaqError, match="USB device removed"):
        daq.wait_for_next_sample_clock()


def _clocked(clk, max_late_s=1.0, max_late_ticks_per_s=0):
    """A piezo on the fake DAQ (its command and monitors), paced by that DAQ's clock."""
    daq = make_cell_daq(clock=clk, sleep=clk.sleep)
    b = DiagramBuilder()
    drv = b.AddSystem(PiezoDaq(daq, pz.PiezoModel(), CH, DT))
    src = b.AddSystem(ConstantVectorSource([4.0]))
    b.Connect(src.get_output_port(), drv.get_input_port(0))
    sim = Simulator(b.Build())
    sim.Initialize()
    wd = Watchdog({"piezo": drv}, max_late_s=max_late_s, clock=clk, max_late_ticks_per_s=max_late_ticks_per_s)
    return sim, wd, SampleClockPacer(daq, 1000.0, DT, wd), daq


def test_ticks_follow_the_sample_clock():
    clk = VirtualClock()
    sim, wd, pacer, daq = _clocked(clk)
    t0 = clk.t
    run = hw.run_watched(sim, wd, 0.2, pacer=pacer)
    assert run["outcome"] == "completed", run["stop_reason"]
    t = run["timing"]
    # a wait before the first tick and after every tick (the last one's is for the next edge)
    assert t["pacing"] == "daq_clock" and t["ticks"] == 200 and t["clock_waits"] == 201
    # every tick at its edge: the wall (virtual) clock moved one period per tick, no more
    assert clk.t == pytest.approx(t0 + 0.201, abs=1e-9)
    assert t["period_ms"]["p50"] == pytest.approx(1.0, abs=1e-6) and t["period_ms"]["max"] == pytest.approx(1.0, abs=1e-6)
    assert abs(t["lateness_ms"]["max"]) < 1e-6 and t["ticks_late_over_1ms"] == 0
    assert t["late_ticks"] == 0 and t["sample_clocks_missed"] == 0
    assert daq.outputs["piezo.command"] == 0.0  # and it ended in the safe state
    assert daq.sample_clock is None  # the clock stopped with the run


def test_a_late_tick_is_counted_and_caught_up():
    clk = VirtualClock()
    sim, wd, pacer, daq = _clocked(clk)

    def advance(s, t_end):
        pacer.advance_to(s, 0.05)
        daq.sample_clock.stall(3.5e-3)  # after tick 50: edges 51 and 52 missed, 53 late
        pacer.advance_to(s, t_end)

    run = hw.run_watched(sim, wd, 0.1, pacer=pacer, advance=advance)
    t = run["timing"]
    assert run["outcome"] == "completed", run["stop_reason"]
    assert t["late_ticks"] == 3 and t["sample_clocks_missed"] == 2
    assert t["ticks"] == 100 and t["clock_waits"] == 99  # 2 catch-up ticks without a wait
    # ticks 51, 52, 53 all ran at 53.5 ms: 2.5, 1.5 and 0.5 ms after their edges
    assert t["lateness_ms"]["max"] == pytest.approx(2.5, abs=1e-6)
    assert t["ticks_late_over_1ms"] == 2


def test_the_lateness_bound_trips_on_missed_sample_clocks():
    clk = VirtualClock()
    sim, wd, pacer, daq = _clocked(clk, max_late_s=5e-3)

    def advance(s, t_end):
        pacer.advance_to(s, 0.05)
        daq.sample_clock.stall(12.3e-3)  # 12 edges missed: the first catch-up tick is 11.3 ms late
        pacer.advance_to(s, t_end)

    run = hw.run_watched(sim, wd, 0.2, pacer=pacer, advance=advance)
    assert run["outcome"] == "stopped"
    assert "was 11.30 ms late (bound 5.00 ms)" in run["stop_reason"], run["stop_reason"]
    assert run["timing"]["sample_clocks_missed"] == 11
    assert daq.outputs["piezo.command"] == 0.0


def test_too_many_late_ticks_within_a_second_trip_the_watchdog():
    clk = VirtualClock()
    sim, wd, pacer, daq = _clocked(clk, max_late_s=1.0, max_late_ticks_per_s=20)

    def advance(s, t_end):
        pacer.advance_to(s, 0.05)
        daq.sample_clock.overrun(1.2e-3)  # every tick now takes 1.2 ms: every wait is late
        pacer.advance_to(s, t_end)

    run = hw.run_watched(sim, wd, 0.5, pacer=pacer, advance=advance)
    assert run["outcome"] == "stopped"
    assert run["stop_reason"].startswith("21 ticks late on the DAQ sample clock within 1 s"), run["stop_reason"]
    assert "bound 20 per s" in run["stop_reason"]
    assert run["timing"]["late_ticks"] == 21
    assert 0.05 < run["stopped_at_s"] < 0.1
    assert daq.outputs["piezo.command"] == 0.0 and run["safe_state"] == {"piezo": True}


def test_a_stopped_clock_is_an_error_that_ends_safe():
    clk = VirtualClock()
    sim, wd, pacer, daq = _clocked(clk)

    def stopped(timeout_s=0.1):
        raise DaqError(f"DAQ sample clock: no edge within {timeout_s * 1e3:g} ms")

    def advance(s, t_end):
        pacer.advance_to(s, 0.02)
        daq.wait_for_next_sample_clock = stopped
        pacer.advance_to(s, t_end)

    run = hw.run_watched(sim, wd, 0.1, pacer=pacer, advance=advance)
    assert run["outcome"] == "stopped"
    assert run["stop_reason"] == "error: DaqError: DAQ sample clock: no edge within 100 ms"
    assert run["stopped_at_s"] == pytest.approx(0.021, abs=1e-9)  # the first tick that waited
    assert daq.outputs["piezo.command"] == 0.0


def test_the_clock_rate_must_be_the_control_rate(tmp_path):
    wd = Watchdog({}, clock=VirtualClock())
    with pytest.raises(ValueError, match="500 Hz is not the control rate 1000 Hz"):
        SampleClockPacer(FakeDaq(), 500.0, DT, wd)
    cell = tmp_path / "cell.yaml"
    cell.write_text("name: lab\npacing: !DaqClock {rate_hz: 500, emulated: true}\n"
                    "drivers: {piezo: !NiDaqPiezo {emulated: true}}\n")
    loaded = hw.load_cell_file(cell)
    assert isinstance(loaded.pacing, hw.DaqClock) and loaded.pacing.rate_hz == 500
    assert isinstance(hw.CellFile().pacing, hw.RealtimeRate)  # default: Drake's real-time rate
    assert isinstance(hw.make_pacer(hw.CellFile(), wd, DT), RealtimePacer)
    with pytest.raises(hw.CellFileError, match="rate_hz 500 is not the control rate 1000 Hz"):
        hw.check_pacing(loaded, DT)
    for text, message in (("!DaqClock {rate_hz: -1}", "cell.yaml: pacing: !DaqClock rate_hz must be > 0"),
                          ("!DaqClock {timeout_ms: 0}", "cell.yaml: pacing: !DaqClock timeout_ms must be > 0"),
                          ("!RealtimeRate {rate: 0}", "cell.yaml: pacing: !RealtimeRate rate must be > 0"),
                          ("!Metronome {}", "cell.yaml")):
        cell.write_text(f"pacing: {text}\n")
        with pytest.raises(hw.CellFileError, match=message):
            hw.load_cell_file(cell)


def test_nidaqmx_backend_wait_glue():
    pytest.importorskip("nidaqmx")
    daq = NidaqmxDaq("Dev1")
    with pytest.raises(DaqError, match="^DAQ sample clock"):  # no NI-DAQmx driver here, or no device
        daq.start_sample_clock(1000.0, "ai7")
    # the wait as NidaqmxDaq calls DAQmxWaitForNextSampleClock(task, timeout, &isLate)
    answers = iter([(0, False), (0, True), (NidaqmxDaq.WARNING_MISSED_SAMPLE_CLOCKS, False), (-200279, False)])

    def fake_wait(handle, timeout, is_late_ref):
        code, late = next(answers)
        daq._is_late.value = late
        return code

    class Task:
        _handle = 1

    import ctypes

    from nidaqmx._lib import c_bool32

    daq._clock_task, daq._clock_wait, daq._clock_period = Task(), fake_wait, 1e-3
    daq._is_late = c_bool32(False)
    daq._is_late_ref = ctypes.byref(daq._is_late)
    assert daq.wait_for_next_sample_clock() is False
    assert daq.wait_for_next_sample_clock() is True  # isLate
    assert daq.wait_for_next_sample_clock() is True  # the missed-sample-clock warning
    with pytest.raises(DaqError, match="DAQmx error -200279"):
        daq.wait_for_next_sample_clock()
    daq._clock_task = None


def test_a_daq_clocked_run_records_timing_and_the_late_tick_stop_in_summary_json(tmp_path):
    clk = VirtualClock()
    daq = make_cell_daq(clock=clk, sleep=clk.sleep)
    hw.register_daq("Dev1", True, daq)
    cell = tmp_path / "cell.yaml"
    cell.write_text("name: clocked\nwatchdog: {max_late_ms: 60000, max_late_ticks_per_s: 30}\n"
                    "pacing: !DaqClock {emulated: true}\n"
                    "drivers: {piezo: !NiDaqPiezo {emulated: true}, knob: !NiDaqKnob {emulated: true}}\n")
    out = tmp_path / "run"

    class Overrun(type(daq)):  # from the 100th wait on, each tick takes 1.5 ms
        def wait_for_next_sample_clock(self, timeout_s=0.1):
            self.waits = getattr(self, "waits", 0) + 1
            if self.waits == 100:
                self.sample_clock.overrun(1.5e-3)
            return super().wait_for_next_sample_clock(timeout_s)

    daq.__class__ = Overrun
    try:
        rc = cli.main(["run", "teleop_sine", "--cell", str(cell), "--duration", "0.5", "--out", str(out), "--quiet"])
    finally:
        hw.close_daqs()
    assert rc == 1
    summary = json.loads((out / "summary.json").read_text())
    h = summary["hardware"]
    assert summary["outcome"] == "stopped"
    assert h["stop_reason"].startswith("31 ticks late on the DAQ sample clock within 1 s"), h["stop_reason"]
    t = h["tick_timing"]
    assert t["pacing"] == "daq_clock" and t["late_ticks"] == 31
    assert {"p50", "p99", "max"} <= set(t["lateness_ms"]) and "ticks_late_over_1ms" in t
    assert 0.1 < h["stopped_at_s"] < 0.2
    assert all(h["safe_state"].values())
    assert np.isfinite(summary["sim_time_s"])


def test_hardware_check_on_a_daq_clocked_cell(tmp_path):
    clk = VirtualClock()
    hw.register_daq("Dev1", True, make_cell_daq(clock=clk, sleep=clk.sleep))
    cell = tmp_path / "cell.yaml"
    cell.write_text("name: clocked\npacing: !DaqClock {emulated: true}\n"
                    "drivers: {piezo: !NiDaqPiezo {emulated: true}, spindle: !NiDaqSpindle {emulated: true}}\n")
    t0 = clk.t
    reports = {r["device"]: r for r in hw.check_cell(hw.load_cell_file(cell), duration_s=0.3)}
    assert reports["piezo"]["ok"] and reports["spindle"]["ok"]
    timing = reports["timing"]
    assert timing["ok"] and timing["ticks"] == 300 and timing["pacing"] == "daq_clock"
    assert timing["late_ticks"] == 0 and clk.t == pytest.approx(t0 + 0.301, abs=1e-9)
    assert "DAQ clock 1000 Hz: 0 late ticks, 0 sample clocks missed" in hw.format_check(list(reports.values()))
    assert hw._DAQS == {}  # the check closed the DAQ it used


def test_a_daq_clock_without_ni_daqmx_stops_before_the_run(tmp_path):
    pytest.importorskip("nidaqmx")
    cell = tmp_path / "cell.yaml"
    cell.write_text("name: lab\npacing: !DaqClock {device: Dev9}\n"
                    "drivers: {piezo: !NiDaqPiezo {emulated: true}}\n")
    out = tmp_path / "run"
    rc = cli.main(["run", "teleop_sine", "--cell", str(cell), "--duration", "0.2", "--out", str(out), "--quiet"])
    assert rc == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "stopped"
    assert summary["hardware"]["stop_reason"].startswith("error: DaqError: DAQ sample clock (Dev9/ai7, 1000 Hz)")
    assert summary["hardware"]["safe_state"] == {"piezo": True}
    assert summary["sim_time_s"] == 0.0
