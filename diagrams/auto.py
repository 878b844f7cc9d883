"""Automatic deburring of an unknown workpiece (thesis §9-10): the cell plus the software
around it, a force estimator (eq. 6.1-6.4) and the supervisor (systems/supervisor.py).

``build_auto(scenario, options=None, library=...) -> Auto`` with ``.diagram``, ``.cell``,
``.loggers`` ({name: (SignalLogger, units)}, one shared ``VectorLogSink``,
``diagrams.teleop.add_signal_loggers``), ``.initial_surface``, ``.surface(ctx)``, and
``.supervisor`` (the system; ``.memory(ctx)`` its record), ``.plan`` (the
``ProcessPlan``), ``.finished(ctx)``, ``.status(ctx)`` (the current state's name),
``.summary(ctx, series)`` (the run's summary additions, issue 7 part 6) and
``.write_outputs(out, series, ctx)`` (plots, the state graph).

``AutoOptions`` are the controller settings (the scenario's ``!AutoDeburr`` tag):
process ``layers`` | ``zigzag``, ``depth_of_cut_um`` (target line below the lower touch),
``feed_rate_mm_per_s``, ``spindle_speed_rpm`` (they replace the scenario's ``process``
values; the supervisor paces its cuts at the feed and the hexapod's set velocity is
:data:`HEXAPOD_VLS_MM_PER_S`), ``load_percent`` (the feed network's desired load, §9.5),
``last_layer_um`` (0: §9.4's rule alone), ``cleaning_pass``, ``end_y_mm`` (P_end; 0:
the workpiece's end), ``limit_scale`` (on the Table 8.3 limit, docs/assumptions.md).

Software (all of it talks to the cell through exported ports only):

- ``ForceEstimator`` (wrench -> Fn, Ft) -> supervisor ``forces``, and Fn to the display;
- the supervisor's pose, piezo-voltage and spindle-speed commands -> the cell;
- the knob's motor is off (nobody holds it).

The backward-motion library is the seeded one of ``models.backward_motion.make_dataset``
(``BackwardDMPLibrary.from_dataset(seed=0)``, ~20 s to learn), cached once per process and
in ``$XDG_CACHE_HOME/deburring-cell/`` (SQLite, ``models.dmp_database``).

The after-scan (Appendix B format) is :func:`after_scan` (models/scan.py), with the
scenario's process variability; ``summary`` reports its form error and flatness (std of
each line along Y, thesis Appendix B) and ``write_outputs`` writes it as after_scan.csv.
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from diagrams.cell import make_cell
from diagrams.signals import UNITS as SIGNAL_UNITS
from diagrams.signals import add_signal_loggers
from diagrams.software import Built
from models.backward_plan import plan_backward
from models.force_limit import default_limit
from models.feed_rate_network import FEED_RANGE, FeedRateNetworks
from models.grinding_force import RPM
from models.scan import N_POSITIONS, SPACING, Scan, scan_from_surface, write_scan
from models.supervisor_logic import CODE, NAME, STATES, ProcessPlan, state_graph_dot
from models.surface import R_TOOL
from systems.force_estimator import ForceEstimator
from systems.supervisor import Supervisor

UNITS = dict(SIGNAL_UNITS)
UNITS.update({
    "supervisor.state": "code of models.supervisor_logic.STATES",
    "hexapod.pose_command": "m, m, m, rad, rad, rad",
    "spindle.speed_command": "rad/s",
})
#: Appendix B scans: 31 positions every 0.5 mm from the workpiece's start
N_SCAN, SCAN_SPACING = N_POSITIONS, SPACING


@dataclass
class AutoOptions:
    """Controller settings of the automatic process (module docstring)."""

    process: str = "layers"
    depth_of_cut_um: float = 50.0
    feed_rate_mm_per_s: float = 0.2
    spindle_speed_rpm: float = 30000.0
    last_layer_um: float = 0.0
    cleaning_pass: bool = True
    end_y_mm: float = 0.0
    limit_scale: float = 1.1
    period_s: float = 0.0  # supervisor period (0: the time step)
    travel_clearance_mm: float = 2.0  # lift over the unknown profile (models.supervisor_logic)
    load_percent: float = 0.0  # desired spindle load (%) of the feed network (0: constant feed)


_LIBRARY = {}


def backward_library(seed: int = 0):
    """The seeded backward-motion DMP library, learnt once (cached on disk and in memory)."""
    if seed in _LIBRARY:
        return _LIBRARY[seed]
    from models.backward_dmp_library import BackwardDMPLibrary
    from models.dmp_database import DMPDatabase

    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "deburring-cell"
    path = root / f"backward_library_seed{seed}.sqlite"
    lib = None
    if path.is_file():
        try:
            with DMPDatabase(path) as db:
                lib = BackwardDMPLibrary.load(db)
        except Exception:  # a stale or broken cache: learn again
            lib = None
    if lib is None:
        lib = BackwardDMPLibrary.from_dataset(seed=seed)
        try:
            root.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            with DMPDatabase(tmp) as db:
                lib.save(db, seed=seed)
            os.replace(tmp, path)
        except OSError:
            pass  # no writable cache: keep it in memory only
    _LIBRARY[seed] = lib
    return lib


def options_of(scenario) -> AutoOptions:
    """The scenario's ``!AutoDeburr`` settings (diagrams/scenario.py) as AutoOptions."""
    from diagrams.scenario import AutoDeburr

    c = scenario.controller
    if not isinstance(c, AutoDeburr):
        raise ValueError(f"controller: build_auto takes !AutoDeburr, got !{type(c).__name__}")
    names = {f.name for f in dataclasses.fields(AutoOptions)}
    return AutoOptions(**{k: v for k, v in dataclasses.asdict(c).items() if k in names})


#: mm/s, the hexapod's set velocity (VLS) in the automatic process: the H-824's top speed
#: (thesis §3.2, models.hexapod.HexapodModel.max_velocity); the supervisor paces every
#: cut, touch and ramp step at its pass's feed, so only the moves in the air go this fast
HEXAPOD_VLS_MM_PER_S = 1.0


def _with_process(scenario, o: AutoOptions):
    """A copy of ``scenario`` whose process runs at the options' speed, with the hexapod's
    set velocity at :data:`HEXAPOD_VLS_MM_PER_S` (or the options' feed if that is faster):
    the travel, backward motions and retracts go at it, every cut at its own feed
    (models/supervisor_logic.py paces them)."""
    v = max(o.feed_rate_mm_per_s, HEXAPOD_VLS_MM_PER_S)
    if o.load_percent > 0:
        v = max(v, FEED_RANGE[1] * 1e3)
    pr = dataclasses.replace(scenario.process, feed_rate_mm_per_s=v,
                             spindle_speed_rpm=o.spindle_speed_rpm)
    return dataclasses.replace(scenario, process=pr)


@dataclass
class Auto(Built):
    """``diagrams.software.Built`` (diagram, cell, loggers, controller = the supervisor,
    info, initial_surface, surface(ctx), seed(ctx, scenario)) plus the plan and options."""

    plan: ProcessPlan = None
    options: AutoOptions = None
    scenario: object = None

    def after_scan(self, root_context, series) -> Scan:
        """The simulated after-scan of this run (:func:`after_scan`), with the scenario's
        process variability (its ``"variability"`` seed stream) at the last pass's force."""
        from diagrams.scenario import seed_for
        from diagrams.world import process_variability

        var = process_variability(self.scenario) if self.scenario is not None else None
        seed = [seed_for(self.scenario, "variability"), 2] if var is not None else None
        return after_scan(self.surface(root_context), self.initial_surface, variability=var,
                          force_N=last_pass_force(series), seed=seed)

    @property
    def supervisor(self):
        return self.controller

    def memory(self, root_context):
        return self.supervisor.memory(root_context)


    def finished(self, root_context) -> bool:
        return self.memory(root_context).state in ("DONE", "SAFE_STOP")

    def status(self, root_context) -> str:
        return self.memory(root_context).state

    def target_height(self, root_context) -> float:
        """Height (m, workpiece frame) of the target line: z_target of the tool bottom
        minus the workpiece's W offset and the piezo's working elongation."""
        m = self.memory(root_context)
        g = self.cell.models.geometry
        return float(m.z_target - g.z_wp0 - self.plan.piezo_work)

    def summary(self, root_context, series) -> dict:
        return auto_summary(self, root_context, series)

    def write_outputs(self, out, series, root_context):
        from diagrams import auto_plots

        out = Path(out)
        write_state_graph(out / "supervisor_states.dot")
        auto_plots.write_auto_plots(self, series, root_context, out)
        write_after_scan(self.after_scan(root_context, series), out / "after_scan.csv")


def write_state_graph(path: Path) -> Path:
    """The supervisor's state graph as DOT (and SVG next to it if graphviz's dot exists)."""
    import shutil
    import subprocess

    path = Path(path)
    path.write_text(state_graph_dot())
    exe = shutil.which("dot")
    if exe:
        subprocess.run([exe, "-Tsvg", str(path), "-o", str(path.with_suffix(".svg"))],
                       check=False, capture_output=True, timeout=60)
    return path


def scan_count(surface, spacing: float = SCAN_SPACING) -> int:
    """How many Appendix B scan positions (every 0.5 mm from the workpiece's start, at most
    31) lie on ``surface``."""
    n = int(math.floor((surface.y_end - surface.y0) / spacing + 1e-9)) + 1
    return max(1, min(N_SCAN, n))


def last_pass_force(series) -> float:
    """Largest estimated normal force (N) of the last cutting pass (GRIND or CLEANING
    span) in the logged series; 0 without one. The tilt rattle of the after-scan scales
    with it (models/process_variability.py)."""
    cut = [(a, b) for a, b, n in state_spans(series) if n in ("GRIND", "CLEANING")]
    if not cut or "display.forces" not in series:
        return 0.0
    t, f = series["display.forces"]
    a, b = cut[-1]
    sel = (t >= a) & (t <= b)
    return float(f[sel, 0].max()) if sel.any() else 0.0


def after_scan(surface, before=None, *, variability=None, force_N: float = 0.0,
               seed=None) -> Scan:
    """The simulated "after" scan (models/scan.scan_from_surface, thesis Appendix B: every
    0.5 mm from the workpiece's start, both lines, 1 µm resolution) of ``surface``, with
    ``before`` lines; with a ``variability`` model (models/process_variability.py) the
    tilt rattle of a pass at ``force_N`` is added, drawn from ``seed``."""
    kw = {}
    if variability is not None:
        kw = {"line_scatter_m": variability.line_scatter(force_N),
              "rng": np.random.default_rng(seed)}
    return scan_from_surface(surface, surface.y0, scan_count(surface), SCAN_SPACING,
                             before=before, **kw)


def write_after_scan(scan: Scan, path: Path) -> Path:
    """The after-scan in the Appendix B CSV layout (models/scan.write_scan: y_pos_mm,
    zb_up_mm, zb_btm_mm, za_up_mm, za_btm_mm), readable by ``deburr scan-report``."""
    write_scan(path, scan, comment="simulated surface before/after automatic deburring "
                                   "(deburring-cell)")
    return Path(path)


def build_auto(scenario, options: AutoOptions | None = None, library="default") -> Auto:
    """The automatic-deburring diagram of ``scenario`` (module docstring). ``library``:
    a BackwardDMPLibrary, ``"default"`` (the seeded one) or None (polyline backward
    motions only)."""
    o = options or options_of(scenario)
    scenario = _with_process(scenario, o)
    dt = scenario.time_step_s
    cell = make_cell(scenario)
    m = cell.models
    if library == "default":
        library = backward_library(0)

    def backward(start, goal, y_range, z_range):
        bp = plan_backward(library, start, goal, y_range, z_range)
        return bp.waypoints, {"source": bp.source, "entry_id": bp.entry_id}

    tool, loop = m.tool, 1.0 / m.contact_stiffness

    def residual(fn, ft):
        # where a cut at (Fn, Ft) leaves the material above the tool's lowest generator:
        # the deflection of the line deflected most (btm, farther from the holder) plus
        # the structural loop's give (§7.1): the top of what a later pass can meet
        _, dz_btm, _, _ = tool.deflection(fn, ft)
        return dz_btm + loop * fn

    feed_for = None
    if o.load_percent > 0:
        nets = FeedRateNetworks.load_default()

        def feed_for(depth):
            # §9.5: the feed that gives the desired load at the layer's depth and speed
            return nets.feed_rate(o.load_percent, depth, o.spindle_speed_rpm)

    s = m.surface
    y_end = o.end_y_mm * 1e-3 if o.end_y_mm > 0 else s.y_end
    plan = ProcessPlan(
        y_start=scenario.process.start_y_mm * 1e-3, y_end=y_end,
        depth_of_cut=o.depth_of_cut_um * 1e-6,
        last_layer=o.last_layer_um * 1e-6 if o.last_layer_um > 0 else None,
        spindle_speed=o.spindle_speed_rpm * RPM, feed=o.feed_rate_mm_per_s * 1e-3,
        process=o.process, cleaning_pass=bool(o.cleaning_pass),
        tool_offset=(m.tool_offset_y, m.tool_offset_z), tool_radius=R_TOOL,
        limit_scale=o.limit_scale, backward=backward, residual=residual, feed_for=feed_for,
        travel_clearance=o.travel_clearance_mm * 1e-3,
        y_edge=float(s.y0 + m.geometry.y_wp0),
        time_limit=scenario.duration_s)

    b = DiagramBuilder()
    cell_sys = b.AddNamedSystem("cell", cell.diagram)
    port, out = cell_sys.GetInputPort, cell_sys.GetOutputPort
    sup = b.AddNamedSystem("supervisor", Supervisor(plan, dt, initial_pose=m.initial_pose,
                                                    period=o.period_s or None))
    est = b.AddNamedSystem("force_estimator", ForceEstimator(m.ft_sensor, dt))
    b.Connect(out("ft_sensor.wrench"), est.GetInputPort("wrench"))
    for name, src in (("pose_measured", out("hexapod.pose_measured")),
                      ("hexapod_status", out("hexapod.status")),
                      ("ft_status", out("ft_sensor.status")),
                      ("forces", est.GetOutputPort("forces")),
                      ("spindle_speed", out("spindle.speed_measured")),
                      ("load_percent", out("spindle.load_percent")),
                      ("piezo_position", out("piezo.position_measured"))):
        b.Connect(src, sup.GetInputPort(name))
    b.Connect(sup.GetOutputPort("pose_command"), port("hexapod.pose_command"))
    b.Connect(sup.GetOutputPort("piezo_command_voltage"), port("piezo.command_voltage"))
    b.Connect(sup.GetOutputPort("spindle_speed_command"), port("spindle.speed_command"))
    fn_only = b.AddNamedSystem("normal_force", MatrixGain(np.array([[1.0, 0.0]])))
    b.Connect(est.GetOutputPort("forces"), fn_only.get_input_port())
    b.Connect(fn_only.get_output_port(), port("display.normal_force"))
    knob = b.AddNamedSystem("knob_motor_off", ConstantVectorSource([0.0]))
    b.Connect(knob.get_output_port(), port("knob.motor_torque_command"))

    keep = ("hexapod.pose_measured", "hexapod.status", "piezo.position_measured",
            "ft_sensor.status", "spindle.speed_measured", "spindle.load_percent",
            "truth.forces", "truth.depth_of_cut")
    signals = [(n, out(n), UNITS.get(n, "")) for n in keep]
    signals += [("display.forces", est.GetOutputPort("forces"), UNITS["display.forces"]),
                ("piezo.command_voltage", sup.GetOutputPort("piezo_command_voltage"), "V"),
                ("hexapod.pose_command", sup.GetOutputPort("pose_command"),
                 UNITS["hexapod.pose_command"]),
                ("supervisor.state", sup.GetOutputPort("state"), UNITS["supervisor.state"]),
                ("supervisor.force_limit", sup.GetOutputPort("force_limit"), "N")]
    loggers = add_signal_loggers(b, signals, dt)
    diagram = b.Build()
    diagram.set_name(f"auto:{scenario.name}")
    info = {"kind": "auto", **dataclasses.asdict(o),
            "states": {name: code for code, name, _ in STATES}}
    return Auto(diagram=diagram, cell=cell, loggers=loggers, controller=sup, info=info,
                plan=plan, options=o, scenario=scenario)


def _levels_summary(plan, mem):
    lim = {}
    for d in sorted(set(list(mem.layers) + [plan.ramp_step])):
        lim[f"{d * 1e6:.0f}"] = plan.limit(d)
    return lim


def auto_summary(auto: Auto, ctx, series) -> dict:
    """Issue 7 part 6: layers_um, passes, process_duration_s, force_limit_N,
    excessive_force_events, collisions, outcome, form_error_um of the after-scan, and
    the touches, target line, peak, the state spans' totals."""
    mem = auto.memory(ctx)
    plan = auto.plan
    t_end = mem.t_process_end if math.isfinite(mem.t_process_end) else ctx.get_time()
    t0 = mem.t_process_start if math.isfinite(mem.t_process_start) else 0.0
    if mem.state == "SAFE_STOP":
        outcome = f"safe_stop: {mem.reason}"
    elif mem.state == "DONE":
        outcome = "completed"
    else:
        outcome = f"incomplete: still in {mem.state} at {ctx.get_time():.1f} s"
    surf = auto.surface(ctx)
    scan = auto.after_scan(ctx, series)
    fe = scan.form_error().in_um()
    flat = [float(np.std(line) * 1e6) for line in scan.after]
    target_h = auto.target_height(ctx) if math.isfinite(mem.z_target) else float("nan")
    ground = (surf.heights < auto.initial_surface.heights - 1e-9).all(axis=0)
    dev = {}
    if math.isfinite(target_h) and ground.any():
        h = surf.heights[:, ground]
        dev = {"max_above_um": float((h - target_h).max() * 1e6),
               "max_below_um": float((target_h - h).max() * 1e6),
               "mean_um": float((h - target_h).mean() * 1e6)}
    t, f = series.get("display.forces", (np.zeros(1), np.zeros((1, 2))))
    f_res = np.hypot(f[:, 0], f[:, 1])
    spans = state_spans(series)
    durations = {}
    for a, b_, name in spans:
        durations[name] = durations.get(name, 0.0) + (b_ - a)
    return {
        "process": plan.process,
        "layers_um": [round(d * 1e6, 3) for d, _, k in mem.used if k == "layer"],
        "layers_selected_um": [round(d * 1e6, 3) for d in mem.selected],
        "feed_rates_mm_per_s": [round(v * 1e3, 4) for v in mem.feeds],
        "load_percent_target": auto.options.load_percent or None,
        "passes_started": [{"kind": k, "depth_um": round(d * 1e6, 3), "level_mm": round(v * 1e3, 4)}
                           for d, v, k in mem.used],
        "peak_um": mem.peak * 1e6 if math.isfinite(mem.peak) else None,
        "passes": int(mem.passes),
        "process_duration_s": float(t_end - t0),
        "force_limit_N": _levels_summary(plan, mem),
        "force_limit_rule": "Table 8.3 max resultant, planes per depth row, linear in depth, "
                            f"clamped to the table's box, x{plan.limit_scale:g} "
                            "(models/force_limit.py), at the depth of cut the tool meets "
                            "(the layer or the material map's residual and faces, "
                            "models/supervisor_logic.py)",
        "max_force_over_limit": float(mem.max_force_over_limit),
        "deepest_cut_met_um": float(mem.depth_met_max * 1e6),
        "max_resultant_force_estimated_N": float(f_res.max()),
        "excessive_force_events": int(mem.excessive),
        "collisions": int(mem.collisions),
        "outcome": outcome,
        "form_error_um": {k: fe[k] for k in ("n", "max", "mean", "var")},
        "flatness_um": {"up": flat[0], "btm": flat[1]},
        "target_height_mm": target_h * 1e3 if math.isfinite(target_h) else None,
        "surface_vs_target": dev,
        "touch_start_mm": mem.z_touch_start * 1e3,
        "touch_end_mm": mem.z_touch_end * 1e3,
        "touch_slope": ((mem.z_touch_end - mem.z_touch_start) / (plan.y_end - plan.y_start)),
        "backward_motions": [{"t_s": a, "source": b_, "entry": c} for a, b_, c in mem.backward_info],
        "state_time_s": durations,
    }


def state_spans(series):
    """[(t0, t1, state name)] from the logged ``supervisor.state``."""
    if "supervisor.state" not in series:
        return []
    t, code = series["supervisor.state"]
    c = code[:, 0].astype(int)
    if c.size == 0:
        return []
    cut = np.flatnonzero(np.diff(c)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [c.size - 1]])
    return [(float(t[a]), float(t[b]), NAME.get(int(c[a]), str(c[a]))) for a, b in zip(starts, ends)]


__all__ = ["AutoOptions", "Auto", "build_auto", "auto_summary", "after_scan",
           "write_after_scan", "write_state_graph", "state_spans", "backward_library", "CODE"]
