"""Tick timing of the teleoperation diagram paced at 1 kHz, on the emulated hardware cell
and (its peer, same run) fully simulated.

    python benchmarks/hardware_pacing.py [--seconds 10] [--repeats 2]

The Net F/T and C-887 emulators run in a separate process (``deburr emulate``, as a real
box and controller would be other machines); the DAQ devices use the in-process fake
DAQ. Every diagram is the bare teleop diagram (``build(log=False)``), timed by the
watchdog's monitor (systems/hardware/watchdog.py). Builds, interleaved per repeat:

- ``simulated``: every device simulated, Drake's real-time rate (the peer);
- ``hw, pipython 1 ms poll``: every device on its driver, the hexapod polled as before
  (pipython's ``qPOS``/``qONT``/``qERR`` every 1 ms), real-time rate;
- ``hw, pipelined 5 ms poll``: the default hexapod poll (one exchange every 5 ms,
  systems/hardware/gcs.py), real-time rate;
- ``hw, DAQ-clocked``: the same, paced by the fake DAQ's sample clock
  (``pacing: !DaqClock {emulated: true}``; its clock sleeps on the monotonic clock).

Prints period p50/p99/max, lateness p50/p99/max, the ticks later than 1 ms, the CPU per
tick (process, and the loop's own thread), and same-run ratios. Target: p99 lateness
< 0.3 ms.
"""
import argparse
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pydrake.systems.analysis import Simulator  # noqa: E402

from diagrams import hardware as hw  # noqa: E402
from diagrams.scenario import load_scenario  # noqa: E402
from diagrams.software import build  # noqa: E402
from systems.hardware import gcs as gcs_mod  # noqa: E402
from systems.hardware.watchdog import Watchdog  # noqa: E402


def _free_port(kind):
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _wait_tcp(port, timeout_s=60.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return True
        except OSError:
            time.sleep(0.2)
    return False


def thread_cpu() -> dict:
    """CPU seconds (user + system) of this process's named driver threads, from
    /proc/self/task/<tid>/stat (utime, stime; Linux)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for th in threading.enumerate():
        kind = th.name.split("-")[0]
        if kind not in ("gcs", "rdt") or th.native_id is None:
            continue
        try:
            stat = Path(f"/proc/self/task/{th.native_id}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


class PipythonPoll(gcs_mod.GcsHexapodClient):
    """The hexapod client polling with pipython's queries (the path before the pipelined one)."""

    def __init__(self, *args, **kw):
        super().__init__(*args, pipelined=False, **kw)


def paced(scenario, seconds, cell=None, pipython_poll=False):
    original = gcs_mod.GcsHexapodClient
    gcs_mod.GcsHexapodClient = PipythonPoll if pipython_poll else original  # read by diagrams/hardware.py
    try:
        built = build(scenario, log=False)
    finally:
        gcs_mod.GcsHexapodClient = original
    sim = Simulator(built.diagram)
    built.seed(sim.get_mutable_context(), scenario)
    sim.Initialize()
    drivers = {d: built.cell.devices[d] for d in (hw.hardware_devices(cell.drivers) if cell else {})}
    wd = Watchdog(drivers, max_late_s=3600.0)  # measure only: never trip on lateness here
    pacer = hw.make_pacer(cell, wd, scenario.time_step_s, built.cell.models) if cell else None
    try:
        threads0 = thread_cpu()
        cpu0, loop0, wall0 = time.process_time(), time.thread_time(), time.perf_counter()
        run = hw.run_watched(sim, wd, seconds, 1.0, pacer=pacer)
        ticks = max(run["timing"]["ticks"], 1)
        run["cpu_ms_per_tick"] = (time.process_time() - cpu0) / ticks * 1e3
        run["loop_cpu_ms_per_tick"] = (time.thread_time() - loop0) / ticks * 1e3
        threads1 = thread_cpu()
        for kind in ("gcs", "rdt"):
            run[f"{kind}_cpu_ms_per_tick"] = (threads1.get(kind, 0.0) - threads0.get(kind, 0.0)) / ticks * 1e3
        run["realtime_factor"] = sim.get_context().get_time() / (time.perf_counter() - wall0)
    finally:
        for d in drivers.values():
            hw.close_driver(d)
        hw.close_daqs()
    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    ft_port, gcs_port = _free_port(socket.SOCK_DGRAM), _free_port(socket.SOCK_STREAM)
    emu = subprocess.Popen([sys.executable, "-m", "diagrams.cli", "emulate", "--ft-port", str(ft_port),
                            "--gcs-port", str(gcs_port), "--duration", str(120 + 8 * args.repeats * args.seconds)],
                           cwd=ROOT, stdout=subprocess.DEVNULL)
    try:
        if not _wait_tcp(gcs_port):
            raise SystemExit("the emulators did not start")

        class Emu:
            port, cpf, cpt = ft_port, 1e6, 1e6

        class Gcs:
            port = gcs_port

        tmp = Path("/tmp")
        text = hw.emulated_cell_yaml(Emu, Gcs, stale_after_ms=1000.0, max_late_ms=3600e3, max_late_ticks_per_s=0)

        def cell(name, yaml_text):
            f = tmp / f"hardware_pacing_{os.getpid()}_{name}.yaml"
            f.write_text(yaml_text)
            return hw.load_cell_file(f)

        before = cell("before", text.replace("!PiGcsHexapod {", "!PiGcsHexapod {poll_period_ms: 1, "))
        after = cell("after", text)  # the default poll: 5 ms (5 um at the thesis's 1 mm/s), pipelined
        clocked = cell("clocked", text.replace("drivers:\n", "pacing: !DaqClock {emulated: true}\ndrivers:\n"))
        base = load_scenario("teleop_sine", [f"duration_s={args.seconds!r}"])
        builds = (("simulated", None, False), ("hw, pipython 1 ms poll", before, True),
                  ("hw, pipelined 5 ms poll", after, False), ("hw, DAQ-clocked", clocked, False))
        rows = []
        for k in range(args.repeats):  # interleaved: the machine's load changes over minutes
            for name, c, pipython_poll in builds:
                load = os.getloadavg()[0]
                run = paced(hw.scenario_on_cell(base, c) if c else base, args.seconds, c, pipython_poll)
                rows.append((name, k, load, run))
                t = run["timing"]
                print(f"{name:24s} #{k} load {load:4.1f}: period p50/p99/max {t['period_ms']['p50']:.3f}/"
                      f"{t['period_ms']['p99']:.3f}/{t['period_ms']['max']:.2f} ms, lateness p50/p99/max "
                      f"{t['lateness_ms']['p50']:.3f}/{t['lateness_ms']['p99']:.3f}/{t['lateness_ms']['max']:.2f} ms, "
                      f"{t['ticks_late_over_1ms']} of {t['ticks']} ticks > 1 ms late, CPU "
                      f"{run['cpu_ms_per_tick']:.3f} ms/tick (loop thread {run['loop_cpu_ms_per_tick']:.3f}, "
                      f"GCS poll thread {run['gcs_cpu_ms_per_tick']:.3f}, RDT thread {run['rdt_cpu_ms_per_tick']:.3f}), "
                      f"real-time factor {run['realtime_factor']:.2f}"
                      + (f", late ticks {t['late_ticks']}, missed clocks {t['sample_clocks_missed']}"
                         if t.get("pacing") == "daq_clock" else "")
                      + (f", stopped: {run['stop_reason']}" if run["stop_reason"] else ""), flush=True)
        print(f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average now "
              f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} cores\n")
        print("| diagram | run | load avg | period p50 ms | p99 | max | lateness p50 ms | p99 | max | "
              "ticks > 1 ms late | CPU ms/tick | loop thread | GCS thread | RDT thread | real-time factor |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name, k, load, run in rows:
            t = run["timing"]
            print(f"| {name} | {k} | {load:.1f} | {t['period_ms']['p50']:.3f} | {t['period_ms']['p99']:.3f} | "
                  f"{t['period_ms']['max']:.2f} | {t['lateness_ms']['p50']:.3f} | {t['lateness_ms']['p99']:.3f} | "
                  f"{t['lateness_ms']['max']:.2f} | {t['ticks_late_over_1ms']} / {t['ticks']} | "
                  f"{run['cpu_ms_per_tick']:.3f} | {run['loop_cpu_ms_per_tick']:.3f} | {run['gcs_cpu_ms_per_tick']:.3f} | "
                  f"{run['rdt_cpu_ms_per_tick']:.3f} | {run['realtime_factor']:.2f} |")
        n = len(builds)
        for k in range(args.repeats):
            r = {name: rows[n * k + i][3] for i, (name, _, _) in enumerate(builds)}
            sim_r, old, new, clk = (r[b[0]] for b in builds)

            def ratio(a, b, key):
                return a[key] / b[key]

            print(f"run {k}: CPU/tick x{ratio(old, sim_r, 'cpu_ms_per_tick'):.2f} (pipython 1 ms) -> "
                  f"x{ratio(new, sim_r, 'cpu_ms_per_tick'):.2f} (pipelined 5 ms) -> "
                  f"x{ratio(clk, sim_r, 'cpu_ms_per_tick'):.2f} (DAQ-clocked) of simulated; "
                  f"pipelined 5 ms / pipython 1 ms: CPU/tick x{ratio(new, old, 'cpu_ms_per_tick'):.2f}, "
                  f"hardware CPU over simulated {old['cpu_ms_per_tick'] - sim_r['cpu_ms_per_tick']:.3f} -> "
                  f"{new['cpu_ms_per_tick'] - sim_r['cpu_ms_per_tick']:.3f} ms/tick; lateness p99 "
                  f"{old['timing']['lateness_ms']['p99']:.3f} / {new['timing']['lateness_ms']['p99']:.3f} / "
                  f"{clk['timing']['lateness_ms']['p99']:.3f} ms (simulated {sim_r['timing']['lateness_ms']['p99']:.3f})")
        for name, _, _ in builds[1:]:
            best = min(r[3]["timing"]["lateness_ms"]["p99"] for r in rows if r[0] == name)
            print(f"target p99 lateness < 0.3 ms, {name}: best {best:.3f} ms -> {'met' if best < 0.3 else 'not met'}")
    finally:
        emu.terminate()
        emu.wait(timeout=10)


if __name__ == "__main__":
    main()
