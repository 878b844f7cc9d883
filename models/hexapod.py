"""PI H-824 hexapod (Stewart platform) that carries the F/T sensor and spindle (thesis §3.2).

Pose convention (field notes §3, PI's GCS): ``pose = (x, y, z, u, v, w)``; x, y, z (m) are
the displacement of the pivot point from its neutral position along space-fixed axes;
u, v, w (rad) rotate the platform about the pivot point, applied U (about X) then V
(about Y) then W (about Z), all about space-fixed axes, so ``R = Rz(w)·Ry(v)·Rx(u)``.
assumption: the hexapod's X, Y, Z axes coincide with the cell frame W of models/README.md
(the thesis feeds along Y).

Inverse kinematics (standard 6-6 Stewart platform): leg i joins base joint b_i to
platform joint p_i; ``L_i = | h·e_z + t + R·(p_i - c) + c - b_i |`` with h the neutral
height between the joint planes, t = (x, y, z) and c the pivot point in the platform
frame. Joints lie on circles, in pairs ±α around 0°, 120°, 240° (base) and 60°, 180°,
300° (platform).

Geometry numbers are assumptions of H-824 size (PI's drawings show a ~0.3 m base and a
~0.2 m platform, not measured): base joint radius 120 mm, platform joint radius 80 mm,
pair half-angles 12°, joint planes 160 mm apart at the neutral pose (legs 175.7 mm).
The leg stroke (±13 mm about neutral) covers every single-axis travel extreme of PI's
datasheet (±22.5 mm X/Y, ±12.5 mm Z, ±7.5° U/V, ±12.5° W, assumption) with ~1.5 mm to
spare; combined extremes may exceed it and are refused, as on the real C-887.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

AXES = ("X", "Y", "Z", "U", "V", "W")


@dataclass(frozen=True)
class HexapodModel:
    """H-824 geometry, limits and speed (SI units; angles in rad).

    Attributes:
        base_radius, platform_radius: m, joint circle radii. assumption (see module doc).
        base_half_angle, platform_half_angle: rad, half the angular spacing of a joint
            pair. assumption: 12°.
        neutral_height: m, distance between the joint planes at the neutral pose.
            assumption: 0.16 m.
        pivot: m, pivot point in the platform frame (origin = platform joint-plane
            centre). assumption: (0, 0, 0); PI's default pivot is at the platform centre.
        travel: (x, y, z, u, v, w) symmetric travel limits, m and rad. assumption: PI's
            H-824 datasheet: ±22.5 mm, ±22.5 mm, ±12.5 mm, ±7.5°, ±7.5°, ±12.5°.
        leg_min, leg_max: m, leg length limits. assumption: neutral 175.7 mm ± 13 mm.
        max_velocity: m/s, translational speed of the pivot. thesis §3.2 / §6.2:
            "the hexapod can only move with 1 mm/s".
        max_angular_velocity: rad/s, rotational speed. assumption: 10 mrad/s, slow like
            the translation.
    """

    base_radius: float = 0.120
    platform_radius: float = 0.080
    base_half_angle: float = np.radians(12.0)
    platform_half_angle: float = np.radians(12.0)
    neutral_height: float = 0.160
    pivot: tuple = (0.0, 0.0, 0.0)
    travel: tuple = (22.5e-3, 22.5e-3, 12.5e-3, np.radians(7.5), np.radians(7.5), np.radians(12.5))
    leg_min: float = 0.1627
    leg_max: float = 0.1887
    max_velocity: float = 1e-3
    max_angular_velocity: float = 0.01

    def __post_init__(self):
        for name in ("base_radius", "platform_radius", "neutral_height", "leg_min",
                     "leg_max", "max_velocity", "max_angular_velocity"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"HexapodModel.{name} must be a finite number > 0, got {v!r}")
        for name in ("base_half_angle", "platform_half_angle"):
            v = getattr(self, name)
            if not (0 < v < np.pi / 3):
                raise ValueError(f"HexapodModel.{name} must be in (0, 60°) rad, got {v!r}")
        travel = np.asarray(self.travel, dtype=float)
        if travel.shape != (6,) or np.any(~np.isfinite(travel)) or np.any(travel <= 0):
            raise ValueError(f"HexapodModel.travel must be 6 positive limits (x, y, z, u, v, w), got {self.travel!r}")
        object.__setattr__(self, "travel", tuple(float(t) for t in travel))
        pivot = np.asarray(self.pivot, dtype=float)
        if pivot.shape != (3,) or np.any(~np.isfinite(pivot)):
            raise ValueError(f"HexapodModel.pivot must be 3 finite numbers (m), got {self.pivot!r}")
        object.__setattr__(self, "pivot", tuple(float(p) for p in pivot))
        if not self.leg_min < self.leg_max:
            raise ValueError(f"HexapodModel.leg_min ({self.leg_min}) must be < leg_max ({self.leg_max})")
        l0 = neutral_leg_length(self)
        if not self.leg_min < l0 < self.leg_max:
            raise ValueError(f"HexapodModel neutral leg length {l0:.4f} m is outside [leg_min, leg_max] = "
                             f"[{self.leg_min}, {self.leg_max}] m")


def base_joints(model: HexapodModel) -> np.ndarray:
    """(6, 3) base joint positions (m) in the base frame (origin at the base circle centre)."""
    a = model.base_half_angle
    ang = np.radians([0, 0, 120, 120, 240, 240]) + np.array([-a, a, -a, a, -a, a])
    return np.column_stack([model.base_radius * np.cos(ang), model.base_radius * np.sin(ang), np.zeros(6)])


def platform_joints(model: HexapodModel) -> np.ndarray:
    """(6, 3) platform joint positions (m) in the platform frame; joint i pairs with base i."""
    a = model.platform_half_angle
    ang = np.radians([-60, 60, 60, 180, 180, 300]) + np.array([a, -a, a, -a, a, -a])
    return np.column_stack([model.platform_radius * np.cos(ang), model.platform_radius * np.sin(ang), np.zeros(6)])


def rotation(u: float, v: float, w: float) -> np.ndarray:
    """R = Rz(w)·Ry(v)·Rx(u): U, then V, then W about space-fixed axes."""
    cu, su, cv, sv, cw, sw = np.cos(u), np.sin(u), np.cos(v), np.sin(v), np.cos(w), np.sin(w)
    return np.array([
        [cw * cv, cw * sv * su - sw * cu, cw * sv * cu + sw * su],
        [sw * cv, sw * sv * su + cw * cu, sw * sv * cu - cw * su],
        [-sv, cv * su, cv * cu],
    ])


def _as_pose(pose) -> np.ndarray:
    q = np.asarray(pose, dtype=float)
    if q.shape != (6,) or np.any(~np.isfinite(q)):
        raise ValueError(f"pose must be 6 finite numbers (x, y, z in m; u, v, w in rad), got {pose!r}")
    return q


def leg_vectors(model: HexapodModel, pose) -> np.ndarray:
    """(6, 3) vectors from each base joint to its platform joint (m)."""
    q = _as_pose(pose)
    c = np.asarray(model.pivot)
    t = q[:3] + np.array([0.0, 0.0, model.neutral_height])
    p_world = t + c + (platform_joints(model) - c) @ rotation(*q[3:]).T
    return p_world - base_joints(model)


def leg_lengths_unchecked(model: HexapodModel, pose) -> np.ndarray:
    """Six leg lengths (m) by inverse kinematics, without limit checks."""
    return np.linalg.norm(leg_vectors(model, pose), axis=1)


def make_inverse_kinematics(model: HexapodModel):
    """A fast ``legs(pose) -> (6,) array`` for repeated use (the joints are precomputed;
    no validation). Same result as :func:`leg_lengths_unchecked`."""
    c = np.asarray(model.pivot)
    p_rel = platform_joints(model) - c
    offset = c + np.array([0.0, 0.0, model.neutral_height]) - base_joints(model)  # (6, 3)
    cos, sin, sqrt = np.cos, np.sin, np.sqrt

    def legs(pose) -> np.ndarray:
        x, y, z, u, v, w = pose
        cu, su, cv, sv, cw, sw = cos(u), sin(u), cos(v), sin(v), cos(w), sin(w)
        rt = np.array([  # R transposed, R = Rz(w) Ry(v) Rx(u)
            [cw * cv, sw * cv, -sv],
            [cw * sv * su - sw * cu, sw * sv * su + cw * cu, cv * su],
            [cw * sv * cu + sw * su, sw * sv * cu - cw * su, cv * cu],
        ])
        vec = p_rel @ rt + offset
        vec[:, 0] += x
        vec[:, 1] += y
        vec[:, 2] += z
        return sqrt((vec * vec).sum(axis=1))

    return legs


def ik_constants(model: HexapodModel) -> tuple[np.ndarray, np.ndarray]:
    """(p_rel, offset), both (6, 3), of :func:`make_inverse_kinematics`, for :func:`ik_into`."""
    c = np.asarray(model.pivot)
    p_rel = platform_joints(model) - c
    offset = c + np.array([0.0, 0.0, model.neutral_height]) - base_joints(model)
    return np.ascontiguousarray(p_rel), np.ascontiguousarray(offset)


def _ik_into(p_rel, offset, pose, out):
    """Leg lengths of ``pose`` into ``out`` (6,), loop form of :func:`make_inverse_kinematics`
    (compiled by numba when available)."""
    x, y, z, u, v, w = pose[0], pose[1], pose[2], pose[3], pose[4], pose[5]
    cu, su, cv, sv = math.cos(u), math.sin(u), math.cos(v), math.sin(v)
    cw, sw = math.cos(w), math.sin(w)
    # R transposed, R = Rz(w) Ry(v) Rx(u)
    r00, r01, r02 = cw * cv, sw * cv, -sv
    r10, r11, r12 = cw * sv * su - sw * cu, sw * sv * su + cw * cu, cv * su
    r20, r21, r22 = cw * sv * cu + sw * su, sw * sv * cu - cw * su, cv * cu
    for i in range(6):
        a, b, c = p_rel[i, 0], p_rel[i, 1], p_rel[i, 2]
        e0 = a * r00 + b * r10 + c * r20 + offset[i, 0] + x
        e1 = a * r01 + b * r11 + c * r21 + offset[i, 1] + y
        e2 = a * r02 + b * r12 + c * r22 + offset[i, 2] + z
        out[i] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)


try:
    from numba import njit as _njit

    ik_into = _njit(cache=True, nogil=True)(_ik_into)
except ImportError:  # pragma: no cover - numba is a dependency
    ik_into = _ik_into


def neutral_leg_length(model: HexapodModel) -> float:
    """Leg length at the neutral pose (all six are equal by symmetry), m."""
    return float(leg_lengths_unchecked(model, np.zeros(6))[0])


def check_pose(model: HexapodModel, pose) -> np.ndarray:
    """Validate a pose against axis travel and leg limits; return the leg lengths (m).

    Raises:
        ValueError naming the first axis outside its travel, or the first leg outside
        [leg_min, leg_max], with the value and the limit.
    """
    q = _as_pose(pose)
    travel = np.asarray(model.travel)
    for i, axis in enumerate(AXES):
        if abs(q[i]) > travel[i]:
            unit = "m" if i < 3 else "rad"
            raise ValueError(f"pose axis {axis} = {q[i]:.6g} {unit} is outside its travel "
                             f"±{travel[i]:.6g} {unit}")
    legs = leg_lengths_unchecked(model, q)
    for i, length in enumerate(legs):
        if not model.leg_min <= length <= model.leg_max:
            raise ValueError(f"leg {i + 1} length {length:.6f} m is outside its limits "
                             f"[{model.leg_min:.6f}, {model.leg_max:.6f}] m for pose {np.round(q, 6).tolist()}")
    return legs


def leg_lengths(model: HexapodModel, pose) -> np.ndarray:
    """Six leg lengths (m) of a reachable pose; raises ValueError for unreachable ones."""
    return check_pose(model, pose)


def is_reachable(model: HexapodModel, pose) -> tuple[bool, str]:
    """(True, "") for a reachable pose, else (False, the reason)."""
    try:
        check_pose(model, pose)
    except ValueError as e:
        return False, str(e)
    return True, ""


def step_toward(model: HexapodModel, current, target, dt: float) -> np.ndarray:
    """Pose after ``dt`` s of a straight-line move from ``current`` to ``target``.

    Like the C-887's vector move, all axes arrive together: the step is scaled so that
    the pivot's speed stays <= max_velocity and the rotation rate <= max_angular_velocity.
    Returns ``target`` exactly once it is within one step.
    """
    cur = _as_pose(current)
    tgt = _as_pose(target)
    d = tgt - cur
    dist_t = float(np.linalg.norm(d[:3]))
    dist_r = float(np.linalg.norm(d[3:]))
    frac = 1.0
    if dist_t > 0:
        frac = min(frac, model.max_velocity * dt / dist_t)
    if dist_r > 0:
        frac = min(frac, model.max_angular_velocity * dt / dist_r)
    if frac >= 1.0:
        return tgt.copy()
    return cur + frac * d
