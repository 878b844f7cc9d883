"""Drake system decomposing the sensor wrench into the tool forces (thesis eq. 6.1-6.4).

``ForceEstimator(model, time_step=1e-3)``
    input  ``wrench`` (6: Fx, Fy, Fz, Tx, Ty, Tz in the sensor frame; N, N·m)
    output ``forces`` (2: Fn, Ft; N), state output

This is controller software: it runs the same on the simulated sensor and on the RDT
driver's wrench. It samples its input every ``time_step`` and latches the result (one
sample of delay, which also keeps it out of any algebraic loop).
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from models import ft_sensor as ft


class ForceEstimator(LeafSystem):
    """Fn, Ft from the wrench by eq. 6.2 (correct-sign eccentricity term) and eq. 6.4."""

    def __init__(self, model: ft.FtSensorModel, time_step: float = 1e-3):
        super().__init__()
        if not isinstance(model, ft.FtSensorModel):
            raise ValueError(f"model must be an FtSensorModel, got {type(model).__name__}")
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be > 0 s, got {time_step!r}")
        self._model = model
        # Precomputed constants: Ft = (Tz - dx*Fy + dy*Fx) / r  (eq. 6.2, correct sign)
        self._dx = model.eccentricity_x
        self._dy = model.eccentricity_y
        self._inv_r = 1.0 / model.tool_radius
        self._u = self.DeclareVectorInputPort("wrench", 6)
        self._x = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(float(time_step), 0.0, self._update)
        self.DeclareStateOutputPort("forces", self._x)

    def _update(self, context, discrete_state):
        fx, fy, _, _, _, tz = self._u.Eval(context).tolist()  # floats: cheaper than numpy scalars
        ft_ = (tz - self._dx * fy + self._dy * fx) * self._inv_r
        rad = fx * fx + fy * fy - ft_ * ft_
        fn = rad ** 0.5 if rad > 0.0 else 0.0  # eq. 6.4, radicand clamped at 0 (noise)
        discrete_state.get_mutable_vector(0).SetFromVector(np.array([fn, ft_]))
