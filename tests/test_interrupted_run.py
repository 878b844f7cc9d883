"""A run killed mid-way keeps what it had recorded (issue 2: flushed at least every second)."""

import signal
import subprocess
import sys
import time

import pytest

from diagrams.recording import read_recording


def test_killed_run_keeps_its_recording(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "diagrams.cli", "run", "teleop_sine", "--duration", "600",
         "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not (out / "recording.h5").exists():  # the writer holds it open from then on
            if time.time() > deadline:
                pytest.fail("the run wrote no recording within 120 s")
            time.sleep(0.2)
        # ~5x real time here: 4 s of wall time are far more than the 2 chunks required
        time.sleep(4.0)
    finally:
        proc.send_signal(signal.SIGKILL)  # no chance to close the file
        proc.wait(timeout=30)
    rec = read_recording(out / "recording.h5")
    t, f = rec["truth.forces"]
    # every flushed second is there, in order, at the 1 kHz of the thesis
    assert t.size >= 2000 and t.size % 1000 in (0, 1)
    assert abs((t[1] - t[0]) - 1e-3) < 1e-12
    assert all(name in rec for name in ("display.forces", "knob.angle_measured",
                                        "piezo.position_measured"))
    assert not (out / "summary.json").exists()  # the run did not finish
