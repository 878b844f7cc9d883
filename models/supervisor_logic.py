"""The automatic deburring process as a state machine (thesis §9, Figure 9.6; §10.1).

Plain Python, no Drake: ``systems/supervisor.py`` wraps :class:`SupervisorLogic` in one
LeafSystem. The states and their transitions are data (:data:`STATES`,
:data:`TRANSITIONS`); :func:`state_graph_dot` draws them, and :meth:`SupervisorLogic.step`
refuses a transition that is not in the table, so the drawing is the code.

The process (all positions are of the tool's lowest generator in W, m; the hexapod pose
is that minus the tool offsets):

1. ``PREPARE``: the spindle is commanded to speed; the hexapod rises by the piezo's
   working elongation; then the piezo extends to it (the workpiece comes back up under
   the tool; a safe stop can then retract it at the piezo's bandwidth, far faster than
   the hexapod's 1 mm/s). ``SPIN_UP`` waits for the speed and the piezo.
2. ``TOUCH_START`` / ``TOUCH_END``: the tool moves down at P_start, later at P_end,
   until the force rises above the touch threshold (§9, Figure 9.1); ``TRAVEL`` lifts it
   by the travel clearance and moves it over the unknown profile between them (a
   contact on the way lifts it one ramp step). The target line is horizontal (the
   thesis assumes zero calibration error, §9) ``depth_of_cut`` below the lower touch;
   the slope of the touch line is reported.
3. ``BACKWARD``: the 2-D DMP backward motion (models/backward_plan.py, §9.2) to
   ``STANDOFF`` short of the pass start, then ``TOUCHING``: parallel to the target line
   until force (§9.3).
4. ``SEARCH``: the ramp step search (§9.1) at the target level toward P_end; excessive
   force -> ``RAMP_STEP`` (one 150 um step back and up) -> on toward P_end. At P_end the
   highest level reached is the peak; ``LAYER_SELECT`` (§9.4) plans the layers from it.
5. ``GRIND``: each layer from P_start side to P_end (ramp steps on excessive force as in
   the search; a layer that needed one is repeated at the same level, at most
   ``max_repeats`` times; a larger layer that needed one makes the rest be planned again
   with the smaller sizes only). ``CLEANING``: one more pass at the target level (§8.2).
6. Zigzag (§10.1, Figure 10.1): after the search, the layers alternate direction; each
   turn (``TURN``) moves just beyond the end of the pass, down to the next level, and the
   touching motion starts the pass back. No backward motion.
7. ``RETRACT`` (tool up) -> ``DONE`` (spindle down, piezo home). ``SAFE_STOP`` (tool up,
   piezo home at once, spindle down) from any state on: F/T saturation
   (``ft_sensor.status`` != 0), hexapod refusal (``hexapod.status`` 2), a collision
   (models/force_limit.CollisionRule) while moving in the air or touching down
   (while cutting, a collision ends in a retract: the ramp step's back-and-up move,
   counted apart from the excessive-force events), unexpected contact in the air above
   the limit, a layer that cannot be cut within the limit, or a process-time limit; the
   reason is kept.

Feed (§9.5): a layer pass runs at ``ProcessPlan.feed_for(depth)`` (the feed-rate network
at the desired load and spindle speed), the search, the touches and the cleaning pass at
``feed``. The supervisor paces its cutting moves itself: ``Memory.cmd`` is the goal of a
move and ``Memory.out``, the command it sends, approaches it at the pass's feed in the
:data:`PACED` states (at once otherwise: the hexapod then moves at its set velocity, the
fastest feed); a move has arrived when ``out`` has reached ``cmd`` and the measured pose
is within ``ARRIVED`` of it.

Excessive force: the resultant of the estimated (Fn, Ft) above the limit (at the pass's
feed) of the depth of cut the tool meets (models/force_limit.ForceLimit x ``limit_scale``). Force above it is
avoided: the ramp step starts on the first sample above ``guard`` x limit (0.98: the
reaction takes the estimator's and the supervisor's tick, docs/assumptions.md).

The depth of cut the tool meets is not the layer's nominal size once the material has
been cut before: a pass leaves it where the deflected tool was (§7.1: the deflection
follows the interaction force), so the next layer meets its own size plus what the pass
above left, and a ramp step leaves a face one step plus that residual high. The
supervisor keeps a **material map** (``Memory.material``, heights of the material's top
in ``ProcessPlan.map_cell`` bins along Y, m; +inf where no pass has been): every tick of a
pass it records the level of the tool's lowest generator plus ``ProcessPlan.residual(Fn,
Ft)`` (the deflection of the tool and the structural loop at the measured forces; the
level alone without contact, an upper bound), and the limit is taken at the largest of
the pass's nominal depth and the height above the pass level of the material the tool's
circle engages ahead (the map's bins within one tool radius whose material lies above
the circle). Without a
``residual`` model the map is off and every pass is limited at its nominal depth.
"""
from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from models.force_limit import CollisionRule, ForceLimit, default_limit
from models.layers import (RAMP_STEP, STANDOFF, RampEvent, circle_reach, layer_levels,
                           pass_start_y, select_layers, zigzag_turn)

#: (code, name, description): the states of Figure 9.6 as built here
STATES = (
    (0, "PREPARE", "spindle on; hexapod up by the piezo's working elongation, then piezo out"),
    (1, "SPIN_UP", "wait for spindle speed and piezo position"),
    (2, "TOUCH_START", "move down at P_start until force > 0"),
    (3, "TRAVEL", "lift, move over the profile to P_end (contact: lift one ramp step)"),
    (4, "TOUCH_END", "move down at P_end until force > 0; fix the target line"),
    (5, "BACKWARD", "2-D DMP backward motion to 100 um short of the pass start"),
    (6, "TOUCHING", "move parallel to the target line until force > 0"),
    (7, "SEARCH", "ramp step search toward P_end at the target level"),
    (8, "RAMP_STEP", "one 150 um step back and one up, then on"),
    (9, "LAYER_SELECT", "layers from the peak: 450, 300, 150 um"),
    (10, "GRIND", "grind a layer toward the end of the pass"),
    (11, "CLEANING", "cleaning pass at the target level"),
    (12, "TURN", "zigzag: beyond the pass end, down to the next level"),
    (13, "RETRACT", "tool up"),
    (14, "DONE", "spindle down, piezo home"),
    (15, "SAFE_STOP", "tool up, piezo home, spindle down; reason kept"),
)
CODE = {name: code for code, name, _ in STATES}
#: states whose moves go at the pass's feed (Memory.out is paced toward Memory.cmd)
PACED = frozenset(("TOUCH_START", "TOUCH_END", "TOUCHING", "SEARCH", "RAMP_STEP", "GRIND",
                   "CLEANING"))
NAME = {code: name for code, name, _ in STATES}

#: (from, to, condition)
TRANSITIONS = (
    ("PREPARE", "SPIN_UP", "hexapod raised"),
    ("SPIN_UP", "TOUCH_START", "speed and piezo reached"),
    ("TOUCH_START", "TRAVEL", "force > touch"),
    ("TRAVEL", "TOUCH_END", "over P_end"),
    ("TOUCH_END", "BACKWARD", "force > touch: target line"),
    ("BACKWARD", "TOUCHING", "last waypoint"),
    ("TOUCHING", "SEARCH", "force > touch (search pass)"),
    ("TOUCHING", "GRIND", "force > touch (layer pass)"),
    ("TOUCHING", "CLEANING", "force > touch (cleaning pass)"),
    ("TOUCHING", "LAYER_SELECT", "pass end, no contact (search)"),
    ("TOUCHING", "BACKWARD", "pass end, no contact: next pass"),
    ("TOUCHING", "TURN", "pass end, no contact: next pass (zigzag)"),
    ("TOUCHING", "RETRACT", "pass end, no contact: last pass"),
    ("SEARCH", "RAMP_STEP", "force > limit, or collision"),
    ("GRIND", "RAMP_STEP", "force > limit, or collision"),
    ("CLEANING", "RAMP_STEP", "force > limit, or collision"),
    ("TOUCHING", "RAMP_STEP", "collision"),
    ("RAMP_STEP", "SEARCH", "stepped (search)"),
    ("RAMP_STEP", "GRIND", "stepped (layer)"),
    ("RAMP_STEP", "CLEANING", "stepped (cleaning)"),
    ("SEARCH", "LAYER_SELECT", "P_end reached: peak"),
    ("LAYER_SELECT", "BACKWARD", "layers planned"),
    ("LAYER_SELECT", "TURN", "layers planned (zigzag)"),
    ("LAYER_SELECT", "RETRACT", "nothing above the target"),
    ("GRIND", "BACKWARD", "pass end: next pass"),
    ("GRIND", "TURN", "pass end: next pass (zigzag)"),
    ("GRIND", "RETRACT", "pass end: last pass"),
    ("CLEANING", "RETRACT", "pass end"),
    ("TURN", "TOUCHING", "at the next level"),
    ("RETRACT", "DONE", "tool up"),
    ("*", "SAFE_STOP", "F/T saturation, hexapod refusal, collision in the air, time limit"),
)
_ALLOWED = {(a, b) for a, b, _ in TRANSITIONS}


def state_graph_dot(title: str = "supervisor (thesis Figure 9.6)") -> str:
    """DOT text of :data:`STATES` and :data:`TRANSITIONS` (graphviz)."""
    lines = [f'digraph supervisor {{', f'  label="{title}"; labelloc=t; rankdir=TB;',
             '  node [shape=box, style="rounded,filled", fillcolor="#eef3fb", fontsize=10];',
             '  edge [fontsize=8];']
    for code, name, desc in STATES:
        fill = {"SAFE_STOP": "#f8d0d0", "DONE": "#d8f0d0"}.get(name, "#eef3fb")
        lines.append(f'  {name} [label="{code} {name}\\n{desc}", fillcolor="{fill}"];')
    for a, b, cond in TRANSITIONS:
        if a == "*":
            lines.append(f'  ANY [shape=plaintext, style="", label="any state"];')
            lines.append(f'  ANY -> {b} [label="{cond}", color="#c03030"];')
        else:
            lines.append(f'  {a} -> {b} [label="{cond}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


#: N, touch threshold: "force rises above zero" (§9.3). assumption: 10x the F/T noise
#: (0.02 N, models/ft_sensor.py) so noise never fakes a touch
TOUCH_FORCE = 0.2
#: m, lift for travelling over the unknown profile (assumption: the Appendix B profiles
#: rise 1.4 mm from their lowest to their highest point; 2 mm clears them)
TRAVEL_CLEARANCE = 2.0e-3
#: m, the piezo's working elongation (assumption: mid-stroke of the 1 mm P-602, §3.2)
PIEZO_WORK = 0.5e-3
#: V per m of piezo elongation: E-610 servo 0-10 V = 0-1 mm (§3.2)
VOLTS_PER_METRE = 1e4
#: m, touch moves go at most this far below the start (assumption: > the 1 mm stroke)
TOUCH_SEARCH_DEPTH = 3.0e-3
#: dy/dz of the touch moves at P_start and P_end (assumption): a touch needs some feed
#: along Y, as a rubbing contact does (the force law, models/grinding_force.py, gives no
#: force at zero feed); 0.25 makes the contact land within a quarter of the descent of
#: the point aimed at
TOUCH_SLOPE = 0.25
#: m, "arrived" tolerance on the measured pose (the hexapod lands on its target exactly)
ARRIVED = 0.2e-6
#: m, lift of a safe stop / the final retract (assumption)
RETRACT_LIFT = 1.0e-3
#: relative spindle speed tolerance of the spin-up (assumption: 2 %)
SPEED_TOL = 0.02
#: m, piezo settled tolerance (assumption: 5 um, 0.5 % of the stroke)
PIEZO_TOL = 5e-6
#: m, the backward motion's room above the higher of its ends (assumption: caps the
#: library's arcs, 3-4 mm high as demonstrated, to what the hexapod crosses quickly)
BACKWARD_HEADROOM = 1.0e-3


@dataclass(frozen=True)
class ProcessPlan:
    """What the supervisor is told (SI; positions of the tool's lowest generator in W).

    y_start, y_end: P_start and P_end (m). depth_of_cut: target line below the lower
    touch (m). last_layer: required last layer depth (m) or None. spindle_speed: rad/s.
    feed: m/s, of the search, the touches and the cleaning pass (layers: ``feed_for``; the
    supervisor paces its cuts at it, :data:`PACED`). process: "layers" or "zigzag".
    cleaning_pass: bool. tool_offset: (y, z) m from hexapod pose to tool bottom.
    tool_radius: m. limit_scale, guard: see module docstring. max_repeats: per level.
    y_edge: the workpiece's front edge (m), known from its mounting: passes at the levels
    the search started from begin behind it (the material reaches from it to P_start).
    time_limit: s of process time before a safe stop. backward: callable
    (start, goal, y_range, z_range) -> waypoints (n, 2) and info dict, or None (polyline).
    """

    y_start: float
    y_end: float
    depth_of_cut: float = 50e-6
    last_layer: float | None = None
    spindle_speed: float = 30000 * 2 * math.pi / 60
    feed: float = 0.2e-3
    process: str = "layers"
    cleaning_pass: bool = True
    tool_offset: tuple = (0.0, 0.0)
    tool_radius: float = 2e-3
    limit_scale: float = 1.0
    guard: float = 0.98
    max_repeats: int = 3
    time_limit: float = 3600.0
    touch_force: float = TOUCH_FORCE
    travel_clearance: float = TRAVEL_CLEARANCE
    piezo_work: float = PIEZO_WORK
    layer_sizes: tuple = (450e-6, 300e-6, 150e-6)
    ramp_step: float = RAMP_STEP
    standoff: float = STANDOFF
    collision_rate: float = 50.0
    collision_window: float = 0.010
    backward: Callable | None = None
    force_limit: ForceLimit | None = None
    y_edge: float | None = None  # front edge of the workpiece (m; None: y_start)
    #: (Fn, Ft) N -> m: height above the tool's lowest generator at which a cut at those
    #: forces leaves the material (tool + structural-loop deflection, §7.1); None: no map
    residual: Callable | None = None
    map_cell: float = 0.1e-3  # m, bin of the material map (module docstring)
    #: layer depth (m) -> feed (m/s): the feed-rate network of §9.5 at the desired load
    #: and speed; None: every pass at ``feed``
    feed_for: Callable | None = None

    @property
    def front(self) -> float:
        """Where the material begins at the front (the workpiece's mounted edge)."""
        return self.y_start if self.y_edge is None else min(self.y_edge, self.y_start)

    def __post_init__(self):
        if self.process not in ("layers", "zigzag"):
            raise ValueError(f"process: expected 'layers' or 'zigzag', got {self.process!r}")
        if not self.y_end > self.y_start:
            raise ValueError(f"y_end ({self.y_end}) must be beyond y_start ({self.y_start})")
        if not self.depth_of_cut >= 0:
            raise ValueError(f"depth_of_cut: expected >= 0 m, got {self.depth_of_cut!r}")

    def limit(self, depth: float, feed: float | None = None) -> float:
        """Excessive-force limit (N) at a depth of cut (m) and feed (m/s; None: ``feed``)."""
        fl = self.force_limit or default_limit()
        return self.limit_scale * fl.limit(depth, self.spindle_speed,
                                           self.feed if feed is None else feed)

    def pass_feed(self, kind: str, depth: float) -> float:
        """Feed (m/s) of a pass: a layer's from ``feed_for`` (§9.5), else ``feed`` (the
        search, the touches and the cleaning pass run at the set feed, as in §8.2)."""
        if kind == "layer" and self.feed_for is not None:
            return float(self.feed_for(depth))
        return self.feed


@dataclass(frozen=True)
class Memory:
    """The supervisor's record (the LeafSystem's abstract state): immutable, every
    change makes a new one (``dataclasses.replace``)."""

    state: str = "PREPARE"
    t_state: float = 0.0
    cmd: tuple = (0.0,) * 6  # hexapod pose command
    piezo: float = 0.0  # m
    spindle: float = 0.0  # rad/s
    z_touch_start: float = math.nan
    z_touch_end: float = math.nan
    z_target: float = math.nan
    pass_kind: str = "search"  # search | layer | cleaning
    level: float = math.nan  # current pass level (m)
    nominal_level: float = math.nan  # the level the pass is meant to reach
    pass_depth: float = 150e-6  # depth of cut the limit is taken at
    direction: float = 1.0
    pass_end_y: float = math.nan
    waypoints: tuple = ()
    wp_index: int = 0
    events: tuple = ()  # RampEvent of the search
    steps_in_pass: int = 0
    repeats: int = 0
    layers: tuple = ()
    levels: tuple = ()
    layer_index: int = -1
    peak: float = math.nan
    passes: int = 0
    excessive: int = 0
    collisions: int = 0
    reason: str = ""
    history: tuple = ()  # (t, state name)
    backward_info: tuple = ()
    t_process_start: float = math.nan
    t_process_end: float = math.nan
    max_force_over_limit: float = 0.0  # max F / limit while grinding
    size_cap: tuple = (450e-6, 300e-6, 150e-6)  # layer sizes still allowed
    used: tuple = ()  # (depth m, level m, kind) of every pass started, in order
    selected: tuple = ()  # the layers of the selection at LAYER_SELECT (§9.4)
    material: tuple = ()  # material map: top height per bin (m, +inf unknown; () off)
    depth_met_max: float = 0.0  # largest depth of cut met (m) the limit was taken at
    limit_now: float = 0.0  # N, the excessive-force limit of the last cutting tick
    met_cache: tuple = field(default=(), compare=False)  # (bin, dir, level, depth met)
    material_before: tuple = ()  # the map when the current pass began
    out: tuple = ()  # the pose command sent: ``cmd`` approached at ``feed`` while cutting
    feed: float = math.nan  # m/s, of the current pass
    feeds: tuple = ()  # m/s, of every pass started (as ``used``)
    pass_top: tuple = ()  # highest record per bin in the current pass (-inf: none)

    def __deepcopy__(self, memo):
        # immutable all the way down (numbers, strings, tuples): Drake's clone of the
        # abstract state can share it
        return self

    def __copy__(self):
        return self


_MEMORY_FIELDS = frozenset(f.name for f in dataclasses.fields(Memory))


def replace(m, **changes):
    """``dataclasses.replace`` of a :class:`Memory` without running its ``__init__`` (43
    fields: ~20 µs a tick on a quiet core, most of the supervisor's budget, against ~1 µs
    for a dict copy); other dataclasses go to ``dataclasses.replace``."""
    if type(m) is not Memory:
        return dataclasses.replace(m, **changes)
    bad = changes.keys() - _MEMORY_FIELDS
    if bad:
        raise TypeError(f"Memory has no field(s) {sorted(bad)}")
    new = object.__new__(Memory)
    d = new.__dict__
    d.update(m.__dict__)
    d.update(changes)
    return new


class SupervisorLogic:
    """Step function of the state machine (module docstring)."""

    def __init__(self, plan: ProcessPlan, time_step: float):
        self.plan = plan
        self.dt = float(time_step)
        self.rule = CollisionRule(rate=plan.collision_rate, window=plan.collision_window,
                                  time_step=self.dt)
        self._ty, self._tz = plan.tool_offset
        self._fn = self._ft = 0.0
        self._lim_key, self._lim = None, math.nan
        # the map spans the passes' reach: the front edge and P_end, one tool diameter out
        self._map_y0 = plan.front - 2.0 * plan.tool_radius
        self._map_n = int(math.ceil((plan.y_end + 2.0 * plan.tool_radius - self._map_y0)
                                    / plan.map_cell)) + 1
        self._reach = max(1, int(plan.tool_radius / plan.map_cell))
        # the tool circle's height above its lowest generator k bins ahead: material there
        # is met only above this sag
        r = plan.tool_radius
        self._sag = tuple(r - math.sqrt(max(r * r - (k * plan.map_cell) ** 2, 0.0))
                          for k in range(self._reach + 1))

    # ---------------------------------------------------------------- helpers
    def initial(self, pose0) -> Memory:
        material = (math.inf,) * self._map_n if self.plan.residual is not None else ()
        return Memory(cmd=tuple(float(v) for v in pose0), history=((0.0, "PREPARE"),),
                      size_cap=tuple(sorted(self.plan.layer_sizes, reverse=True)),
                      material=material, material_before=material,
                      pass_top=(-math.inf,) * len(material),
                      out=tuple(float(v) for v in pose0), feed=self.plan.feed)

    def _bin(self, y: float) -> int:
        return min(max(int(round((y - self._map_y0) / self.plan.map_cell)), 0), self._map_n - 1)

    def depth_met(self, m: Memory, y: float) -> float:
        """Depth of cut (m) the tool meets ahead of ``y`` at the pass level by the map
        (module docstring): the largest height above the level of the material the tool's
        circle engages (above the circle's sag there), over the bins from the one under the
        tool to ``tool_radius`` ahead, as the earlier passes left them
        (``Memory.material_before``: the limit must not fall while the tool still cuts
        what lies under it, e.g. at the workpiece's end). On a flat layer that is the
        layer's depth; at a face it is the face's height once the circle reaches it. 0
        where the map knows nothing or nothing is engaged."""
        # what the earlier passes left: the material under the tool and ahead of it
        mat = m.material_before or m.material
        if not mat:
            return 0.0
        i, d, n = self._bin(y), (1 if m.direction > 0 else -1), self._map_n
        key = (i, d, m.level)
        if m.met_cache[:3] == key:  # bins ahead change only when the tool moves on
            return m.met_cache[3]
        best, lv = -math.inf, m.level
        for k in range(self._reach + 1):
            j = i + d * k
            if j < 0 or j >= n:
                break
            v = mat[j]
            # +inf: no pass has been there; below the circle: not engaged yet
            if best < v < math.inf and v - self._sag[k] > lv:
                best = v
        met = best - lv if best > -math.inf else 0.0
        object.__setattr__(m, "met_cache", key + (met,))  # a cache, not part of the record
        return met

    def _record(self, m: Memory, y: float, z: float) -> Memory:
        """The material the tool leaves at ``y`` after this tick (module docstring). A bin
        keeps the highest record of the current pass (the material varies within a bin;
        the limit wants its top) and the lower of that and what the earlier passes left."""
        if not m.material:
            return m
        h = z + self.plan.residual(self._fn, self._ft) if self._fn > self.plan.touch_force else z
        i = self._bin(y)
        if h <= m.pass_top[i] + 1e-7:  # (0.1 um: noise does not rebuild the map each tick)
            return m
        v = min(m.material_before[i], h)
        return replace(m, pass_top=m.pass_top[:i] + (h,) + m.pass_top[i + 1:],
                       material=m.material[:i] + (v,) + m.material[i + 1:])

    def _pose(self, m: Memory, y: float, z: float) -> tuple:
        c = list(m.cmd)
        c[1], c[2] = y - self._ty, z - self._tz
        return tuple(c)

    def _go(self, m: Memory, state: str, t: float, **kw) -> Memory:
        if (m.state, state) not in _ALLOWED and state != "SAFE_STOP":
            raise RuntimeError(f"supervisor: transition {m.state} -> {state} is not in TRANSITIONS")
        return replace(m, state=state, t_state=t, history=m.history + ((t, state),), **kw)

    def safe_stop(self, m: Memory, t: float, reason: str, y: float, z: float) -> Memory:
        m = self._go(m, "SAFE_STOP", t, reason=reason)
        return replace(m, cmd=self._pose(m, y, z + RETRACT_LIFT), piezo=0.0, spindle=0.0,
                       t_process_end=t)

    def _arrived(self, m, y, z):
        if m.out and m.out != m.cmd:  # the paced command is still on its way
            return False
        cy, cz = m.cmd[1] + self._ty, m.cmd[2] + self._tz
        return abs(y - cy) <= ARRIVED and abs(z - cz) <= ARRIVED

    # ---------------------------------------------------------------- step
    def step(self, m: Memory, t: float, pose, hex_status: float, ft_status: float,
             forces, speed: float, load_percent: float, piezo_pos: float,
             f_old: float = 0.0) -> Memory:
        """One tick: the record after it (``m`` itself if nothing changed). ``f_old``: the
        normal force ``collision_window`` ago (the caller keeps the window). ``Memory.out``
        is the pose command to send."""
        new = self._step(m, t, pose, hex_status, ft_status, forces, speed, load_percent,
                         piezo_pos, f_old)
        return self._pace(new, fresh=new is not m)

    def _pace(self, m: Memory, fresh: bool = False) -> Memory:
        """Move the sent command ``out`` toward the goal ``cmd``: at the pass's feed along
        the straight line while touching, cutting and stepping (§9.5 picks a feed per
        pass; the hexapod's set velocity is at least the fastest feed), at once otherwise
        (the hexapod moves there at its set velocity)."""
        out, cmd = m.out, m.cmd
        if out == cmd:
            return m
        if m.state not in PACED or not out:
            o = cmd
        else:
            dy, dz = cmd[1] - out[1], cmd[2] - out[2]
            d = math.hypot(dy, dz)
            s = (m.feed if math.isfinite(m.feed) else self.plan.feed) * self.dt
            if d <= s:
                o = cmd
            else:
                k = s / d
                o = list(cmd)
                o[1], o[2] = out[1] + k * dy, out[2] + k * dz
                o = tuple(o)
        if fresh:  # made this tick and not yet shared: set it instead of a second copy
            object.__setattr__(m, "out", o)
            return m
        return replace(m, out=o)

    def _step(self, m, t, pose, hex_status, ft_status, forces, speed, load_percent,
              piezo_pos, f_old):
        p = self.plan
        # Python floats: NumPy scalars make every later operation (and round) slower
        y, z = float(pose[1]) + self._ty, float(pose[2]) + self._tz
        fn, ft = float(forces[0]), float(forces[1])
        hex_status, ft_status, f_old = float(hex_status), float(ft_status), float(f_old)
        f = math.sqrt(fn * fn + ft * ft)  # resultant: the limit is on it (Table 8.3)
        # touches and collisions on Fn: Ft comes from the torque over the 2 mm radius,
        # ~5x noisier (eq. 6.2)
        st = m.state
        if st in ("SAFE_STOP", "DONE"):
            return m
        old = f_old
        if ft_status != 0:
            return self.safe_stop(m, t, f"F/T sensor saturated (status {ft_status:g}) in {st}", y, z)
        if hex_status == 2:
            return self.safe_stop(m, t, f"hexapod refused the command {np.round(m.cmd[:3], 6).tolist()} m in {st}", y, z)
        if t > p.time_limit:
            return self.safe_stop(m, t, f"process time limit {p.time_limit:g} s reached in {st}", y, z)
        self._fn, self._ft = fn, ft
        if t > 5 * self.dt * self.rule.n and fn - old > self.rule.threshold and st != "RAMP_STEP":
            # (in RAMP_STEP the tool is already retracting from the rise)
            m = replace(m, collisions=m.collisions + 1)
            what = (f"collision: normal force rose {fn - old:.2f} N in "
                    f"{self.rule.n * self.dt * 1e3:.0f} ms in {st} at y = {y * 1e3:.3f} mm")
            if st in ("SEARCH", "GRIND", "CLEANING", "TOUCHING"):
                # §7.2: a collision ends in a retract: the ramp step's back-and-up move
                return self._ramp(m, t, y, z, collision=True)
            return self.safe_stop(m, t, what, y, z)
        return getattr(self, "_s_" + st.lower())(m, t, y, z, f, speed, piezo_pos)

    # ---------------------------------------------------------------- states
    def _s_prepare(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if m.t_state == 0.0 and m.spindle == 0.0:
            z_up = m.cmd[2] + self._tz + p.piezo_work
            return replace(m, spindle=p.spindle_speed, cmd=self._pose(m, y, z_up), t_state=t + 1e-12)
        if self._arrived(m, y, z):
            return self._go(replace(m, piezo=p.piezo_work), "SPIN_UP", t)
        return m

    def _s_spin_up(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if (abs(speed - p.spindle_speed) <= SPEED_TOL * p.spindle_speed
                and abs(piezo - p.piezo_work) <= PIEZO_TOL and t - m.t_state > 0.05):
            m = self._go(m, "TOUCH_START", t, t_process_start=t)
            return replace(m, cmd=self._touch_target(m, y, z))
        return m

    def _s_touch_start(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if self._fn > p.touch_force:
            zt = z + p.travel_clearance
            # the end touch aims at P_end: it starts a quarter of the expected descent behind
            ye = p.y_end - TOUCH_SLOPE * p.travel_clearance
            m = self._go(m, "TRAVEL", t, z_touch_start=z, waypoints=((y, zt), (ye, zt)),
                         wp_index=0)
            return replace(m, cmd=self._pose(m, y, zt))
        if self._arrived(m, y, z):
            return self.safe_stop(m, t, "touch at P_start: no contact within "
                                        f"{TOUCH_SEARCH_DEPTH * 1e3:g} mm", y, z)
        return m

    def _follow(self, m, y, z):
        """Advance along m.waypoints; returns (memory, done)."""
        wy, wz = m.waypoints[m.wp_index]
        if not self._arrived(m, y, z):
            return m, False
        if m.wp_index + 1 >= len(m.waypoints):
            return m, True
        i = m.wp_index + 1
        wy, wz = m.waypoints[i]
        return replace(m, wp_index=i, cmd=self._pose(m, wy, wz)), False

    def _s_travel(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if self._fn > p.touch_force and m.wp_index > 0 and self._arrived_z(m, z):
            # unknown profile higher than the clearance: lift one ramp step and go on
            zt = z + p.ramp_step
            wps = ((y, zt), (m.waypoints[-1][0], zt))
            return replace(m, waypoints=wps, wp_index=0, cmd=self._pose(m, y, zt))
        m, done = self._follow(m, y, z)
        if done:
            m = self._go(m, "TOUCH_END", t)
            return replace(m, cmd=self._touch_target(m, y, z))
        return m

    def _touch_target(self, m, y, z):
        """Far end of a touch move: down TOUCH_SEARCH_DEPTH, forward TOUCH_SLOPE of it."""
        return self._pose(m, y + TOUCH_SLOPE * TOUCH_SEARCH_DEPTH, z - TOUCH_SEARCH_DEPTH)

    def _arrived_z(self, m, z):
        return abs(z - (m.cmd[2] + self._tz)) <= ARRIVED

    def _s_touch_end(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if self._fn > p.touch_force:
            z_target = min(m.z_touch_start, z) - p.depth_of_cut
            m = replace(m, z_touch_end=z, z_target=z_target)
            # off the surface first (straight up two ramp steps), then the backward motion
            lift = z + 2 * p.ramp_step
            return self._start_pass(m, t, y, lift, "search", z_target, p.ramp_step, 1.0,
                                    prefix=((y, lift),))
        if self._arrived(m, y, z):
            return self.safe_stop(m, t, "touch at P_end: no contact within "
                                        f"{TOUCH_SEARCH_DEPTH * 1e3:g} mm", y, z)
        return m

    def _front(self):
        return self.plan.y_start

    def _pass_start(self, m, level, direction):
        p = self.plan
        if direction > 0:
            return pass_start_y(level, m.events, p.front, m.z_touch_start, p.tool_radius,
                                1.0, p.standoff)
        # a -Y pass starts beyond P_end: the material there is at most the level just cut
        return zigzag_turn(p.y_end, max(m.level - level, 0.0) + 50e-6, p.tool_radius, 1.0,
                           p.standoff)

    def _pass_end(self, m, level, direction):
        p = self.plan
        if direction > 0:
            return p.y_end
        return pass_start_y(level, m.events, p.front, m.z_touch_start, p.tool_radius,
                            1.0, p.standoff)

    def _start_pass(self, m, t, y, z, kind, level, depth, direction, prefix=()):
        """Plan the move to the start of a pass (backward motion, or a zigzag turn)."""
        p = self.plan
        ys = self._pass_start(m, level, direction)
        feed = p.pass_feed(kind, depth)
        m = replace(m, feed=feed, feeds=m.feeds + (feed,), pass_kind=kind, level=level, nominal_level=level, pass_depth=depth,
                    direction=direction, pass_end_y=self._pass_end(m, level, direction),
                    steps_in_pass=0, used=m.used + ((depth, level, kind),),
                    material_before=m.material, pass_top=(-math.inf,) * len(m.material))
        if p.process == "zigzag" and kind != "search" and m.state in ("GRIND", "LAYER_SELECT",
                                                                     "TOUCHING", "CLEANING"):
            wps = ((ys, z), (ys, level))
            m = self._go(m, "TURN", t, waypoints=wps, wp_index=0)
            return replace(m, cmd=self._pose(m, *wps[0]))
        goal = (ys, level)
        lo = level
        hi = max(z, level) + BACKWARD_HEADROOM
        yr = (min(y, ys) - 3e-3, max(y, ys) + 3e-3)
        if p.backward is not None:
            wps, info = p.backward((y, z), goal, yr, (lo, hi))
        else:
            from models.backward_plan import polyline
            wps, info = polyline((y, z), goal, max(z, level) + 0.5e-3), {"source": "polyline"}
        wps = tuple(prefix) + tuple((float(a), float(b)) for a, b in wps)
        m = self._go(m, "BACKWARD", t, waypoints=wps, wp_index=0,
                     backward_info=m.backward_info + ((t, info.get("source", ""),
                                                       info.get("entry_id", "")),))
        return replace(m, cmd=self._pose(m, *wps[0]))

    def _s_backward(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        if f > p.limit(p.layer_sizes[-1]):
            return self.safe_stop(m, t, f"unexpected contact {f:.2f} N during the backward "
                                        f"motion at y = {y * 1e3:.3f} mm", y, z)
        m, done = self._follow(m, y, z)
        if done:
            return self._touching(m, t, y)
        return m

    _s_turn = _s_backward

    def _touching(self, m, t, y):
        m = self._go(m, "TOUCHING", t)
        return replace(m, cmd=self._pose(m, m.pass_end_y, m.level))

    def _grind_state(self, kind):
        return {"search": "SEARCH", "layer": "GRIND", "cleaning": "CLEANING"}[kind]

    def _s_touching(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        m = self._record(m, y, z)
        if self._fn > p.touch_force:
            m = self._go(m, self._grind_state(m.pass_kind), t, passes=m.passes + 1)
            return m
        if self._arrived(m, y, z):  # the whole pass in the air
            return self._pass_done(replace(m, passes=m.passes + 1), t, y, z)
        return m

    def _s_search(self, m, t, y, z, f, speed, piezo):
        p = self.plan
        depth = max(m.pass_depth, self.depth_met(m, y))
        key = (depth, m.feed)
        if key != self._lim_key:  # the depth met changes per map bin, not per tick
            self._lim_key = key
            self._lim = p.limit(depth, m.feed if math.isfinite(m.feed) else None)
        lim = self._lim
        if f / lim > m.max_force_over_limit or depth > m.depth_met_max or lim != m.limit_now:
            m = replace(m, max_force_over_limit=max(m.max_force_over_limit, f / lim),
                        depth_met_max=max(m.depth_met_max, depth), limit_now=lim)
        if f > p.guard * lim:
            return self._ramp(m, t, y, z)
        m = self._record(m, y, z)
        if self._arrived(m, y, z):
            return self._pass_done(m, t, y, z)
        return m

    def _ramp(self, m, t, y, z, collision=False):
        """One ramp step back and up from the pass level (§9.1), on excessive force or a
        collision (counted apart)."""
        p = self.plan
        zl = m.level if math.isfinite(m.level) else z
        ys, zs = y - m.direction * p.ramp_step, zl + p.ramp_step
        ev = m.events + (RampEvent(y, zl),) if m.pass_kind == "search" else m.events
        m = self._go(m, "RAMP_STEP", t, excessive=m.excessive + (0 if collision else 1),
                     events=ev, steps_in_pass=m.steps_in_pass + 1, level=zs)
        return replace(m, cmd=self._pose(m, ys, zs))

    _s_grind = _s_search
    _s_cleaning = _s_search

    def _s_ramp_step(self, m, t, y, z, f, speed, piezo):
        if self._arrived(m, y, z):
            m = self._go(m, self._grind_state(m.pass_kind), t)
            return replace(m, cmd=self._pose(m, m.pass_end_y, m.level))
        return m

    def _pass_done(self, m, t, y, z):
        p = self.plan
        if m.pass_kind == "search":
            peak = m.level - m.z_target
            m = self._go(m, "LAYER_SELECT", t, peak=peak)
            layers = select_layers(max(peak, 0.0), p.last_layer, p.layer_sizes)
            top = m.z_target + sum(layers) if layers else m.z_target
            levels = layer_levels(top, layers)
            m = replace(m, layers=tuple(layers), levels=tuple(levels), layer_index=-1,
                        repeats=0, selected=tuple(layers))
            if not layers and not p.cleaning_pass:
                return self._retract(m, t, y, z)
            return self._next_layer(m, t, y, z, advance=True)
        if m.pass_kind == "cleaning":
            return self._retract(m, t, y, z)
        # a layer that needed ramp steps: this cell cannot cut that depth within the
        # limit here, so the rest is planned again with the smaller sizes only (from the
        # highest level of the pass: levels only rise within a pass); a 150 um layer that
        # still needs steps is repeated, at most max_repeats times
        if m.steps_in_pass > 0:
            smaller = tuple(sz for sz in m.size_cap if sz < m.pass_depth - 1e-9)
            if m.pass_kind == "layer" and smaller:
                rest = m.level - m.z_target
                last = p.last_layer if (p.last_layer is not None
                                        and p.last_layer < m.pass_depth - 1e-9) else None
                layers = select_layers(max(rest, 0.0), last, smaller)
                i = m.layer_index + 1
                m = replace(m, size_cap=smaller, repeats=0,
                            layers=m.layers[:i] + tuple(layers),
                            levels=m.levels[:i] + tuple(layer_levels(m.level, layers)))
                return self._next_layer(m, t, y, z, advance=True)
            if m.repeats >= p.max_repeats:
                return self.safe_stop(m, t, f"layer at {m.nominal_level * 1e3:.3f} mm could not "
                                            f"be cut within the force limit in "
                                            f"{p.max_repeats + 1} passes", y, z)
            return self._next_layer(replace(m, repeats=m.repeats + 1), t, y, z, advance=False)
        return self._next_layer(replace(m, repeats=0), t, y, z, advance=True)

    def _next_layer(self, m, t, y, z, advance):
        p = self.plan
        i = m.layer_index + (1 if advance else 0)
        direction = -m.direction if p.process == "zigzag" else 1.0
        if i >= len(m.layers):
            if p.cleaning_pass:
                return self._start_pass(replace(m, layer_index=i), t, y, z, "cleaning",
                                        m.z_target, m.layers[-1] if m.layers else p.ramp_step,
                                        direction)
            return self._retract(m, t, y, z)
        return self._start_pass(replace(m, layer_index=i), t, y, z, "layer", m.levels[i],
                                m.layers[i], direction)

    def _retract(self, m, t, y, z):
        m = self._go(m, "RETRACT", t, t_process_end=t)
        return replace(m, cmd=self._pose(m, y, z + RETRACT_LIFT))

    def _s_retract(self, m, t, y, z, f, speed, piezo):
        if self._arrived(m, y, z):
            m = self._go(m, "DONE", t)
            return replace(m, spindle=0.0, piezo=0.0)
        return m

    def _s_layer_select(self, m, t, y, z, f, speed, piezo):  # transient: handled in _pass_done
        return m
