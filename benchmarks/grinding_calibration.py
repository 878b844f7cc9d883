"""Grinding force / tool compliance calibration and the cost of the grinding system.

    python benchmarks/grinding_calibration.py [--refit] [--timing]

Prints models.grinding_force.calibration_report() (every row from a full single
flattening-pass simulation), optionally the multi-start joint refit (which reproduces the
shipped constants) and the measured µs per 1 kHz tick of systems.grinding.GrindingProcess
(in contact and out of contact) and of systems.tool.ToolCompliance.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from models import grinding_force as gf  # noqa: E402


def _per_tick(system, context, n=3000, repeats=5) -> float:
    """Best-of-``repeats`` µs per forced recomputation of the periodic discrete update."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(n):
            context.SetTime(k * 1e-3)  # invalidates the cached update
            system.EvalUniquePeriodicDiscreteUpdate(context)
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def timing() -> str:
    from models.surface import TwoLineSurface
    from systems.grinding import GrindingProcess
    from systems.tool import ToolCompliance

    out = []
    a = np.ones((2, 150))
    t0 = time.perf_counter()
    for _ in range(100000):
        np.subtract(a, 1.0, out=a)
    out.append(f"reference: one NumPy ufunc call on (2,150): {(time.perf_counter() - t0) * 10:.2f} µs")
    g = GrindingProcess(surface=TwoLineSurface.flat(20e-3, 1e-3))
    for label, z in (("no contact", 2e-3), ("in contact, 300 µm", 1e-3 - 300e-6)):
        c = g.CreateDefaultContext()
        g.GetInputPort("tool_position").FixValue(c, [5e-3, z])
        g.GetInputPort("workpiece_position").FixValue(c, [0.0])
        g.GetInputPort("tool_deflection").FixValue(c, [3e-5, 8e-5, -1e-5, -2e-5])
        g.GetInputPort("spindle_speed").FixValue(c, [30000 * gf.RPM])
        out.append(f"GrindingProcess update, {label}: {_per_tick(g, c):.1f} µs/tick")
    t = ToolCompliance()
    c = t.CreateDefaultContext()
    t.get_input_port().FixValue(c, [10.0, 3.3])
    out.append(f"ToolCompliance update: {_per_tick(t, c):.1f} µs/tick")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refit", action="store_true", help="run the multi-start joint fit")
    ap.add_argument("--timing", action="store_true", help="measure µs per tick of the systems")
    args = ap.parse_args(argv)
    print(gf.calibration_report())
    if args.refit:
        force, tool, res = gf.fit_force_and_compliance(n_starts=12, seed=0)
        print("\nRefit (12 starts): cost", f"{res.cost:.6g}")
        print(gf.calibration_report(force, tool).splitlines()[-1])
    if args.timing:
        print()
        print(timing())


if __name__ == "__main__":
    main()
