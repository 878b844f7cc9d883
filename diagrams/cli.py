"""The ``deburr`` command line.

    deburr --version
    deburr scenarios                       list the built-in scenarios
    deburr run [SCENARIO_OR_FILE] [--out DIR] [--duration SECONDS] [--set key=value ...] [--json]
               [--meshcat] [--replay]       live 3-D view / replay.html in the output folder
    deburr calibrate                       print the grinding-force calibration residuals
    deburr learn RECORDING... --db FILE [--json]
                                           learn force-reaction DMPs into a database
    deburr demos --out DIR --db FILE [--duration S] [--participants p1,p2,p3]
                 [--experiments N] [--seed N] [--jobs N]
                                           simulated demonstrations -> recordings -> database
    deburr compare OUT_DIR... [--out DIR] [--json]
                                           table and plot comparing runs (per-burr metrics)
    deburr sweep SCENARIO --grid KEY=V1,V2 [--grid ...] [--seeds N] [--workers N]
                 [--scheduler ADDRESS] [--out DIR]   cross product of overrides, in parallel
    deburr learn-motions FILE.csv... --db FILE [--participant NAME] [--role ROLE] [--relearn]
                                           hand trajectories -> backward-motion DMPs (§8.5)
    deburr train-feed-rate [--out FILE]    rebuild the feed-rate selection networks (§8.4)
    deburr scan-report SCAN.csv [--json]   form error of an Appendix B format scan (§10.2)
    deburr run SCENARIO --cell CELL.yaml   the scenario on the cell a cell file describes
    deburr emulate [--ft-port N] [--gcs-port N] [--duration S]
                                           loopback Net F/T and C-887 emulators for a dry run
    deburr hardware check CELL.yaml [--json] [--duration S]
                                           open every hardware device, report, exit 1 on a fault

Exit codes: 0 success; 1 a failure (an operating-system or database error, named by its
path, or a run that did not complete: ``outcome`` interrupted or failed); 2 an input
error (a flag, a scenario, or a file given as input that is not what was expected).
Every error is one line on stderr naming the flag, file or key. ``--json`` prints only
strict JSON (no NaN; null where a value does not exist) on stdout.
"""

import argparse
import math
import os
import signal
import sqlite3
import sys
from pathlib import Path

from diagrams.scenario import ScenarioError, builtin_scenarios, load_scenario

# the thesis's main result: automatic deburring of the Appendix B.1 workpiece (§9-10)
DEFAULT_SCENARIO = "auto_appendix_b1"
#: exit codes (README "Exit codes")
EXIT_OK, EXIT_FAILURE, EXIT_INPUT = 0, 1, 2


class Failure(Exception):
    """A failure that is not the user's input (exit 1); the message names the path."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("deburring-cell")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown (not installed)"


def _emit_json(obj):
    from diagrams.outputs import strict_json

    print(strict_json(obj))


def _fmt(v, spec, unit="", none="-"):
    return none if v is None else f"{v:{spec}}{unit}"


def _cmd_scenarios(_args):
    for name, path in builtin_scenarios().items():
        s = load_scenario(str(path))
        print(f"{name:24s} {s.description}")
    return EXIT_OK


def _read_scenario(name, overrides):
    try:
        return load_scenario(name, overrides or ())
    except UnicodeDecodeError:
        raise ScenarioError(f"{name}: not a text (YAML) scenario file") from None


def _run_lines(summary, out, notes) -> list:
    """The human lines of `deburr run`: outcome, key figures, where the outputs are."""
    s = summary
    rtf = s.get("realtime_factor")
    lines = [f"{s['scenario']}: {s['outcome']}"
             + (f" ({s['error']})" if s.get("error") else "")
             + f", {_fmt(s.get('sim_time_s'), '.1f', ' s')} simulated in "
             f"{_fmt(s.get('wall_time_s'), '.1f', ' s')}"
             + (f" ({rtf:.1f}x real time)" if rtf is not None else "")]
    if "max_normal_force_N" in s:
        band = s.get("normal_force_band_N") or [None, None]
        share = s.get("normal_force_in_band_fraction")
        lines.append(f"  Fn: max {_fmt(s['max_normal_force_N'], '.2f', ' N')}, in the "
                     f"{band[0]:g}-{band[1]:g} N band {_fmt(None if share is None else 100 * share, '.0f', ' %')}"
                     f" of the contact time after {_fmt(s.get('in_band_judged_after_s'), '.1f', ' s')}")
        fe = s.get("form_error_um")
        lines.append(f"  ground {_fmt(s.get('ground_length_mm'), '.2f', ' mm')}; form error "
                     + ("- (no position ground on both lines)" if not fe else
                        f"max {fe['max']:.1f} µm, mean {fe['mean']:.1f} µm"))
    burrs = (s.get("burrs") or {}).get("mean")
    if burrs:
        lines.append(f"  burrs: {burrs['n_reached']} reached, {burrs['n_settled']} settled; mean "
                     f"settling {_fmt(burrs.get('settling_time_s'), '.2f', ' s')}, overshoot "
                     f"{_fmt(burrs.get('overshoot_N'), '.2f', ' N')}, peak "
                     f"{_fmt(burrs.get('peak_force_N'), '.2f', ' N')}")
    lines.extend(f"  note: {n}" for n in notes)
    lines.append(f"outputs in {out}/ (summary.json, recording.h5, *.png, scenario.yaml)")
    return lines


def _cmd_run(args):
    overrides = list(args.set or ())
    if args.duration is not None:  # --duration obeys the scenario's range for duration_s;
        overrides.append(f"duration_s={args.duration!r}")  # scenario.yaml is as run
    scenario = _read_scenario(args.scenario, overrides)
    if getattr(args, "profile", None):  # any scenario on a measured profile (Appendix B CSV)
        from diagrams.scan_report import profile_override
        from diagrams.scenario import validate

        scenario = validate(profile_override(scenario, args.profile), f"--profile {args.profile}")
    from diagrams.run import run_scenario  # imports Drake; keep `deburr scenarios` light

    out = Path(args.out) if args.out else Path("out") / scenario.name
    notes: list = []
    try:
        summary = run_scenario(scenario, out, progress=not (args.quiet or args.json), notes=notes,
                               visualize=_view_hook(args))
    except sqlite3.Error as err:  # the controller's database (!ForceDmp)
        db = getattr(scenario.controller, "database", "")
        raise Failure(f"controller.database {db}: not a usable SQLite database ({err})") from None
    if args.json:
        for n in notes:
            print(f"deburr: {n}", file=sys.stderr)
        _emit_json(summary)
    else:
        print("\n".join(_run_lines(summary, out, notes)))
    return EXIT_OK if summary["outcome"] == "completed" else EXIT_FAILURE


# -- 3-D view (diagrams/view.py): `deburr run --meshcat/--replay` --------------------------
def _view_hook(args):
    """The ``visualize=`` callback of ``run --meshcat`` / ``--replay`` (None without)."""
    if not (getattr(args, "meshcat", False) or getattr(args, "replay", False)):
        return None
    from diagrams.view import MeshcatHook, make_meshcat

    mc = make_meshcat()
    if args.meshcat:
        print(f"meshcat: open {mc.web_url()} to watch the run", file=sys.stderr)
    return MeshcatHook(mc, replay=args.replay)


def _add_view_flags(r):
    r.add_argument("--meshcat", action="store_true",
                   help="show the run live in Meshcat (a local viewer; its address is printed)")
    r.add_argument("--replay", action="store_true",
                   help="write replay.html, a 3-D replay that opens in a browser without a server")
# -- end of the 3-D view block -----------------------------------------------------------


# -- sweeps (diagrams/sweep.py): `deburr sweep` -------------------------------------------
def _cmd_sweep(args):
    from diagrams.sweep import SweepError, sweep

    fixed = list(args.set or ())
    if args.duration is not None:
        fixed.append(f"duration_s={args.duration!r}")
    try:
        res = sweep(args.scenario, args.grid or [], seeds=args.seeds, workers=args.workers,
                    scheduler=args.scheduler, out=args.out, fixed=fixed, progress=not args.quiet,
                    retry_failed=args.retry_failed)
    except SweepError as err:
        print(f"deburr sweep: {err}", file=sys.stderr)
        return EXIT_INPUT
    print(f"{res['ran']} runs ran, {res['skipped']} already finished, {res['failed']} failed")
    print(f"table ({res['format']}): {res['table']}")
    print(f"plot: {res['plot']}")
    return EXIT_OK if res["failed"] == 0 else EXIT_FAILURE


def _add_sweep_parser(sub):
    sw = sub.add_parser("sweep", help="run the cross product of scenario overrides (local processes or Dask)")
    sw.add_argument("scenario", help="built-in scenario name or YAML file")
    sw.add_argument("--grid", action="append", metavar="KEY=V1,V2,...",
                    help="a swept key and its values (repeat for a cross product)")
    sw.add_argument("--seeds", type=int, help="also sweep random_seed over 0..N-1")
    sw.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="a Dask scheduler (tcp://host:port), or 'local' for a Dask LocalCluster; "
                         "default: plain local processes")
    sw.add_argument("--out", help="sweep folder (default out/sweep_<scenario>/)")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE", help="a fixed override for every run")
    sw.add_argument("--duration", type=float, help="simulated seconds per run (default: the scenario's)")
    sw.add_argument("--retry-failed", action="store_true", help="run the failed runs again")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)
# -- end of the sweep block --------------------------------------------------------------


def _cmd_calibrate(_args):
    from models.grinding_force import calibration_report, loo_report

    print(calibration_report())
    print()
    print(loo_report())  # Table 8.1/8.3 force reading; leave-one-out on max and avg columns
    return EXIT_OK


def _db_errors(db, call):
    """Run ``call()``; a database or OS error on ``db`` becomes a one-line Failure."""
    try:
        return call()
    except sqlite3.Error as err:
        hint = " (a folder?)" if Path(db).is_dir() else ""
        raise Failure(f"--db {db}: not a usable SQLite database{hint} ({err})") from None


def _cmd_learn(args):
    from diagrams.learn import learn_from_recordings

    if Path(args.db).is_dir():
        raise Failure(f"--db {args.db}: is a folder, expected an SQLite database file")
    summary = _db_errors(args.db, lambda: learn_from_recordings(
        args.recordings, args.db, args.participant, role=args.role, relearn=args.relearn))
    if args.json:
        _emit_json(summary)
        return EXIT_OK
    d = summary["database"]
    print(f"learnt {summary['reactions']} reactions ({summary['segments']} segments) from "
          f"{summary['learned']} of {summary['files']} recordings"
          + (f"; {len(summary['already_learned'])} already in the database (--relearn to learn "
             f"them again)" if summary["already_learned"] else ""))
    if summary.get("skipped"):
        print("  segments skipped: " + ", ".join(f"{k} {v}" for k, v in summary["skipped"].items()))
    print(f"database {summary['db']}: {d['reactions']} reactions of {d['participants']} "
          f"participants, {d['experiments']} experiments")
    return EXIT_OK


def _cmd_demos(args):
    from diagrams.demonstrations import make_demonstrations

    if Path(args.db).is_dir():
        raise Failure(f"--db {args.db}: is a folder, expected an SQLite database file")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise Failure(f"--out {args.out} is a file, expected a folder")
    res = _db_errors(args.db, lambda: make_demonstrations(
        args.out, args.db, participants=args.participants, n_experiments=args.experiments,
        duration_s=args.duration, seed=args.seed, jobs=args.jobs, progress=not args.quiet))
    learn = res["learn"]
    for r in res["runs"]:
        share = r["in_band_fraction"]
        print(f"{r['participant']:6s} exp{r['experiment']}  {len(r['burrs'])} burrs  "
              f"in band {'-' if share is None else f'{share:.3f}'}  {r['outcome']}")
    print(f"learnt {learn['reactions']} reactions from {learn['learned']} recordings "
          f"({learn['segments']} segments, skipped {learn['skipped']}); database "
          f"{res['db']} now holds {learn['database']['reactions']} reactions of "
          f"{learn['database']['participants']} participants")
    print(f"outputs in {args.out}/ (demonstrations.json)")
    bad = [r for r in res["runs"] if r["outcome"] != "completed"]
    return EXIT_FAILURE if bad else EXIT_OK


def _cmd_compare(args):
    from diagrams.compare import compare_runs, format_table

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise Failure(f"--out {args.out} is a file, expected a folder")
    rows = compare_runs(args.runs, args.out)
    if args.json:
        _emit_json(rows)
        return EXIT_OK
    print(format_table(rows))
    print(f"comparison in {args.out}/ (comparison.md, comparison.json, comparison.png)")
    return EXIT_OK


def _checked(convert, ok, expected):
    """An argparse type: ``convert(text)`` that passes ``ok``, else "expected ..."."""
    def parse(text):
        try:
            v = convert(text)
        except ValueError:
            v = None
        if v is None or not ok(v):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return v
    return parse


_seconds = _checked(float, lambda v: math.isfinite(v) and v > 0,
                    "a finite positive number of seconds")
_positive_int = _checked(int, lambda v: v >= 1, "an integer >= 1")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is one ``--help`` away)."""

    def error(self, message):
        self.exit(EXIT_INPUT, f"{self.prog}: {message} (see {self.prog} --help)\n")


# ---- feed-rate networks and scans (§8.4, §10.2): one self-contained block
def _cmd_train_feed_rate(args):
    from diagrams.train_feed_rate import format_report, train_feed_rate

    report = train_feed_rate(args.out, n_samples=args.samples, seed=args.seed)  # OSError: exit 1
    print(format_report(report))
    return EXIT_OK


def _cmd_scan_report(args):
    from diagrams.scan_report import format_scan_report, scan_report

    r = scan_report(args.scan)  # ScanError is a ValueError: one line, exit 2
    if args.json:
        _emit_json(r)
    else:
        print(format_scan_report(r))
    return EXIT_OK


def _add_feed_rate_and_scan_commands(sub):
    tf = sub.add_parser("train-feed-rate", help="rebuild the feed-rate selection networks "
                        "(thesis §8.4) from simulated passes and print their held-out accuracy")
    tf.add_argument("--out", metavar="FILE", help="weights file (default: the shipped "
                    "models/data/feed_rate_networks.json)")
    tf.add_argument("--samples", type=int, default=1000, help="simulated passes (default 1000)")
    tf.add_argument("--seed", type=int, default=0, help="seed of the passes and the fit (default 0)")
    tf.set_defaults(func=_cmd_train_feed_rate)
    sr = sub.add_parser("scan-report", help="form error (n, max, mean, var) of a scan in the "
                        "Appendix B CSV format")
    sr.add_argument("scan", metavar="SCAN.csv", help="scan file (y_pos_mm, zb_up_mm, zb_btm_mm, "
                    "za_up_mm, za_btm_mm; or y_pos_mm and two height columns in mm)")
    sr.add_argument("--json", action="store_true", help="print strict JSON")
    sr.set_defaults(func=_cmd_scan_report)


# --- hardware (issue 9): run --cell, emulate, hardware check ---------------------------
def _cmd_run_on_cell(args):
    import json

    from diagrams.hardware import load_cell_file, run_on_cell

    cell = load_cell_file(args.cell)
    overrides = list(args.set or ())
    if args.duration is not None:
        overrides.append(f"duration_s={args.duration!r}")
    scenario = _read_scenario(args.scenario, overrides)
    out = Path(args.out) if args.out else Path("out") / f"{scenario.name}_{cell.name}"
    summary = run_on_cell(scenario, cell, out, progress=not (args.quiet or getattr(args, "json", False)))
    if getattr(args, "json", False):
        _emit_json(summary)
    else:
        print(json.dumps(summary, indent=2, default=str))
        print(f"outputs written to {out}/")
    return EXIT_OK if summary["outcome"] == "completed" else EXIT_FAILURE


def _device_errors(cmd):
    """A device that cannot be used (HardwareError, DaqError) is a failure (exit 1), one line."""
    def wrapped(args):
        from systems.hardware.daq import DaqError
        from systems.hardware.gcs import HardwareError

        try:
            return cmd(args)
        except (HardwareError, DaqError) as err:
            print(f"deburr: {str(err).splitlines()[0] if str(err) else type(err).__name__}", file=sys.stderr)
            return 1
    return wrapped


class _CellOption(argparse.Action):
    """``run --cell FILE`` runs on that cell (``func`` stays ``_cmd_run`` without it)."""

    def __call__(self, parser, namespace, values, option_string=None):
        namespace.cell = values
        namespace.func = _device_errors(_cmd_run_on_cell)


def _cmd_emulate(args):
    import time

    from diagrams.hardware import emulated_cell_yaml, start_emulators

    try:
        ft, gcs = start_emulators(args.ft_port, args.gcs_port, http_port=args.http_port)
    except OSError as e:
        print(f"deburr emulate: cannot listen on 127.0.0.1 (--ft-port {args.ft_port}, "
              f"--gcs-port {args.gcs_port}): {e.strerror}", file=sys.stderr)
        return 1
    print(f"Net F/T RDT emulator  udp://127.0.0.1:{ft.port}"
          + (f"  (netftapi2.xml at http://127.0.0.1:{ft.http_port}/netftapi2.xml)" if ft.http_port else ""))
    print(f"C-887 GCS 2 emulator  tcp://127.0.0.1:{gcs.port}")
    print("a cell file for them (the DAQ devices on the in-process fake DAQ):\n")
    print(emulated_cell_yaml(ft, gcs))
    print("Ctrl-C stops the emulators.", flush=True)
    end = time.monotonic() + args.duration if args.duration else None
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        ft.close()
        gcs.close()
    return 0


def _cmd_hardware_check(args):
    from diagrams.hardware import check_cell, format_check, load_cell_file

    reports = check_cell(load_cell_file(args.cell), duration_s=args.duration)
    if args.json:
        _emit_json(reports)
    else:
        print(format_check(reports))
    bad = [r["device"] for r in reports if not r.get("ok", False)]
    if bad:
        print(f"deburr hardware check: fault on {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


def _add_hardware_commands(sub, run_parser):
    """``run --cell``, ``emulate`` and ``hardware check`` (diagrams/hardware.py)."""
    run_parser.add_argument("--cell", metavar="CELL.yaml", action=_CellOption,
                            help="run on the cell this file describes (drivers: per device, any mix "
                            "of simulated and hardware); paced, with the watchdog")
    em = sub.add_parser("emulate", help="start loopback Net F/T (RDT) and C-887 (GCS 2) emulators")
    em.add_argument("--ft-port", type=int, default=49152, help="UDP port of the RDT emulator (default 49152)")
    em.add_argument("--gcs-port", type=int, default=50000, help="TCP port of the GCS emulator (default 50000)")
    em.add_argument("--http-port", type=int, help="also serve netftapi2.xml on this TCP port")
    em.add_argument("--duration", type=float, help="stop after this many seconds (default: Ctrl-C)")
    em.set_defaults(func=_cmd_emulate)
    hw = sub.add_parser("hardware", help="hardware tools")
    hw_sub = hw.add_subparsers(dest="hardware_command", required=True)
    ck = hw_sub.add_parser("check", help="open every hardware device of a cell file and report")
    ck.add_argument("cell", metavar="CELL.yaml")
    ck.add_argument("--json", action="store_true", help="the reports as JSON")
    ck.add_argument("--duration", type=float, default=0.5, help="seconds to run each device (default 0.5)")
    ck.set_defaults(func=_device_errors(_cmd_hardware_check))
# --- end of the hardware block ----------------------------------------------------------


def build_parser():
    p = _Parser(prog="deburr", description="Simulate the deburring cell of the thesis.",
                                epilog="exit codes: 0 ok, 1 failure (OS/database error, run not "
                                       "completed), 2 input error")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(func=_cmd_scenarios)
    r = sub.add_parser("run", help="run a scenario and write its outputs")
    r.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"built-in scenario name or YAML file (default {DEFAULT_SCENARIO})")
    r.add_argument("--out", help="output folder (default out/<scenario>/); an earlier run's "
                   "folder there is moved aside to <folder>.<its start time>")
    r.add_argument("--duration", type=_seconds, help="simulated seconds (default: the scenario's)")
    r.add_argument("--profile", metavar="FILE.csv",
                   help="run on the profile of a CSV (y_pos_mm plus two height columns in mm)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key, e.g. process.feed_rate_mm_per_s=0.4")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_view_flags(r)
    r.add_argument("--json", action="store_true", help="print only the summary, as strict JSON")
    r.set_defaults(func=_cmd_run)
    _add_hardware_commands(sub, r)
    sub.add_parser("calibrate", help="print the grinding-force calibration residual table"
                   ).set_defaults(func=_cmd_calibrate)
    lr = sub.add_parser("learn", help="learn force-reaction DMPs from recordings into a database")
    lr.add_argument("recordings", nargs="+", metavar="RECORDING", help="recording.h5 files of runs")
    lr.add_argument("--db", required=True, metavar="FILE", help="SQLite database to create or extend")
    lr.add_argument("--participant", help="name for files without a 'participant' attribute")
    lr.add_argument("--role", choices=["expert", "experienced", "participant"], default="participant")
    lr.add_argument("--relearn", action="store_true", help="learn files already in the database again, replacing their earlier DMPs")
    lr.add_argument("--json", action="store_true", help="print only the summary, as strict JSON")
    lr.set_defaults(func=_cmd_learn)
    dm = sub.add_parser("demos", help="simulate demonstrations (participants x experiments over "
                        "random burrs) and learn them into a database")
    dm.add_argument("--out", required=True, metavar="DIR", help="folder for the runs")
    dm.add_argument("--db", required=True, metavar="FILE", help="SQLite database to create or extend")
    dm.add_argument("--duration", type=_seconds, default=30.0, help="simulated seconds per run (default 30)")
    dm.add_argument("--participants", default="p1,p2,p3",
                    help="comma-separated participant presets (default p1,p2,p3)")
    dm.add_argument("--experiments", type=_positive_int, default=3, help="runs per participant (default 3)")
    dm.add_argument("--seed", type=int, default=0, help="seed of the burrs and operators (default 0)")
    dm.add_argument("--jobs", type=_positive_int, default=1, help="runs in parallel processes (default 1)")
    dm.add_argument("--quiet", action="store_true", help="no progress lines")
    dm.set_defaults(func=_cmd_demos)
    cp = sub.add_parser("compare", help="compare runs: per-burr settling, overshoot, time in band, "
                        "peak force, in-band share")
    cp.add_argument("runs", nargs="+", metavar="OUT_DIR", help="output folders of `deburr run`")
    cp.add_argument("--out", default="out/compare", help="folder for comparison.* (default out/compare)")
    cp.add_argument("--json", action="store_true", help="print only the rows, as strict JSON")
    cp.set_defaults(func=_cmd_compare)
    _add_sweep_parser(sub)
    _add_learn_motions(sub)
    _add_feed_rate_and_scan_commands(sub)
    return p


# --- deburr learn-motions (diagrams/learn_motions.py, thesis §8.5) --------------------
def _cmd_learn_motions(args):
    from diagrams.learn_motions import learn_motions

    summary = learn_motions(args.files, args.db, args.participant, role=args.role,
                            relearn=args.relearn)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"learnt {summary['motions']} backward motions ({summary['segments']} segments) "
              f"from {summary['learned']} of {summary['files']} files into {summary['db']}"
              + (f"; already learnt: {', '.join(summary['already_learned'])}"
                 if summary["already_learned"] else ""))
    return 0


def _add_learn_motions(sub):
    lm = sub.add_parser("learn-motions", help="import recorded hand trajectories (CSV, units "
                        "in the header) into the backward-motion DMP library")
    lm.add_argument("files", nargs="+", metavar="FILE.csv",
                    help="CSV with 't (s)', 'y (mm)', 'z (mm)' [, x, rx, ry, rz, 'fn (N)']")
    lm.add_argument("--db", required=True, metavar="FILE", help="SQLite database to create or extend")
    lm.add_argument("--participant", help="participant name (default: the file stem)")
    lm.add_argument("--role", choices=["expert", "experienced", "participant"], default="participant")
    lm.add_argument("--relearn", action="store_true", help="replace files already learnt")
    lm.add_argument("--json", action="store_true", help="print only the summary as JSON")
    lm.set_defaults(func=_cmd_learn_motions)
# --- end of learn-motions -------------------------------------------------------------


def _os_message(err: OSError) -> str:
    """One line naming the path of an operating-system error."""
    from diagrams.outputs import OutputError

    if isinstance(err, OutputError):
        return str(err)
    path = err.filename if err.filename is not None else ""
    what = err.strerror or str(err)
    if err.filename2 is not None:
        path = f"{path} -> {err.filename2}"
    return f"{path}: {what}" if path else what


def _sigterm(_signum, _frame):
    raise KeyboardInterrupt  # a run stopped by SIGTERM ends as "interrupted", like Ctrl-C


def main(argv=None):
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:  # --help, --version, or a usage error (printed, exit 2)
        return done.code
    import matplotlib

    matplotlib.use("Agg")  # the command line plots to files; importing the package does not
    old_term = signal.getsignal(signal.SIGTERM)
    if args.func is _cmd_run and old_term is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _sigterm)
    try:
        return args.func(args)
    except (ScenarioError, ValueError) as err:  # what the user gave is not what was expected
        print(f"deburr: {err}", file=sys.stderr)
        return EXIT_INPUT
    except Failure as err:
        print(f"deburr: {err}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as err:  # FolderInUse, OutputError, permissions, read-only, disk full ...
        if isinstance(err, BrokenPipeError):  # `deburr scenarios | head -1`: stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return EXIT_FAILURE
        print(f"deburr: {_os_message(err)}", file=sys.stderr)
        return EXIT_FAILURE
    except sqlite3.Error as err:
        print(f"deburr: database error ({err})", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("deburr: interrupted", file=sys.stderr)
        return 130
    finally:
        if signal.getsignal(signal.SIGTERM) is _sigterm:
            signal.signal(signal.SIGTERM, old_term)


if __name__ == "__main__":
    sys.exit(main())
