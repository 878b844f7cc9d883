"""The two automatic processes side by side (thesis §10.1): layers with backward DMP
motions vs zigzag (Figure 10.1), both with the ramp step search, on the sinusoidal
workpiece, a wall (Figure 9.3) and the three Appendix B "before" profiles.

For each workpiece and process: outcome, process duration (simulated s), passes, peak
estimated resultant force (N), the largest force / limit ratio, excessive-force events,
collisions, form error of the after-scan (mean, µm). Prints a Markdown table and the
layers/zigzag duration ratio per workpiece.

For the Appendix B workpieces the layers runs are also set beside the thesis's own
after-scans (§10.2, Appendix B; issue 7 part 5): flatness (std of each scan line along Y)
and the form error's mean, with the ratio / difference.

    python benchmarks/process_comparison.py [--only sine,wall,b1,b2,b3] [--jobs 2] [--short]
        [--processes layers,zigzag]
"""

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

WORKPIECES = ("sine", "wall", "b1", "b2", "b3")


def wall_csv(path: Path, length_mm=8.0, wall_at_mm=4.0, height_mm=0.6, base_mm=1.0):
    """A flat workpiece with a wall (Figure 9.3), as a profile CSV."""
    y = np.arange(0.0, length_mm + 1e-9, 0.05)
    h = np.where(y < wall_at_mm, base_mm, base_mm + height_mm)
    path.write_text("y_pos_mm,h_up_mm,h_btm_mm\n" + "\n".join(
        f"{a:.3f},{b:.4f},{b:.4f}" for a, b in zip(y, h)) + "\n")
    return path


SHORT = False  # --short: 5 mm sine and wall (the Appendix B profiles are 15 mm as scanned)


def scenario_for(workpiece: str, process: str, folder: Path):
    from diagrams.scenario import load_scenario

    if workpiece in ("b1", "b2", "b3"):
        sc = load_scenario(f"auto_appendix_{workpiece}")
    else:
        sc = load_scenario("auto_sine_zigzag")
        n = 5.0 if SHORT else 10.0
        if workpiece == "wall":
            wp = dataclasses.replace(sc.workpiece, shape="csv", csv_path=str(
                wall_csv(folder / "wall.csv", length_mm=n, wall_at_mm=n / 2 + 0.5)))
        else:
            wp = dataclasses.replace(sc.workpiece, length_mm=n)
        sc = dataclasses.replace(sc, workpiece=wp)
    c = dataclasses.replace(sc.controller, process=process)
    return dataclasses.replace(sc, name=f"{workpiece}_{process}", controller=c)


def run_one(args):
    workpiece, process, short = args
    global SHORT
    SHORT = short
    from diagrams.run import run_scenario

    with tempfile.TemporaryDirectory() as d:
        sc = scenario_for(workpiece, process, Path(d))
        w = time.perf_counter()
        s = run_scenario(sc, Path(d) / "out", progress=False)
        s["bench_wall_s"] = time.perf_counter() - w
    keys = ("outcome", "process_duration_s", "passes", "layers_um", "max_resultant_force_estimated_N",
            "max_force_over_limit", "excessive_force_events", "collisions", "form_error_um",
            "flatness_um", "feed_rates_mm_per_s", "realtime_factor", "bench_wall_s")
    return workpiece, process, {k: s.get(k) for k in keys}


def thesis_after(figure: int) -> dict:
    """Flatness (std along Y of each after line, µm) and form-error mean (µm) of the
    thesis's Appendix B after-scan of ``figure``."""
    from models.form_error import form_error_stats
    from models.surface import load_appendix_b

    s = load_appendix_b(figure)
    fe = form_error_stats(s["za_up"], s["za_btm"]).in_um()
    return {"up": float(np.std(s["za_up"]) * 1e6), "btm": float(np.std(s["za_btm"]) * 1e6),
            "fe_mean": float(fe["mean"])}


def appendix_b_table(res, workpieces) -> str:
    """Markdown: the layers runs' after-scans beside the thesis's (issue 7 part 5 targets:
    flatness within a factor 2, form-error mean within 10 µm)."""
    out = ["| workpiece | outcome | flatness up / btm um (sim) | thesis | ratio | "
           "form error mean um (sim) | thesis | difference |", "|---|---|---|---|---|---|---|---|"]
    for w in workpieces:
        r = res[(w, "layers")]
        th = thesis_after(int(w[1]))
        fl = r.get("flatness_um") or {}
        fe = (r.get("form_error_um") or {}).get("mean")
        if fl:
            sim_fl = f"{fl['up']:.1f} / {fl['btm']:.1f}"
            ratio = f"{fl['up'] / th['up']:.2f} / {fl['btm'] / th['btm']:.2f}"
        else:
            sim_fl = ratio = "-"
        sim_fe = "-" if fe is None else f"{fe:.1f}"
        diff = "-" if fe is None else f"{fe - th['fe_mean']:+.1f}"
        out.append(f"| {w} | {r['outcome']} | {sim_fl} | {th['up']:.1f} / {th['btm']:.1f} | "
                   f"{ratio} | {sim_fe} | {th['fe_mean']:.1f} | {diff} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=",".join(WORKPIECES))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", help="also write the rows here")
    ap.add_argument("--short", action="store_true", help="5 mm sine and wall")
    ap.add_argument("--processes", default="layers,zigzag")
    a = ap.parse_args(argv)
    procs = a.processes.split(",")
    todo = [(w, p, a.short) for w in a.only.split(",") for p in procs]
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        rows = list(ex.map(run_one, todo))
    print("| workpiece | process | outcome | duration s | passes | layers um | peak F N | "
          "F/limit | excessive | collisions | form error mean um |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    res = {}
    for w, p, r in rows:
        res[(w, p)] = r
        fe = (r["form_error_um"] or {}).get("mean")
        print(f"| {w} | {p} | {r['outcome']} | {r['process_duration_s']:.1f} | {r['passes']} | "
              f"{r['layers_um']} | {r['max_resultant_force_estimated_N']:.2f} | "
              f"{r['max_force_over_limit']:.3f} | {r['excessive_force_events']} | "
              f"{r['collisions']} | {fe if fe is None else round(fe, 1)} |")
    print()
    thesis_rows = [w for w in a.only.split(",") if w in ("b1", "b2", "b3") and (w, "layers") in res]
    if thesis_rows:
        print(appendix_b_table(res, thesis_rows))
    for w in a.only.split(","):
        if (w, "layers") not in res or (w, "zigzag") not in res:
            continue
        lay, zig = res[(w, "layers")], res[(w, "zigzag")]
        ratio = lay["process_duration_s"] / zig["process_duration_s"]
        print(f"{w}: duration layers / zigzag = {ratio:.2f} "
              f"({'zigzag' if ratio > 1 else 'layers'} faster)")
    if a.json:
        Path(a.json).write_text(json.dumps([{"workpiece": w, "process": p, **r} for w, p, r in rows],
                                           indent=1, default=str))


if __name__ == "__main__":
    sys.exit(main())
