"""The ``deburr`` command line.

    deburr scenarios                       list the built-in scenarios
    deburr run [SCENARIO_OR_FILE] [--out DIR] [--duration SECONDS] [--set key=value ...]
    deburr calibrate                       print the grinding-force calibration residuals
    deburr learn RECORDING... --db FILE    learn force-reaction DMPs into a database
"""

import argparse
import json
import sys
from pathlib import Path

from diagrams.scenario import ScenarioError, builtin_scenarios, load_scenario

DEFAULT_SCENARIO = "teleop_sine"


def _cmd_scenarios(_args):
    for name, path in builtin_scenarios().items():
        s = load_scenario(str(path))
        print(f"{name:24s} {s.description}")
    return 0


def _cmd_run(args):
    from diagrams.run import run_scenario  # imports Drake; keep `deburr scenarios` light

    scenario = load_scenario(args.scenario, args.set or ())
    out = Path(args.out) if args.out else Path("out") / scenario.name
    summary = run_scenario(scenario, out, duration_s=args.duration, progress=not args.quiet)
    print(json.dumps(summary, indent=2))
    print(f"outputs written to {out}/")
    return 0 if summary["outcome"] == "completed" else 1


def _cmd_calibrate(_args):
    from models.grinding_force import calibration_report

    print(calibration_report())
    return 0


def _cmd_learn(args):
    from diagrams.learn import learn_from_recordings

    summary = learn_from_recordings(args.recordings, args.db, args.participant,
                                    role=args.role, relearn=args.relearn)
    print(json.dumps(summary, indent=2, default=str))
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="deburr", description="Simulate the deburring cell of the thesis.")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("scenarios", help="list the built-in scenarios").set_defaults(func=_cmd_scenarios)
    r = sub.add_parser("run", help="run a scenario and write its outputs")
    r.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help=f"built-in scenario name or YAML file (default {DEFAULT_SCENARIO})")
    r.add_argument("--out", help="output folder (default out/<scenario>/)")
    r.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key, e.g. process.feed_rate_mm_per_s=0.4")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)
    sub.add_parser("calibrate", help="print the grinding-force calibration residual table"
                   ).set_defaults(func=_cmd_calibrate)
    lr = sub.add_parser("learn", help="learn force-reaction DMPs from recordings into a database")
    lr.add_argument("recordings", nargs="+", metavar="RECORDING", help="recording.h5 files of runs")
    lr.add_argument("--db", required=True, metavar="FILE", help="SQLite database to create or extend")
    lr.add_argument("--participant", help="name for files without a 'participant' attribute")
    lr.add_argument("--role", choices=["expert", "experienced", "participant"], default="participant")
    lr.add_argument("--relearn", action="store_true", help="learn files already in the database again")
    lr.set_defaults(func=_cmd_learn)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ValueError, FileNotFoundError) as err:
        print(f"deburr: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
