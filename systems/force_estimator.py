"""Drake system decomposing the sensor wrench into the tool forces (thesis eq. 6.1-6.4).

``ForceEstimator(model, time_step=1e-3)``
    input  ``wrench`` (6: Fx, Fy, Fz, Tx, Ty, Tz in the sensor frame; N, N·m)
    output ``forces`` (2: Fn, Ft; N), state output

This is controller software: it runs the same on the simulated sensor and on the RDT
driver's wrench. It samples its input every ``time_step`` and latches the result (one
sample of delay, which also keeps it out of any algebraic loop).

``ForceEstimator`` is one C++ ``SymbolicVectorSystem`` (discrete, state = (Fn, Ft)) inside
a Diagram that keeps the port names (~3 µs per step instead of ~7 µs for a Python
update); :class:`PythonForceEstimator` is the Python reference (same ports, same samples
up to rounding).
"""
from __future__ import annotations

import numpy as np
from pydrake.symbolic import Variable, max as _smax, sqrt
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import SymbolicVectorSystem

from models import ft_sensor as ft


def _check(model, time_step):
    if not isinstance(model, ft.FtSensorModel):
        raise ValueError(f"model must be an FtSensorModel, got {type(model).__name__}")
    if not (np.isfinite(time_step) and time_step > 0):
        raise ValueError(f"time_step must be > 0 s, got {time_step!r}")


class ForceEstimator(Diagram):
    """Fn, Ft from the wrench by eq. 6.2 (correct-sign eccentricity term) and eq. 6.4; C++."""

    def __init__(self, model: ft.FtSensorModel, time_step: float = 1e-3):
        super().__init__()
        _check(model, time_step)
        self._model = model
        w = [Variable(n) for n in ("fx", "fy", "fz", "tx", "ty", "tz")]
        x = [Variable("fn"), Variable("ft")]
        fx, fy, tz = w[0], w[1], w[5]
        ft_ = (tz - model.eccentricity_x * fy + model.eccentricity_y * fx) * (1.0 / model.tool_radius)
        fn = sqrt(_smax(fx * fx + fy * fy - ft_ * ft_, 0.0))  # eq. 6.4, radicand clamped at 0
        b = DiagramBuilder()
        est = b.AddNamedSystem("decomposition", SymbolicVectorSystem(
            state=x, input=w, dynamics=[fn, ft_], output=x, time_period=float(time_step)))
        b.ExportInput(est.get_input_port(0), "wrench")
        b.ExportOutput(est.get_output_port(0), "forces")
        b.BuildInto(self)
        self.set_name("force_estimator")


class PythonForceEstimator(LeafSystem):
    """Python reference of :class:`ForceEstimator` (same ports and samples)."""

    def __init__(self, model: ft.FtSensorModel, time_step: float = 1e-3):
        super().__init__()
        _check(model, time_step)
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
