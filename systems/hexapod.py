"""Drake system of the H-824 hexapod with its C-887 trajectory generator (thesis §3.2).

``Hexapod(model, time_step=1e-3, initial_pose=None)``
    input  ``pose_command`` (6: x, y, z in m; u, v, w in rad; see models/hexapod.py)
    output ``pose_measured`` (6), state: the pose, moving towards the last accepted
           command on a straight line at <= max_velocity / max_angular_velocity
    output ``leg_lengths`` (6, m), state: inverse kinematics of ``pose_measured``
    output ``status`` (1), state: 0 on target, 1 moving, 2 the current command was
           refused as unreachable (the platform keeps going to / holding the last
           reachable target; a warning with the reason is logged once per command)

A command is validated (travel and leg limits) only when it changes, so a held command
costs a comparison per tick; the leg lengths are recomputed only while moving.
"""
from __future__ import annotations

import logging

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from models import hexapod as hx

STATUS_ON_TARGET = 0
STATUS_MOVING = 1
STATUS_REFUSED = 2

_log = logging.getLogger(__name__)


class Hexapod(LeafSystem):
    """Velocity-limited Stewart platform (see module docstring for ports)."""

    def __init__(self, model: hx.HexapodModel, time_step: float = 1e-3, initial_pose=None):
        super().__init__()
        if not isinstance(model, hx.HexapodModel):
            raise ValueError(f"model must be a HexapodModel, got {type(model).__name__}")
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be > 0 s, got {time_step!r}")
        q0 = np.zeros(6) if initial_pose is None else np.asarray(initial_pose, dtype=float)
        try:
            legs0 = hx.check_pose(model, q0)
        except ValueError as e:
            raise ValueError(f"initial_pose is unreachable: {e}") from None
        self._model = model
        self._dt = float(time_step)
        self._ik = hx.make_inverse_kinematics(model)
        self._vmax_dt = model.max_velocity * self._dt
        self._wmax_dt = model.max_angular_velocity * self._dt
        self._u = self.DeclareVectorInputPort("pose_command", 6)
        self._pose = self.DeclareDiscreteState(BasicVector(q0))
        self._legs = self.DeclareDiscreteState(BasicVector(legs0))
        self._status = self.DeclareDiscreteState(1)
        # internal: [accepted target (6), last command seen (6), copy of status (1)]; the
        # copy saves reading the status group every tick
        self._memory = self.DeclareDiscreteState(BasicVector(np.concatenate([q0, q0, [0.0]])))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)
        self.DeclareStateOutputPort("pose_measured", self._pose)
        self.DeclareStateOutputPort("leg_lengths", self._legs)
        self.DeclareStateOutputPort("status", self._status)

    def _update(self, context, discrete_state):
        cmd = self._u.Eval(context)
        memory = context.get_discrete_state(self._memory).get_value()
        status = memory[12]
        target = memory[:6]
        changed = not np.array_equal(cmd, memory[6:12])
        if not changed and status == STATUS_ON_TARGET:
            return  # holding: nothing to update (the discrete state is pre-filled)
        if changed:  # validate only a changed command
            refused = False
            try:
                hx.check_pose(self._model, cmd)
                target = np.array(cmd)
            except ValueError as e:
                refused = True
                _log.warning("hexapod command refused: %s", e)
        else:
            refused = status == STATUS_REFUSED
        pose = context.get_discrete_state(self._pose).get_value()
        d = target - pose
        if not d.any():
            new_status = STATUS_REFUSED if refused else STATUS_ON_TARGET
        else:
            # hx.step_toward, inlined on floats (this runs every tick of a feed move)
            dx, dy, dz, du, dv, dw = d.tolist()
            dist_t = (dx * dx + dy * dy + dz * dz) ** 0.5
            dist_r = (du * du + dv * dv + dw * dw) ** 0.5
            frac = 1.0
            if dist_t > 0.0:
                frac = min(frac, self._vmax_dt / dist_t)
            if dist_r > 0.0:
                frac = min(frac, self._wmax_dt / dist_r)
            arrived = frac >= 1.0
            new_pose = np.array(target) if arrived else pose + frac * d
            discrete_state.get_mutable_vector(self._pose).SetFromVector(new_pose)
            discrete_state.get_mutable_vector(self._legs).SetFromVector(self._ik(new_pose))
            new_status = STATUS_REFUSED if refused else (STATUS_ON_TARGET if arrived else STATUS_MOVING)
        if changed or new_status != status:
            discrete_state.get_mutable_vector(self._memory).SetFromVector(
                np.concatenate([target, cmd, [float(new_status)]]))
        if new_status != status:
            discrete_state.get_mutable_vector(self._status).SetAtIndex(0, float(new_status))
