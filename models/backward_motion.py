"""Backward rhythmic motions from the 6-DOF haptic setup: synthetic demonstrations,
ellipse fit, segmentation and per-segment DMP learning (thesis §3.1, §7.4, §8.5,
Figures 8.12-8.16).

**The task** (§8.5.1).  With the spindle on the Phantom 6-DOF haptic device, a person
grinds along a sinusoidal workpiece in +Y (a *stroke*, in contact), then lifts the tool
and loops back over the workpiece to a new start position behind (-Y): the *backward
rhythmic motion*.  Its Y/Z path is close to an elliptic arc (§8.5.2).  The thesis
observes that the experienced participants' loops are alike, while the expert "moves
tangentially to the surface of the workpiece" when leaving and entering it, which lowers
the normal force.

**Synthetic demonstrations** (``make_dataset``; every number an ``assumption``, the
thesis gives no dimensions).  The workpiece surface is z = A_w sin(2 pi y / lambda) with
A_w = 0.5 mm, lambda = 20 mm (``SinusoidalSurface``).  Each record alternates strokes
(speed ~12 mm/s, tool 20 um into the surface, Fn = 4 N + 0.1 N noise + a touchdown
spike) with backward loops.  A loop from S (end of a stroke) to G (a new start 10-16 mm
behind S, both on the surface) is an arc of the ellipse that passes through S and G,
has its major axis along the chord S-G, semi-axis ratio B/A = ``aspect`` and its centre
k*B above the chord: it leaves S at theta_s = -asin(k) and is run counter-clockwise
(up, back, down) to pi - theta_s.  Experienced participants: k ~ 0.4, aspect ~ 0.7 -
the tool leaves and enters at ~55-60 deg to the surface.  Expert: k ~ 0.8,
aspect ~ 0.35 - it continues forward, curves up, comes back high and curves down onto
G at ~15 deg (tangential).  The phase follows a minimum-jerk profile blended with a
constant speed (``end_speed`` fraction) so the tool still moves at touchdown; the
touchdown adds a normal-force spike 300 N/(m/s) x the normal approach speed (decaying in
30 ms), which is why the tangential expert touches down more softly.  The haptic device
is logged at 200 Hz (the thesis has "more than 100 points" per motion) as a 6-DOF pose
(x, y, z in m; rx, ry, rz in rad) with 30 um white noise and a 9 Hz, 20 um
physiological tremor on each position axis, 2 mrad on the angles.

**Segmentation** (``segment_backward_motion``, Figures 8.15-8.16).

1. The backward motions are the runs of samples *off* the surface (Fn below
   ``contact_force`` = 0.5 N) between two strokes, with the last/first contact sample
   on either side (``find_backward_motions``).
2. An ellipse is fitted to the motion (``models.ellipse.fit_ellipse``, geometric
   refinement: a loop covers only 60-85 % of its ellipse).  Each sample is projected to
   its parametric angle, the angle is unwrapped and smoothed in time by a smoothing
   spline (GCV, ``scipy.interpolate.make_smoothing_spline``), and the motion is replaced
   by the fitted ellipse at these angles: the "smoother human movement" of §8.5.2, with
   the human's timing kept.
3. Departure / arrival angles = acute angle between the path tangent at its ends and the
   surface tangent there (the surface is known, §6.2; without it the chord S-G stands in).
   Their mean below ``tangential_angle`` (30 deg, assumption, between the two groups)
   marks an expert-style (tangential) motion.
4. Boundaries, on the smoothed path, with d the backward direction sign(G_y - S_y):
   * b2 = first sample whose Y reaches the goal's Y ((y - G_y) d >= 0);
   * tangential only: b1 = first sample, after the path's forward-most point, that is
     back over the start's Y ((y - S_y) d >= 0).
   Steep (experienced): **approach** [S, b2] + **curve** [b2, G] (Figure 8.15: "the
   approaching trajectory moves until the end Y-position, then the curved trajectory
   performs the arc movement to the goal").  Tangential (expert): **curve** (moving
   away) [S, b1] + **approach** [b1, b2] + **curve** [b2, G] (Figure 8.16).  A segment
   with fewer than ``MIN_SEGMENT_SAMPLES`` samples is merged into its neighbour.
5. Each segment is learnt as a 2-D DMP (``models.dmp.DMP``, eq. 7.5-7.8) and stored
   with its start-to-goal vector (``learn_motion``).

Units: m, s, N, rad throughout; Y/Z arrays are (N, 2) of (y, z).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_smoothing_spline

from models.dmp import DMP
from models.ellipse import EllipseFit, fit_ellipse

__all__ = [
    "SinusoidalSurface",
    "Demonstrator",
    "default_demonstrators",
    "TrueLoop",
    "Demonstration",
    "BackwardDataset",
    "make_dataset",
    "simulate_demonstration",
    "find_backward_motions",
    "MotionSegment",
    "SegmentedMotion",
    "segment_backward_motion",
    "segment_demonstration",
    "LearnedSegment",
    "LearnedMotion",
    "learn_motion",
    "APPROACH",
    "CURVE",
]

APPROACH = "backward_approach"
CURVE = "backward_curve"
#: Fewest samples in a segment (models.dmp.MIN_SAMPLES is 10).
MIN_SEGMENT_SAMPLES = 10
#: Contact threshold on Fn (N) separating strokes from the backward motion (assumption:
#: 5 sigma above the 0.02 N off-contact noise, far below the 4 N stroke force).
CONTACT_FORCE = 0.5
#: Tangential / steep split of the mean departure-arrival angle (assumption, 30 deg).
TANGENTIAL_ANGLE = np.radians(30.0)
#: Default DMP size for a segment (assumption: ~30-150 samples per segment at 200 Hz).
DEFAULT_N_BASES = 20


# ---------------------------------------------------------------------- the workpiece
@dataclass(frozen=True)
class SinusoidalSurface:
    """Sinusoidal workpiece of §8.5.1 (Figure 8.11): z = z0 + amplitude sin(2 pi y / wavelength).

    amplitude, wavelength, z0: m (assumptions: 0.5 mm, 20 mm, 0); y_min, y_max: the
    workpiece's extent along Y (m, assumption 0-40 mm).
    """

    amplitude: float = 0.5e-3
    wavelength: float = 20e-3
    z0: float = 0.0
    y_min: float = 0.0
    y_max: float = 40e-3

    def height(self, y) -> np.ndarray:
        """Surface height z (m) at y (m)."""
        return self.z0 + self.amplitude * np.sin(2 * np.pi * np.asarray(y, float) / self.wavelength)

    def slope(self, y) -> np.ndarray:
        """dz/dy (-) at y (m)."""
        k = 2 * np.pi / self.wavelength
        return self.amplitude * k * np.cos(k * np.asarray(y, float))


# ---------------------------------------------------------------------- demonstrators
@dataclass(frozen=True)
class Demonstrator:
    """Parameters of one person's backward loops (module docstring; all assumptions).

    name; role 'expert' | 'experienced'; k: centre height above the chord in units of B
    (-); aspect: B/A (-); spread: std of k and aspect between motions (-); duration: loop
    duration range (s); end_speed: fraction of the constant-speed blend (-).
    """

    name: str
    role: str
    k: float
    aspect: float
    spread: float = 0.03
    duration: tuple[float, float] = (0.7, 0.9)
    end_speed: float = 0.3


def default_demonstrators(n_experienced: int = 3, seed: int = 0) -> list[Demonstrator]:
    """The expert and ``n_experienced`` (>= 3) experienced participants (§8.5.1)."""
    if int(n_experienced) != n_experienced or n_experienced < 3:
        raise ValueError(f"n_experienced: expected an integer >= 3, got {n_experienced!r}")
    rng = np.random.default_rng(seed)
    people = [Demonstrator("expert", "expert", k=0.8, aspect=0.35, duration=(0.75, 0.95))]
    for i in range(int(n_experienced)):
        # the participants' loops are "almost the same" (§8.5.1): small person offsets
        people.append(Demonstrator(f"participant_{i + 1}", "experienced",
                                   k=float(0.4 + rng.uniform(-0.05, 0.05)),
                                   aspect=float(0.7 + rng.uniform(-0.05, 0.05))))
    return people


# ---------------------------------------------------------------------- records
@dataclass(frozen=True)
class TrueLoop:
    """Ground truth of one synthetic backward loop (for tests).

    start, goal: (2,) m; center (2,), semi_axes (2,) m; tilt, theta_start, theta_end: rad;
    t_start, t_end: s; departure_angle, arrival_angle: rad to the local surface;
    touchdown_speed_normal: m/s.
    """

    start: np.ndarray
    goal: np.ndarray
    center: np.ndarray
    semi_axes: np.ndarray
    tilt: float
    theta_start: float
    theta_end: float
    t_start: float
    t_end: float
    departure_angle: float
    arrival_angle: float
    touchdown_speed_normal: float


@dataclass(frozen=True)
class Demonstration:
    """One 6-DOF haptic recording of a person: t (N,) s; pose (N, 6) = x, y, z (m),
    rx, ry, rz (rad); fn (N,) normal force on the workpiece (N); loops: ground truth."""

    participant: str
    role: str
    seed: int
    sample_rate: float
    t: np.ndarray
    pose: np.ndarray
    fn: np.ndarray
    loops: tuple[TrueLoop, ...] = field(repr=False)

    @property
    def yz(self) -> np.ndarray:
        """(N, 2) tool-tip (y, z) in m."""
        return self.pose[:, 1:3]


@dataclass(frozen=True)
class BackwardDataset:
    """Seeded synthetic dataset: demonstrations of the expert and the participants."""

    demonstrations: tuple[Demonstration, ...]
    surface: SinusoidalSurface
    seed: int
    sample_rate: float


def _blend(tau: np.ndarray, end_speed: float) -> np.ndarray:
    """Minimum-jerk (Flash & Hogan) progress blended with constant speed, 0 -> 1."""
    mj = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return (1 - end_speed) * mj + end_speed * tau


def _rot(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def _loop(S, G, k, aspect):
    """Ellipse through S and G (module docstring) -> center, (A, B), tilt, theta_s, theta_e."""
    e1 = (S - G) / np.linalg.norm(S - G)
    tilt = float(np.arctan2(e1[1], e1[0]))
    e2 = np.array([-e1[1], e1[0]])
    half = np.linalg.norm(S - G) / 2
    th_s = -np.arcsin(k)
    A = half / np.cos(th_s)
    B = aspect * A
    center = (S + G) / 2 + k * B * e2
    return center, np.array([A, B]), tilt, th_s, np.pi - th_s


def _surface_angle(direction, slope):
    """Acute angle (rad) between a direction (2,) and the surface tangent (1, slope)."""
    tvec = np.array([1.0, slope]) / np.hypot(1.0, slope)
    d = direction / np.linalg.norm(direction)
    return float(np.arccos(min(1.0, abs(d @ tvec))))


def simulate_demonstration(person: Demonstrator, seed: int, *, n_cycles: int = 4,
                           surface: SinusoidalSurface | None = None,
                           sample_rate: float = 200.0) -> Demonstration:
    """One seeded record of ``n_cycles`` backward loops between strokes (module docstring).

    person: a Demonstrator; seed: RNG seed; sample_rate: Hz of the haptic log
    (assumption 200 Hz).
    """
    if int(n_cycles) != n_cycles or n_cycles < 1:
        raise ValueError(f"n_cycles: expected an integer >= 1, got {n_cycles!r}")
    if not sample_rate > 0:
        raise ValueError(f"sample_rate: expected > 0 Hz, got {sample_rate!r}")
    if person.role not in ("expert", "experienced"):
        raise ValueError(f"person.role: expected 'expert' or 'experienced', got {person.role!r}")
    surface = SinusoidalSurface() if surface is None else surface
    rng = np.random.default_rng(seed)
    dt = 1.0 / sample_rate
    v_grind, depth, f_grind = 12e-3, 20e-6, 4.0  # m/s, m, N (assumptions)
    c_impact, t_impact = 300.0, 0.03  # N/(m/s), s (assumptions)

    pieces_t, pieces_yz, pieces_contact = [], [], []
    t_now = 0.0
    loops = []
    y_a = surface.y_min + 14e-3 + rng.uniform(-1e-3, 1e-3)
    impacts = []  # (t, dF)

    def add(tt, yz, contact):
        pieces_t.append(tt)
        pieces_yz.append(yz)
        pieces_contact.append(np.full(tt.size, contact))

    for cycle in range(int(n_cycles) + 1):
        # --- stroke along the surface from y_a to y_b (+Y)
        chord = rng.uniform(10e-3, 16e-3)
        y_b = y_a + chord + rng.normal(0, 0.5e-3)
        T = (y_b - y_a) / v_grind
        n = max(int(round(T / dt)), 2)
        tau = np.arange(n) / n
        y = y_a + (y_b - y_a) * _blend(tau, person.end_speed)
        add(t_now + tau * T, np.c_[y, surface.height(y) - depth], True)
        t_now += T
        if cycle == n_cycles:
            break
        # --- backward loop from S to G
        S = np.array([y_b, float(surface.height(y_b))])
        y_g = y_b - chord
        G = np.array([y_g, float(surface.height(y_g))])
        k = float(np.clip(person.k + rng.normal(0, person.spread), 0.05, 0.95))
        aspect = float(max(person.aspect + rng.normal(0, person.spread), 0.1))
        center, axes, tilt, th_s, th_e = _loop(S, G, k, aspect)
        T = rng.uniform(*person.duration)
        n = int(round(T / dt))
        tau = np.arange(n) / n
        th = th_s + (th_e - th_s) * _blend(tau, person.end_speed)
        R = _rot(tilt)
        yz = np.c_[axes[0] * np.cos(th), axes[1] * np.sin(th)] @ R.T + center
        add(t_now + tau * T, yz, False)
        # tangents (d/dtheta) at both ends, the touchdown speed
        d_s = R @ np.array([-axes[0] * np.sin(th_s), axes[1] * np.cos(th_s)])
        d_e = R @ np.array([-axes[0] * np.sin(th_e), axes[1] * np.cos(th_e)])
        thdot_end = (th_e - th_s) * person.end_speed / T  # rad/s at tau = 1
        v_end = d_e * thdot_end
        n_s = np.array([-surface.slope(y_g), 1.0]) / np.hypot(1.0, surface.slope(y_g))
        v_n = float(max(0.0, -(v_end @ n_s)))
        impacts.append((t_now + T, c_impact * v_n))
        loops.append(TrueLoop(
            start=S, goal=G, center=center, semi_axes=axes, tilt=tilt, theta_start=th_s,
            theta_end=th_e, t_start=t_now, t_end=t_now + T,
            departure_angle=_surface_angle(d_s, float(surface.slope(y_b))),
            arrival_angle=_surface_angle(d_e, float(surface.slope(y_g))),
            touchdown_speed_normal=v_n))
        t_now += T
        y_a = y_g

    t = np.concatenate(pieces_t)
    yz = np.concatenate(pieces_yz)
    contact = np.concatenate(pieces_contact)
    N = t.size
    # device noise + physiological tremor (assumptions, module docstring)
    tremor = 20e-6 * np.sin(2 * np.pi * 9.0 * t[:, None] + rng.uniform(0, 2 * np.pi, 3))
    xyz = np.c_[np.full(N, 0.02), yz] + rng.normal(0, 30e-6, (N, 3)) + tremor
    angles = np.array([0.10, -0.20, 0.05]) + rng.normal(0, 2e-3, (N, 3))
    fn = np.where(contact, f_grind + rng.normal(0, 0.1, N), rng.normal(0, 0.02, N))
    for t_td, dF in impacts:
        m = contact & (t >= t_td)
        fn[m] += dF * np.exp(-(t[m] - t_td) / t_impact)
    return Demonstration(participant=person.name, role=person.role, seed=int(seed),
                         sample_rate=float(sample_rate), t=t, pose=np.c_[xyz, angles], fn=fn,
                         loops=tuple(loops))


def make_dataset(seed: int = 0, *, n_experienced: int = 3, n_cycles: int = 4,
                 sample_rate: float = 200.0,
                 surface: SinusoidalSurface | None = None) -> BackwardDataset:
    """The seeded synthetic dataset: one record per person (expert + n_experienced)."""
    surface = SinusoidalSurface() if surface is None else surface
    people = default_demonstrators(n_experienced, seed)
    demos = tuple(
        simulate_demonstration(p, seed=int(seed) * 1000 + i, n_cycles=n_cycles,
                               surface=surface, sample_rate=sample_rate)
        for i, p in enumerate(people))
    return BackwardDataset(demonstrations=demos, surface=surface, seed=int(seed),
                           sample_rate=float(sample_rate))


# ---------------------------------------------------------------------- segmentation
def find_backward_motions(t, fn, *, contact_force: float = CONTACT_FORCE,
                          min_duration: float = 0.2) -> list[tuple[int, int]]:
    """(first, last) sample indices (inclusive) of each backward motion in a record.

    A motion is a run of samples with Fn < contact_force (N) bounded by contact on both
    sides, extended by the last/first contact sample; runs shorter than min_duration (s)
    are noise.  t (N,) s, fn (N,) N.
    """
    t = np.asarray(t, float)
    fn = np.asarray(fn, float)
    if t.ndim != 1 or fn.shape != t.shape:
        raise ValueError(f"t, fn: expected two (N,) arrays of equal length, got {t.shape}, {fn.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(fn))):
        raise ValueError("t, fn: contain NaN or infinite values")
    off = fn < contact_force
    edges = np.diff(off.astype(int))
    starts = np.flatnonzero(edges == 1) + 1  # first off sample
    ends = np.flatnonzero(edges == -1)  # last off sample
    out = []
    for s in starts:
        later = ends[ends >= s]
        if later.size == 0:
            break  # runs into the end of the record
        e = int(later[0])
        if s == 0 or e == t.size - 1:
            continue
        i0, i1 = int(s) - 1, e + 1
        if t[i1] - t[i0] >= min_duration:
            out.append((i0, i1))
    return out


@dataclass(frozen=True)
class MotionSegment:
    """One segment of a backward motion: kind APPROACH or CURVE; order along the motion;
    i0, i1: inclusive sample indices into the motion; t (n,) s from the record; yz (n, 2)
    smoothed path (m); start, goal (2,) m; vector = goal - start (m)."""

    kind: str
    order: int
    i0: int
    i1: int
    t: np.ndarray = field(repr=False)
    yz: np.ndarray = field(repr=False)

    @property
    def start(self) -> np.ndarray:
        return self.yz[0]

    @property
    def goal(self) -> np.ndarray:
        return self.yz[-1]

    @property
    def vector(self) -> np.ndarray:
        return self.yz[-1] - self.yz[0]

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


@dataclass(frozen=True)
class SegmentedMotion:
    """A backward motion, its ellipse fit and segments (module docstring).

    t (n,) s; yz_raw, yz_smooth (n, 2) m; ellipse: EllipseFit; theta (n,) smoothed
    parametric angles (rad); departure_angle, arrival_angle: rad; style: 'tangential' or
    'steep'; segments: tuple of MotionSegment; participant/role/motion_index: labels.
    """

    t: np.ndarray = field(repr=False)
    yz_raw: np.ndarray = field(repr=False)
    yz_smooth: np.ndarray = field(repr=False)
    ellipse: EllipseFit = field(repr=False)
    theta: np.ndarray = field(repr=False)
    departure_angle: float
    arrival_angle: float
    style: str
    segments: tuple[MotionSegment, ...]
    participant: str = ""
    role: str = ""
    motion_index: int = 0
    record_span: tuple[int, int] = (0, 0)

    @property
    def start(self) -> np.ndarray:
        return self.yz_smooth[0]

    @property
    def goal(self) -> np.ndarray:
        return self.yz_smooth[-1]

    @property
    def vector(self) -> np.ndarray:
        """Start-to-goal vector of the whole motion (m)."""
        return self.goal - self.start

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(s.kind for s in self.segments)


def _smooth_angles(t, theta):
    """Smoothing spline (GCV) of the unwrapped angle, forced monotone along the motion."""
    th = np.unwrap(theta)
    sign = 1.0 if th[-1] >= th[0] else -1.0
    if th.size >= 5:
        th = make_smoothing_spline(t - t[0], th)(t - t[0])
    return sign * np.maximum.accumulate(sign * th)


def segment_backward_motion(t, yz, *, surface: SinusoidalSurface | None = None,
                            tangential_angle: float = TANGENTIAL_ANGLE,
                            participant: str = "", role: str = "",
                            motion_index: int = 0) -> SegmentedMotion:
    """Fit the ellipse and segment one backward motion (module docstring, steps 2-4).

    t: (n,) s, strictly increasing; yz: (n, 2) tool-tip path in m from the stroke's end
    S to the new start G; surface: the known workpiece (else the chord S-G is used as
    the surface tangent); tangential_angle: rad.
    """
    t = np.asarray(t, float)
    yz = np.asarray(yz, float)
    if t.ndim != 1 or yz.shape != (t.size, 2):
        raise ValueError(f"t, yz: expected (n,) and (n, 2), got {t.shape}, {yz.shape}")
    if t.size < 3 * MIN_SEGMENT_SAMPLES:
        raise ValueError(f"t: a backward motion needs >= {3 * MIN_SEGMENT_SAMPLES} samples, got {t.size}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t: expected strictly increasing times (s)")
    if not 0 < tangential_angle < np.pi / 2:
        raise ValueError(f"tangential_angle: expected in (0, pi/2) rad, got {tangential_angle!r}")
    fit = fit_ellipse(yz)
    theta = _smooth_angles(t, fit.angles(yz))
    path = fit.points(theta)
    sign = 1.0 if theta[-1] >= theta[0] else -1.0
    tan = fit.tangents(theta[[0, -1]]) * sign
    S, G = path[0], path[-1]
    if surface is not None:
        sl = (float(surface.slope(S[0])), float(surface.slope(G[0])))
    else:
        c = (G - S)
        sl = (c[1] / c[0],) * 2 if abs(c[0]) > 0 else (np.inf, np.inf)
    dep = _surface_angle(tan[0], sl[0])
    arr = _surface_angle(tan[1], sl[1])
    style = "tangential" if 0.5 * (dep + arr) < tangential_angle else "steep"

    d = np.sign(G[0] - S[0]) or -1.0
    y = path[:, 0]
    n = y.size
    reached_goal = np.flatnonzero((y - G[0]) * d >= 0)
    b2 = int(reached_goal[0]) if reached_goal.size else n - 1
    bounds = [0, b2, n - 1]
    kinds = [APPROACH, CURVE]
    if style == "tangential":
        fwd = int(np.argmin((y - S[0]) * d))
        back = np.flatnonzero(((y - S[0]) * d >= 0) & (np.arange(n) > fwd))
        b1 = int(back[0]) if back.size else 0
        bounds = [0, b1, b2, n - 1]
        kinds = [CURVE, APPROACH, CURVE]
    # merge a segment that is too short into its neighbour (the next one; the last one
    # into the previous), the neighbour keeping its kind
    while len(kinds) > 1:
        sizes = np.diff(bounds) + 1
        i = int(np.argmin(sizes))
        if sizes[i] >= MIN_SEGMENT_SAMPLES:
            break
        del bounds[i + 1 if i + 1 < len(kinds) else i]
        del kinds[i]
    segments = tuple(
        MotionSegment(kind=k, order=o, i0=a, i1=b, t=t[a:b + 1].copy(), yz=path[a:b + 1].copy())
        for o, (k, a, b) in enumerate(zip(kinds, bounds[:-1], bounds[1:])))
    return SegmentedMotion(t=t, yz_raw=yz, yz_smooth=path, ellipse=fit, theta=theta,
                           departure_angle=dep, arrival_angle=arr, style=style,
                           segments=segments, participant=participant, role=role,
                           motion_index=int(motion_index))


def segment_demonstration(demo: Demonstration, *, surface: SinusoidalSurface | None = None,
                          tangential_angle: float = TANGENTIAL_ANGLE) -> list[SegmentedMotion]:
    """Find, fit and segment every backward motion of a recording."""
    out = []
    for m, (i0, i1) in enumerate(find_backward_motions(demo.t, demo.fn)):
        sm = segment_backward_motion(
            demo.t[i0:i1 + 1], demo.yz[i0:i1 + 1], surface=surface,
            tangential_angle=tangential_angle, participant=demo.participant, role=demo.role,
            motion_index=m)
        out.append(_with_span(sm, (i0, i1)))
    return out


def _with_span(sm: SegmentedMotion, span) -> SegmentedMotion:
    from dataclasses import replace

    return replace(sm, record_span=(int(span[0]), int(span[1])))


# ---------------------------------------------------------------------- learning
@dataclass(frozen=True)
class LearnedSegment:
    """A segment and its 2-D DMP (eq. 7.5-7.8); mse: mean squared reproduction error of
    the DMP rollout against the smoothed segment (m^2)."""

    segment: MotionSegment
    dmp: DMP
    mse: float

    @property
    def vector(self) -> np.ndarray:
        return self.segment.vector


@dataclass(frozen=True)
class LearnedMotion:
    """A segmented motion with one learned DMP per segment (in order)."""

    motion: SegmentedMotion
    segments: tuple[LearnedSegment, ...]

    @property
    def vector(self) -> np.ndarray:
        return self.motion.vector


def learn_motion(motion: SegmentedMotion, *, n_bases: int = DEFAULT_N_BASES,
                 alpha: float = 25.0) -> LearnedMotion:
    """Learn each segment of a motion as a 2-D DMP (models.dmp.DMP; tau = duration)."""
    learned = []
    for seg in motion.segments:
        dmp = DMP(2, n_bases=n_bases, alpha=alpha).fit(seg.t - seg.t[0], seg.yz)
        _, Y, _, _ = dmp.rollout()
        mse = float(np.mean((Y[: seg.yz.shape[0]] - seg.yz[: Y.shape[0]]) ** 2))
        learned.append(LearnedSegment(segment=seg, dmp=dmp, mse=mse))
    return LearnedMotion(motion=motion, segments=tuple(learned))
