"""Drake system of the automatic-deburring supervisor (thesis §9, Figure 9.6; §10.1).

``Supervisor(plan, time_step=1e-3, initial_pose=None, period=None)``: ONE LeafSystem whose
abstract state is the record of ``models.supervisor_logic.SupervisorLogic`` (state name,
touches, target line, layers, events, reason), updated by a periodic unrestricted update
every ``period`` s (default ``time_step``). It talks to the cell only through the cell's
exported ports, so it drives a hardware build unchanged.

inputs   ``pose_measured`` (6, hexapod.pose_measured)   ``hexapod_status`` (1)
         ``ft_status`` (1)   ``forces`` (2: Fn, Ft N from ForceEstimator, eq. 6.1-6.4)
         ``spindle_speed`` (1, rad/s)   ``load_percent`` (1, %)   ``piezo_position`` (1, m)
outputs  ``pose_command`` (6) -> hexapod.pose_command
         ``piezo_command_voltage`` (1, V; 0-10 V = 0-1 mm) -> piezo.command_voltage
         ``spindle_speed_command`` (1, rad/s) -> spindle.speed_command
         ``state`` (1: code of ``models.supervisor_logic.STATES``), for logging
         ``force_limit`` (1, N): the excessive-force limit of the last cutting tick
         (at the depth of cut the tool meets), for logging
All outputs are state output ports (no Python output callbacks).
"""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from models.supervisor_logic import CODE, VOLTS_PER_METRE, Memory, ProcessPlan, SupervisorLogic


class Supervisor(LeafSystem):
    """The state machine of models/supervisor_logic.py as one Drake system."""

    def __init__(self, plan: ProcessPlan, time_step: float = 1e-3, initial_pose=None,
                 period: float | None = None):
        super().__init__()
        if not isinstance(plan, ProcessPlan):
            raise ValueError(f"plan must be a ProcessPlan, got {type(plan).__name__}")
        self._period = float(period if period is not None else time_step)
        if not (np.isfinite(self._period) and self._period > 0):
            raise ValueError(f"period must be > 0 s, got {period!r}")
        self.logic = SupervisorLogic(plan, self._period)
        q0 = np.zeros(6) if initial_pose is None else np.asarray(initial_pose, float)
        m0 = self.logic.initial(q0)
        self._in = [self.DeclareVectorInputPort(n, k) for n, k in (
            ("pose_measured", 6), ("hexapod_status", 1), ("ft_status", 1), ("forces", 2),
            ("spindle_speed", 1), ("load_percent", 1), ("piezo_position", 1))]
        self._mem = self.DeclareAbstractState(AbstractValue.Make(m0))
        self._cmd = self.DeclareDiscreteState(BasicVector(q0))
        self._volt = self.DeclareDiscreteState(1)
        self._speed = self.DeclareDiscreteState(1)
        self._code = self.DeclareDiscreteState(BasicVector([float(CODE[m0.state])]))
        self._limit = self.DeclareDiscreteState(1)  # N, for logging (Memory.limit_now)
        # collision window: the last n normal forces and the ring index
        self._n = self.logic.rule.n
        self._ring = self.DeclareDiscreteState(self._n + 1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)
        self.DeclareStateOutputPort("pose_command", self._cmd)
        self.DeclareStateOutputPort("piezo_command_voltage", self._volt)
        self.DeclareStateOutputPort("spindle_speed_command", self._speed)
        self.DeclareStateOutputPort("state", self._code)
        self.DeclareStateOutputPort("force_limit", self._limit)

    def _update(self, context, state):
        ins = self._in
        pose = ins[0].Eval(context)
        forces = ins[3].Eval(context)
        m = context.get_abstract_state(0).get_value()
        ring = state.get_mutable_discrete_state(self._ring).get_mutable_value()
        k = int(ring[self._n])
        f_old = ring[k]
        fn = forces[0]
        ring[k] = fn
        ring[self._n] = (k + 1) % self._n
        new = self.logic.step(m, context.get_time(), pose, ins[1].Eval(context)[0],
                              ins[2].Eval(context)[0], forces, ins[4].Eval(context)[0],
                              ins[5].Eval(context)[0], ins[6].Eval(context)[0], f_old)
        if new is m:
            return
        state.get_mutable_abstract_state(0).set_value(new)
        if new.out != m.out:
            state.get_mutable_discrete_state(0).set_value(np.array(new.out))
        if new.piezo != m.piezo:
            state.get_mutable_discrete_state(1).set_value([new.piezo * VOLTS_PER_METRE])
        if new.spindle != m.spindle:
            state.get_mutable_discrete_state(2).set_value([new.spindle])
        if new.state != m.state:
            state.get_mutable_discrete_state(3).set_value([float(CODE[new.state])])
        if new.limit_now != m.limit_now:
            state.get_mutable_discrete_state(self._limit).set_value([new.limit_now])

    def memory(self, root_context) -> Memory:
        """The supervisor's record in the root ``root_context`` of a diagram holding it."""
        return self.GetMyContextFromRoot(root_context).get_abstract_state(0).get_value()

    def memory_in(self, context) -> Memory:
        """The record in this system's own context."""
        return context.get_abstract_state(0).get_value()
