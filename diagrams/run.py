"""Run one scenario: simulate, record every logged signal, write plots and a summary.

Outputs in ``out_dir``: ``summary.json``, ``recording.h5`` (appended and flushed once
per simulated second, so an interrupted run keeps what it had), ``forces.png``,
``knob_piezo.png``, ``surface.png``, ``diagram.dot`` (+ ``diagram.svg`` when the
graphviz ``dot`` program exists) and ``scenario.yaml`` (the scenario as run).
"""

import json
import math
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from diagrams import plots
from diagrams.recording import Recording
from diagrams.scenario import Scenario, dump_scenario
from diagrams.teleop import build_teleop


def build_for(scenario):
    """The diagram of a scenario's kind: teleoperation, or an automatic force controller."""
    if scenario.kind == "teleop":
        return build_teleop(scenario)
    from diagrams.force_control import build_force_control  # kinds force_dmp, force_pi

    return build_force_control(scenario)
from models.force_metrics import BAND_N, first_contact_time, in_band_fraction
from models.form_error import form_error_stats

CHUNK_S = 1.0  # flush the recording once per simulated second
SETTLE_S = 2.0  # assumption: the operator's first approach is judged out of the in-band share


def _write_dot(diagram, out: Path):
    dot = diagram.GetGraphvizString(max_depth=2)
    (out / "diagram.dot").write_text(dot)
    exe = shutil.which("dot")
    if exe:
        subprocess.run([exe, "-Tsvg", str(out / "diagram.dot"), "-o", str(out / "diagram.svg")],
                       check=False, capture_output=True, timeout=60)


def _drain(loggers, context, rec, keep):
    for name, (sink, _units) in loggers.items():
        log = sink.FindMutableLog(context)
        t, d = log.sample_times().copy(), log.data().copy()
        rec.append(name, t, d)
        keep.setdefault(name, []).append((t, d))
        log.Clear()
    rec.flush()


def run_scenario(scenario: Scenario, out_dir, duration_s=None, progress=True) -> dict:
    """Simulate ``scenario`` for ``duration_s`` (default: the scenario's) and write outputs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    duration = float(duration_s if duration_s is not None else scenario.duration_s)
    if not duration > 0:
        raise ValueError(f"duration must be positive seconds, got {duration}")
    (out / "scenario.yaml").write_text(dump_scenario(scenario))

    cell = build_for(scenario)
    _write_dot(cell.diagram, out)
    simulator = Simulator(cell.diagram)
    context = simulator.get_mutable_context()
    cell.diagram.SetRandomContext(context, RandomGenerator(scenario.operator.seed))
    simulator.Initialize()

    attrs = {"scenario": scenario.name, "kind": scenario.kind}
    if scenario.kind == "teleop":
        attrs["participant"] = scenario.operator.participant
    rec = Recording(out / "recording.h5", attrs=attrs)
    for name, (sink, units) in cell.loggers.items():
        rec.create(name, sink.get_input_port().size(), units)
    keep: dict = {}
    outcome = "completed"
    n_chunks = max(1, math.ceil(duration / CHUNK_S - 1e-9))
    bar = None
    if progress and duration > 5.0:
        from tqdm import tqdm
        bar = tqdm(total=n_chunks, unit="sim-s", desc=scenario.name)
    wall0 = time.perf_counter()
    try:
        for k in range(1, n_chunks + 1):
            simulator.AdvanceTo(min(duration, k * CHUNK_S))
            _drain(cell.loggers, context, rec, keep)
            if bar:
                bar.update(1)
    except KeyboardInterrupt:
        outcome = "interrupted"
        _drain(cell.loggers, context, rec, keep)
    except RuntimeError as err:  # a Drake failure: keep what was recorded
        outcome = f"error: {err}"
        _drain(cell.loggers, context, rec, keep)
    finally:
        wall = time.perf_counter() - wall0
        rec.close()
        if bar:
            bar.close()

    series = {n: (np.concatenate([c[0] for c in chunks]), np.concatenate([c[1] for c in chunks], axis=1).T)
              for n, chunks in keep.items()}
    surface_after = cell.surface(context)
    summary = summarize(scenario, series, cell.initial_surface, surface_after,
                        sim_time=context.get_time(), wall_time=wall, outcome=outcome)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    plots.plot_forces(series, out / "forces.png", title=f"{scenario.name}: normal force")
    plots.plot_knob_piezo(series, out / "knob_piezo.png")
    plots.plot_surface(cell.initial_surface.y, cell.initial_surface.heights,
                       surface_after.heights, out / "surface.png")
    return summary


def summarize(scenario, series, surface_before, surface_after, sim_time, wall_time, outcome) -> dict:
    """The figures of a run that ``summary.json`` holds (forces in N, form error in µm)."""
    t, f_true = series["truth.forces"]
    td, f_disp = series["display.forces"]
    fn, ft = f_true[:, 0], f_true[:, 1]
    t_contact = first_contact_time(td, f_disp[:, 0])
    after = t_contact + SETTLE_S if math.isfinite(t_contact) else 0.0
    ground = surface_after.heights < surface_before.heights - 1e-9
    mask = ground[0] & ground[1]
    y = surface_after.y
    fe = None
    if mask.any():  # statistics over the positions where both scan lines were ground
        h = surface_after.heights
        st = form_error_stats(h[0][mask], h[1][mask], y[mask])
        fe = {k: v for k, v in st.in_um().items() if k in ("max", "mean", "var", "n")}
    summary = {
        "scenario": scenario.name,
        "sim_time_s": float(sim_time),
        "wall_time_s": float(wall_time),
        "realtime_factor": float(sim_time / wall_time) if wall_time > 0 else float("nan"),
        "outcome": outcome,
        "max_normal_force_N": float(fn.max()),
        "max_resultant_force_N": float(np.hypot(fn, ft).max()),
        "normal_force_in_band_fraction": in_band_fraction(td, f_disp[:, 0], BAND_N, after_s=after),
        "normal_force_band_N": list(BAND_N),
        "in_band_judged_after_s": float(after),
        "first_contact_s": t_contact,
        "form_error_um": fe,
        "ground_length_mm": float(mask.sum() * surface_after.dy * 1e3),
    }
    return _finite(summary)


def _finite(obj):
    """JSON has no NaN: write null instead."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
