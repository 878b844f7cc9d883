"""Real-time factor and µs per step of the teleoperation diagram at 1 kHz.

Peer in the same run: a chain of the same number of Drake C++ blocks (discrete
``LinearSystem``s at 1 kHz), i.e. the framework's floor for a diagram of that size.
Target (issue 2): the teleoperation diagram runs at >= 20x real time on 2 cores.

    python benchmarks/teleop_realtime.py [--seconds 10]
"""

import argparse
import platform
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LinearSystem

from diagrams.scenario import load_scenario
from diagrams.teleop import build_teleop


def count_leaves(diagram) -> int:
    n = 0
    for sys in diagram.GetSystems():
        n += count_leaves(sys) if hasattr(sys, "GetSystems") else 1
    return n


def python_parts():
    """Wrap the update callbacks of the cell's Python systems with wall-clock accumulators
    (call before building the diagram); returns the dict {class name: seconds}."""
    from systems.ft_sensor import FtSensor
    from systems.grinding import GrindingProcess
    from systems.hexapod import Hexapod

    acc = {}
    for cls in (GrindingProcess, Hexapod, FtSensor):
        if getattr(cls._update, "_timed", False):
            continue
        acc[cls.__name__] = 0.0

        def timed(self, context, state, _f=cls._update, _n=cls.__name__):
            t0 = time.perf_counter()
            _f(self, context, state)
            acc[_n] += time.perf_counter() - t0

        timed._timed = True
        cls._update = timed
    return acc


def time_sim(diagram, seconds, seed=0):
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    diagram.SetRandomContext(ctx, RandomGenerator(seed))
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(seconds)
    return time.perf_counter() - t0


def cpp_chain(n_blocks, dt=1e-3):
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource([1.0]))
    prev = src.get_output_port()
    for _ in range(n_blocks):
        blk = b.AddSystem(LinearSystem([[0.99]], [[0.01]], [[1.0]], [[0.0]], dt))
        b.Connect(prev, blk.get_input_port())
        prev = blk.get_output_port()
    return b.Build()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--parts", action="store_true",
                    help="also time the Python update callbacks (adds ~1 µs per callback)")
    args = ap.parse_args(argv)
    acc = python_parts() if args.parts else {}
    scenario = load_scenario("teleop_sine")
    steps = args.seconds / scenario.time_step_s

    teleop_wall, chain_wall = [], []
    n_leaves = None
    for _ in range(args.repeats):
        cell = build_teleop(scenario)
        n_leaves = count_leaves(cell.diagram)
        teleop_wall.append(time_sim(cell.diagram, args.seconds))
        chain_wall.append(time_sim(cpp_chain(n_leaves), args.seconds))
    tw, cw = float(np.median(teleop_wall)), float(np.median(chain_wall))
    print(f"machine: {platform.machine()} {platform.processor() or ''}, python {platform.python_version()}")
    print(f"simulated {args.seconds:.1f} s at 1 kHz, median of {args.repeats}")
    print(f"{'diagram':32s} {'leaf systems':>12s} {'µs/step':>9s} {'realtime x':>11s}")
    print(f"{'teleop_sine (this project)':32s} {n_leaves:12d} {tw / steps * 1e6:9.1f} {args.seconds / tw:11.1f}")
    print(f"{'chain of C++ LinearSystem':32s} {n_leaves:12d} {cw / steps * 1e6:9.1f} {args.seconds / cw:11.1f}")
    print(f"ratio teleop / C++ chain (time per step): {tw / cw:.2f}")
    print(f"target >= 20x real time: {'met' if args.seconds / tw >= 20 else 'NOT met'}")
    if acc:
        n = args.repeats * steps
        print("Python update callbacks (µs/step, inside the callback):",
              ", ".join(f"{k} {v / n * 1e6:.1f}" for k, v in acc.items()))


if __name__ == "__main__":
    main()
