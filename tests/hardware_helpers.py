"""Shared helpers of the tests/test_hardware_*.py files (bounded waits, paced runs)."""
import time

import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource


try:
    import pipython  # noqa: F401

    HAVE_PIPYTHON = True
except ImportError:
    HAVE_PIPYTHON = False
needs_pipython = pytest.mark.skipif(not HAVE_PIPYTHON, reason="pipython (extra 'hardware') is not installed")
"""Without PI's pipython (CI installs only '.[test]') the hexapod stays simulated in the
emulated cells and its own tests skip; everything else still runs."""


def wait_for(cond, timeout_s=2.0):
    """Poll ``cond()`` until true or ``timeout_s`` passed; returns its last value."""
    end = time.monotonic() + timeout_s
    while True:
        v = cond()
        if v or time.monotonic() > end:
            return v
        time.sleep(0.002)


def paced(system, inputs=()):
    """(simulator, system context) of ``system`` alone with constant ``inputs``
    (port index -> value), paced at real time (the drivers read wall-clock data)."""
    b = DiagramBuilder()
    s = b.AddSystem(system)
    for i, value in inputs:
        src = b.AddSystem(ConstantVectorSource(value))
        b.Connect(src.get_output_port(), s.get_input_port(i))
    sim = Simulator(b.Build())
    sim.set_target_realtime_rate(1.0)
    sim.Initialize()
    return sim, s.GetMyContextFromRoot(sim.get_mutable_context())


@pytest.fixture
def emulators():
    """(Net F/T emulator, C-887 emulator) on free 127.0.0.1 ports, closed afterwards."""
    from diagrams import hardware as hw

    ft, gcs = hw.start_emulators(ft_port=0, gcs_port=0)
    yield ft, gcs
    ft.close()
    gcs.close()


class VirtualClock:
    """A clock (s) that only ``sleep`` moves: DAQ-clocked tests on it are deterministic
    (no work takes time, every wait ends exactly at its edge)."""

    def __init__(self, t0=1000.0):
        self.t = float(t0)

    def __call__(self):
        return self.t

    def sleep(self, seconds):
        self.t += max(0.0, float(seconds))
