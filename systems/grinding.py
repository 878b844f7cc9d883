"""Drake system of the grinding process: removal, depth of cut and force (thesis §6-8).

``GrindingProcess(force_model=None, surface=None, geometry=None, time_step=1e-3,
support_compliance=0.0, contact_stiffness=0.0, tool_model=None, hardness=None)``
    input  ``tool_position``      (2: y_tool, z_tool of the undeflected tool bottom in W; m)
    input  ``workpiece_position`` (1: piezo position p; m)
    input  ``tool_deflection``    (4: dz_up, dz_btm, dy_up, dy_btm; m)
    input  ``spindle_speed``      (1: rad/s)
    output ``forces``           (2: Fn, Ft; N), state output
    output ``depth_of_cut``     (2: up, btm true engaged depth; m), state output
    output ``feed_rate``        (1: tool speed along Y relative to the workpiece; m/s),
                                state output; from successive tool positions (eq. 6.5
                                neglects the piezo's velocity, which is along Z); 0 at the
                                first tick
    output ``material_removed`` (1: cumulative removed area, both lines summed; m²), state

One periodic discrete update per tick; outputs are state, so the force/deflection loop
with systems/tool.py has no algebraic loop. Two ways to couple the force:

- **Implicit contact** (``contact_stiffness`` k_c > 0, with ``tool_model``; the cell's
  way): the tick's force balance between the steep grinding law and the compliances
  around it - the structural loop (1/k_c, tool_compliance.LOOP_COMPLIANCE), the tool
  (``tool_model``, which systems/tool.py reports with ``tau = 0``) and the workpiece
  support (``support_compliance``, the piezo's 1/k that models/piezo.py applies with the
  previous tick's force) - is solved by models/contact.py from a non-destructive probe
  of the surface; then the surface is cut at the balanced position, leaving the loop's
  elastic interference Fn/k_c. Coupled explicitly one tick apart, this loop chatters at
  the sampling rate (the tool loses and regains contact every few ticks). The tangential
  deflection is left out of the contact geometry: it only shifts the cut along Y by
  ~10 µm and, fed back explicitly, would pull the tool off the material's front wall.
- **Explicit** (k_c = 0): the deflected tool circles (line j at ``(y_tool + dy_j,
  z_tool + dz_j)``) clip the height field and the force of the engaged depth (mean of the
  lines) is latched; stable only with a lagged tool and a gentle force law.

The workpiece surface is at ``z_wp0 + p + h_j(y - y_wp0)`` (README frames). ``hardness``
(n values, default 1) multiplies the cutting force where the tool's lowest point is
(burrs harder than the workpiece). With numba (a dependency) the implicit update runs as
one compiled kernel (``contact_step``) on the same arithmetic as the Python reference
path (``_contact_update``), which tests compare.

The height field is a discrete state group (``[h_up..., h_btm..., y_prev, has_prev,
h_bound, copies of Fn, d_up, d_btm, feed]``), so every context has its own surface;
:meth:`surface` returns a copy for plots. A discrete group costs one C++ copy of the
field per tick (about 1-3 µs for 4000 values, measured as the difference between a
5.5 mm and a 20 mm field); abstract state holding a Python object would be cloned by a
Python deepcopy per tick and was not chosen. Output groups are written only when their
value changes (each state access is a ~1 µs binding call).
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from models import grinding_force as gf
from models import surface as _sf
from models import tool_compliance as _tc
from models.contact import solve_contact
from models.surface import GrindingGeometry, TwoLineSurface

if _sf.cut_kernel is not None:
    from numba import njit as _njit
else:  # pragma: no cover - numba is a dependency
    _njit = None


def _force_fn(depth, feed, omega, fp):
    """Fn of GrindingForceModel.forces (same operations; ``fp`` from :func:`_force_params`)."""
    if not depth > 0.0 or feed == 0.0:
        return 0.0
    if feed < 0.0:
        feed = -feed
    if omega < fp[8]:
        omega = fp[8]
    return (fp[0] * depth / (depth + fp[1]) * feed / (feed + fp[2])
            + fp[3] * (depth * fp[4]) ** fp[5] * (feed * fp[6] / omega) ** fp[7])


def _force_params(m: gf.GrindingForceModel) -> np.ndarray:
    return np.array([m._a, m.rub_depth, m.feed_gate, m._k, m._inv_dref, m.depth_exponent,
                     m._q_scale, m.ratio_exponent, m.omega_min, m.ft_over_fn])


def _tool_dz(fn, ft, tp):
    """(dz_up, dz_btm) of ToolComplianceModel.deflection (``tp`` from :func:`_tool_params`)."""
    f = math.hypot(fn, ft)
    if f == 0.0:
        return 0.0, 0.0
    c = tp[0] * math.tanh(f / tp[1]) / f
    return fn * (c * tp[2] + tp[4]), fn * (c * tp[3] + tp[5])


def _tool_params(m: _tc.ToolComplianceModel) -> np.ndarray:
    return np.array([m.theta_c, m.f_s, m.x_up, m.x_btm, m._g_up, m._g_btm])


def _contact_rhs(fn, fn0, c, ratio, dz_up0, dz_btm0, i_up, i_btm, D_up, D_btm, hard, kc,
                 v, omega, fp, tp):
    """Force the contact carries at fn: min(cutting law, elastic cap) (see _contact_update)."""
    dzu, dzb = _tool_dz(fn, fn * ratio, tp)
    s0 = (fn0 - fn) * c
    su = s0 - (dzu - dz_up0)
    sb = s0 - (dzb - dz_btm0)
    iu = i_up + su
    ib = i_btm + sb
    delta = iu if iu > ib else ib  # the loop is one spring (models/contact.py)
    if delta <= 0.0:
        return 0.0
    e = fn / kc  # the chip is thinner by the interference the loop keeps
    du = D_up + su - e
    db = D_btm + sb - e
    dm = 0.5 * ((du if du > 0.0 else 0.0) + (db if db > 0.0 else 0.0))
    fc = hard * _force_fn(dm, v, omega, fp)
    fe = kc * delta
    return fc if fc < fe else fe


def _contact_step(field, K, table, hardness, y_tool, z_tool, p_in, dz_up0, dz_btm0, omega):
    """Loop form of GrindingProcess._update + _contact_update (compiled by numba): feed from
    the tail of ``field``, probe, solve the balance, cut; ``K`` from
    GrindingProcess._kernel_constants.

    Updates the height field and the tail of ``field`` in place; returns
    ``(changed, fn, ft, d_up, d_btm, v, area)``, ``changed`` = 1 (forces) | 2 (depths) |
    4 (feed) for the output groups whose value changed.
    """
    n2 = field.shape[0] - 8
    y_prev = field[n2]
    has_prev = field[n2 + 1]
    hbound = field[n2 + 2]
    fn0 = field[n2 + 3]
    d_up0 = field[n2 + 4]
    d_btm0 = field[n2 + 5]
    v0 = field[n2 + 6]
    v = (y_tool - y_prev) / K[9] if has_prev != 0.0 else 0.0
    yw = y_tool - K[10]
    fn, ft, d_up, d_btm, area = _contact_kernel(
        field, n2, table, int(K[0]), int(K[1]), K[2], K[3], K[4], K[5], hardness, K[11:21],
        K[21:27], K[6], K[7], K[8], yw, z_tool, p_in, dz_up0, dz_btm0, omega, v, y_tool,
        hbound, fn0)
    changed = 0
    if fn != fn0:
        changed |= 1
    if d_up != d_up0 or d_btm != d_btm0:
        changed |= 2
    if v != v0:
        changed |= 4
    return changed, fn, ft, d_up, d_btm, v, area


def _contact_kernel(field, n2, table, k0, nq, gy0, gdy, r, eps, hardness,
                    fp, tp, c, kc, z_wp0, yw, z_tool, p_in, dz_up0, dz_btm0, omega, v, y_tool,
                    hbound, fn0):
    """Probe, solve, cut (GrindingProcess._contact_update on floats).

    Updates the height field and the tail of ``field`` in place; returns
    ``(fn, ft, d_up, d_btm, area)``.
    """
    h = field[:n2].reshape(2, n2 // 2)
    zb = z_wp0 + p_in
    D_up, D_btm, _a, i_up, i_btm = cut_kernel(h, table, k0, nq, gy0, gdy, r, eps, yw,
                                              z_tool + dz_up0 - zb, yw, z_tool + dz_btm0 - zb,
                                              hbound, True)
    if i_up > D_up:
        D_up = i_up
    if i_btm > D_btm:
        D_btm = i_btm
    ratio = fp[9]
    n = n2 // 2
    ih = int(round((yw - gy0) / gdy))
    hard = hardness[min(max(ih, 0), n - 1)]
    hi = _contact_rhs(0.0, fn0, c, ratio, dz_up0, dz_btm0, i_up, i_btm, D_up, D_btm, hard, kc,
                      v, omega, fp, tp)
    fn = 0.0
    if hi > 0.0:  # Illinois regula falsi (see _contact_update)
        a, fa = 0.0, -hi
        b = hi
        fb = b - _contact_rhs(b, fn0, c, ratio, dz_up0, dz_btm0, i_up, i_btm, D_up, D_btm, hard,
                              kc, v, omega, fp, tp)
        side = 0
        for _ in range(40):
            if fb == 0.0 or b - a < 1e-7:
                break
            x = (a * fb - b * fa) / (fb - fa)
            fx = x - _contact_rhs(x, fn0, c, ratio, dz_up0, dz_btm0, i_up, i_btm, D_up, D_btm,
                                  hard, kc, v, omega, fp, tp)
            if fx > 0.0:
                b, fb = x, fx
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = x, fx
                if side == 1:
                    fb *= 0.5
                side = 1
            if abs(fx) < 1e-7:
                b = x
                break
        fn = b if abs(fb) <= abs(fa) else a
        rf = _contact_rhs(fn, fn0, c, ratio, dz_up0, dz_btm0, i_up, i_btm, D_up, D_btm, hard,
                          kc, v, omega, fp, tp)
        if abs(fn - rf) > 1e-6:
            fn = rf
    dzu, dzb = _tool_dz(fn, fn * ratio, tp)
    s0 = (fn0 - fn) * c
    su = s0 - (dzu - dz_up0)
    sb = s0 - (dzb - dz_btm0)
    e = fn / kc
    d_up = max(D_up + su - e, 0.0) if i_up + su > 0.0 else 0.0
    d_btm = max(D_btm + sb - e, 0.0) if i_btm + sb > 0.0 else 0.0
    p = p_in + (fn0 - fn) * c
    zb = z_wp0 + p
    _d0, _d1, area, _i0, _i1 = cut_kernel(h, table, k0, nq, gy0, gdy, r, eps, yw,
                                          z_tool + dzu - zb + e, yw, z_tool + dzb - zb + e,
                                          hbound, False)
    field[n2] = y_tool
    field[n2 + 1] = 1.0
    field[n2 + 3] = fn
    field[n2 + 4] = d_up
    field[n2 + 5] = d_btm
    field[n2 + 6] = v
    field[n2 + 7] = p
    return fn, fn * ratio, d_up, d_btm, area


if _njit is not None:
    cut_kernel = _sf.cut_kernel
    _force_fn = _njit(cache=True, nogil=True)(_force_fn)
    _tool_dz = _njit(cache=True, nogil=True)(_tool_dz)
    _contact_rhs = _njit(cache=True, nogil=True)(_contact_rhs)
    _contact_kernel = _njit(cache=True, nogil=True)(_contact_kernel)
    contact_step = _njit(cache=True, nogil=True)(_contact_step)
else:  # pragma: no cover
    contact_step = None


_warm = []


class GrindingProcess(LeafSystem):
    """Tool/workpiece interaction on two scan lines (see module docstring for ports)."""

    def __init__(self, force_model: gf.GrindingForceModel | None = None,
                 surface: TwoLineSurface | None = None,
                 geometry: GrindingGeometry | None = None, time_step: float = 1e-3,
                 support_compliance: float = 0.0, contact_stiffness: float = 0.0,
                 tool_model=None, hardness=None):
        super().__init__()
        force_model = gf.DEFAULT_MODEL if force_model is None else force_model
        surface = TwoLineSurface.sinusoidal() if surface is None else surface
        geometry = GrindingGeometry() if geometry is None else geometry
        if not isinstance(force_model, gf.GrindingForceModel):
            raise ValueError(f"force_model must be a GrindingForceModel, got {type(force_model).__name__}")
        if not isinstance(surface, TwoLineSurface):
            raise ValueError(f"surface must be a TwoLineSurface, got {type(surface).__name__}")
        if not isinstance(geometry, GrindingGeometry):
            raise ValueError(f"geometry must be a GrindingGeometry, got {type(geometry).__name__}")
        if not (math.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be > 0 s, got {time_step!r}")
        if not (math.isfinite(support_compliance) and support_compliance >= 0):
            raise ValueError(f"support_compliance must be >= 0 m/N, got {support_compliance!r}")
        self._c_support = float(support_compliance)
        if not (math.isfinite(contact_stiffness) and contact_stiffness >= 0):
            raise ValueError(f"contact_stiffness must be >= 0 N/m, got {contact_stiffness!r}")
        if support_compliance > 0 and not contact_stiffness > 0:
            raise ValueError("support_compliance is balanced by the implicit contact: it needs "
                             "contact_stiffness > 0")
        if contact_stiffness > 0 and tool_model is None:
            raise ValueError("the implicit contact (contact_stiffness > 0) needs the tool_model "
                             "whose deflection ToolCompliance(tau=0) reports")
        self._k_contact = float(contact_stiffness)
        self._tool = tool_model
        if hardness is None:
            hardness = np.ones(surface.n)
        hardness = np.asarray(hardness, dtype=float)
        if hardness.shape != (surface.n,) or not np.all(np.isfinite(hardness)) or np.any(hardness <= 0):
            raise ValueError(f"hardness must be {surface.n} finite values > 0 (one per surface cell)")
        self._hardness = hardness.tolist()  # cutting-force multiplier at the tool's y (burrs)
        self._force = force_model
        self._geometry = geometry
        self._dt = float(time_step)
        self._n = surface.n
        self._dy = surface.dy
        self._y0 = surface.y0
        # Scratch buffers only (no state): shared by all contexts of this system.
        self._cutter = surface.make_cutter(geometry.r_tool)
        # the compiled contact step (same arithmetic as _contact_update) serves the plain
        # models; a subclass with its own force law or deflection takes the Python path
        self._compiled = (contact_step is not None and self._k_contact > 0.0
                          and type(force_model) is gf.GrindingForceModel
                          and type(tool_model) is _tc.ToolComplianceModel)
        if self._compiled:
            self._K, self._table = self._kernel_constants(force_model, tool_model)
            self._hardness_arr = hardness.copy()
            if not _warm:  # load the compiled step now (~0.5 s once), not in the first tick
                contact_step(np.zeros(12), self._K, self._table, np.ones(2), 0.0, 1.0, 0.0, 0.0,
                             0.0, 0.0)
                _warm.append(True)

        self._u_tool = self.DeclareVectorInputPort("tool_position", 2)
        self._u_wp = self.DeclareVectorInputPort("workpiece_position", 1)
        self._u_defl = self.DeclareVectorInputPort("tool_deflection", 4)
        self._u_spin = self.DeclareVectorInputPort("spindle_speed", 1)

        self._s_forces = self.DeclareDiscreteState(2)
        self._s_depth = self.DeclareDiscreteState(2)
        self._s_feed = self.DeclareDiscreteState(1)
        self._s_removed = self.DeclareDiscreteState(1)
        field = np.concatenate([surface.flat_vector(), self._tail(surface)])
        self._s_field = self.DeclareDiscreteState(BasicVector(field))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

        self.DeclareStateOutputPort("forces", self._s_forces)
        self.DeclareStateOutputPort("depth_of_cut", self._s_depth)
        self.DeclareStateOutputPort("feed_rate", self._s_feed)
        self.DeclareStateOutputPort("material_removed", self._s_removed)

    def _kernel_constants(self, force_model, tool_model):
        cut = self._cutter
        K = np.concatenate([
            [cut._k0, cut.SUBCELLS, cut.y0, cut.dy, cut.r, cut.contact_band, self._c_support,
             self._k_contact, self._geometry.z_wp0, self._dt, self._geometry.y_wp0],
            _force_params(force_model), _tool_params(tool_model)])
        return K, cut._table

    @property
    def geometry(self) -> GrindingGeometry:
        return self._geometry

    @property
    def force_model(self) -> gf.GrindingForceModel:
        return self._force

    def surface(self, context) -> TwoLineSurface:
        """A copy of the height field in ``context`` (workpiece frame, m)."""
        v = context.get_discrete_state(self._s_field).get_value()
        return TwoLineSurface(np.asarray(v[: 2 * self._n]).reshape(2, self._n), self._dy, self._y0)

    def set_surface(self, context, surface: TwoLineSurface) -> None:
        """Replace the height field in ``context`` (same grid) and reset the feed memory."""
        if not isinstance(surface, TwoLineSurface):
            raise ValueError(f"surface must be a TwoLineSurface, got {type(surface).__name__}")
        if (surface.n, surface.dy, surface.y0) != (self._n, self._dy, self._y0):
            raise ValueError(f"surface grid (n, dy, y0) must be {(self._n, self._dy, self._y0)}, "
                             f"got {(surface.n, surface.dy, surface.y0)}")
        field = np.concatenate([surface.flat_vector(), self._tail(surface)])
        context.SetDiscreteState(self._s_field, field)
        for i, size in ((self._s_forces, 2), (self._s_depth, 2), (self._s_feed, 1)):
            context.SetDiscreteState(i, np.zeros(size))

    @staticmethod
    def _tail(surface: TwoLineSurface) -> list:
        # y_prev, has_prev, height bound, last Fn, d_up, d_btm, feed (copies of the outputs),
        # piezo position of the last cut
        return [0.0, 0.0, surface.height_bound(), 0.0, 0.0, 0.0, 0.0, 0.0]

    def _contact_update(self, dstate, field, n2, yw, z_tool, p_in, dz_up0, dz_btm0, dy_up, dy_btm,
                        omega, v, y_tool, hbound, fn0, d_up0, d_btm0, v0):
        """Implicit contact (module docstring): probe, solve Fn, cut with the elastic offset."""
        g = self._geometry
        h = field[:n2].reshape(2, -1)
        zb = g.z_wp0 + p_in
        # The tangential deflection (about 10 µm along -Y at 10 N) only shifts where along
        # Y the surface is cut, negligibly; fed back explicitly it would pull the front of
        # the tool off the wall every few ticks, so the contact geometry leaves it out.
        dy_up = dy_btm = 0.0
        D_up, D_btm, _ = self._cutter.cut(h, yw + dy_up, z_tool + dz_up0 - zb,
                                          yw + dy_btm, z_tool + dz_btm0 - zb, hbound, probe=True)
        i_up, i_btm = self._cutter.interference
        # engaged wall height is at least the interference (shallow contact outside the band)
        D_up = max(D_up, i_up)
        D_btm = max(D_btm, i_btm)
        c, kc, tool, force = self._c_support, self._k_contact, self._tool, self._force
        ratio = force.ft_over_fn
        ih = int(round((yw - self._y0) / self._dy))
        hard = self._hardness[min(max(ih, 0), self._n - 1)]
        fn, _su, _sb, d_up, d_btm = solve_contact(
            i_up, i_btm, D_up, D_btm, fn0, dz_up0, dz_btm0, c, kc, tool, force, v, omega, hard)
        # cut at the balanced position, leaving the elastic interference fn/kc in place
        p = p_in + (fn0 - fn) * c
        dzu, dzb, _, _ = tool.deflection(fn, fn * ratio)
        zb = g.z_wp0 + p
        e = fn / kc
        _, _, area = self._cutter.cut(h, yw + dy_up, z_tool + dzu - zb + e,
                                      yw + dy_btm, z_tool + dzb - zb + e, hbound)
        self._latch(dstate, field, n2, y_tool, p, fn, fn * ratio, d_up, d_btm, v, area,
                    fn0, d_up0, d_btm0, v0)

    @staticmethod
    def _latch(dstate, field, n2, y_tool, p, fn, ft, d_up, d_btm, v, area, fn0, d_up0, d_btm0, v0):
        """Tail memory, and the output groups whose value changed (each write ~1 µs)."""
        field[n2] = y_tool
        field[n2 + 1] = 1.0
        field[n2 + 3] = fn
        field[n2 + 4] = d_up
        field[n2 + 5] = d_btm
        field[n2 + 6] = v
        field[n2 + 7] = p
        GrindingProcess._write(dstate, (fn != fn0) | (d_up != d_up0 or d_btm != d_btm0) << 1
                               | (v != v0) << 2, fn, ft, d_up, d_btm, v, area)

    @staticmethod
    def _write(dstate, changed, fn, ft, d_up, d_btm, v, area):
        if changed & 1:
            x = dstate.get_mutable_value(0)
            x[0] = fn
            x[1] = ft
        if changed & 2:
            x = dstate.get_mutable_value(1)
            x[0] = d_up
            x[1] = d_btm
        if changed & 4:
            dstate.get_mutable_value(2)[0] = v
        if area:
            dstate.get_mutable_value(3)[0] += area

    def _update(self, context, dstate):
        y_tool, z_tool = self._u_tool.Eval(context).tolist()
        p = self._u_wp.Eval(context).item()
        dz_up, dz_btm, dy_up, dy_btm = self._u_defl.Eval(context).tolist()
        omega = self._u_spin.Eval(context).item()
        field = dstate.get_mutable_value(4)
        if self._compiled:
            changed, fn, ft, d_up, d_btm, v, area = contact_step(
                field, self._K, self._table, self._hardness_arr, y_tool, z_tool, p, dz_up,
                dz_btm, omega)
            self._write(dstate, changed, fn, ft, d_up, d_btm, v, area)
            return
        n2 = 2 * self._n
        # Tail: memory of the feed and copies of the outputs, so that unchanged output
        # groups need no write (each state access is a ~1 µs binding call).
        y_prev, has_prev, hbound, fn0, d_up0, d_btm0, v0, p0 = field[n2:].tolist()
        v = (y_tool - y_prev) / self._dt if has_prev else 0.0
        g = self._geometry
        yw = y_tool - g.y_wp0
        if self._k_contact > 0.0:
            self._contact_update(dstate, field, n2, yw, z_tool, p, dz_up, dz_btm, dy_up, dy_btm,
                                 omega, v, y_tool, hbound, fn0, d_up0, d_btm0, v0)
            return
        zb = g.z_wp0 + p
        d_up, d_btm, area = self._cutter.cut(
            field[:n2].reshape(2, -1), yw + dy_up, z_tool + dz_up - zb,
            yw + dy_btm, z_tool + dz_btm - zb, hbound)
        fn, ft = self._force.forces(0.5 * (d_up + d_btm), v, omega)
        self._latch(dstate, field, n2, y_tool, p, fn, ft, d_up, d_btm, v, area,
                    fn0, d_up0, d_btm0, v0)
