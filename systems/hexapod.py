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
        self._u = self.DeclareVectorInputPort("pose_command", 6)
        self._pose = self.DeclareDiscreteState(BasicVector(q0))
        self._legs = self.DeclareDiscreteState(BasicVector(legs0))
        self._status = self.DeclareDiscreteState(1)
        # internal: [accepted target (6), last command seen (6)]
        self._memory = self.DeclareDiscreteState(BasicVector(np.concatenate([q0, q0])))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)
        self.DeclareStateOutputPort("pose_measured", self._pose)
        self.DeclareStateOutputPort("leg_lengths", self._legs)
        self.DeclareStateOutputPort("status", self._status)

    def _update(self, context, discrete_state):
        cmd = self._u.Eval(context)
        memory = context.get_discrete_state(self._memory).get_value()
        status = context.get_discrete_state(self._status).GetAtIndex(0)
        target = memory[:6]
        changed = not np.array_equal(cmd, memory[6:])
        if changed:
            refused = False
            try:
                hx.check_pose(self._model, cmd)
                target = np.array(cmd)
            except ValueError as e:
                refused = True
                _log.warning("hexapod command refused: %s", e)
            discrete_state.get_mutable_vector(self._memory).SetFromVector(np.concatenate([target, cmd]))
        else:
            refused = status == STATUS_REFUSED
        pose = context.get_discrete_state(self._pose).get_value()
        if np.array_equal(pose, target):
            new_status = STATUS_REFUSED if refused else STATUS_ON_TARGET
        else:
            new_pose = hx.step_toward(self._model, pose, target, self._dt)
            discrete_state.get_mutable_vector(self._pose).SetFromVector(new_pose)
            discrete_state.get_mutable_vector(self._legs).SetFromVector(
                hx.leg_lengths_unchecked(self._model, new_pose))
            arrived = np.array_equal(new_pose, target)
            new_status = STATUS_REFUSED if refused else (STATUS_ON_TARGET if arrived else STATUS_MOVING)
        if new_status != status:
            discrete_state.get_mutable_vector(self._status).SetAtIndex(0, float(new_status))
