"""Implicit tool-workpiece contact of one 1 kHz tick (the stiff part of the cell's loop).

At contact the grinding law is steep (about 0.8 N/µm at onset, models/grinding_force.py)
while the compliances around it are large: the structural loop (10 µm/N,
tool_compliance.LOOP_COMPLIANCE), the tool's holder clearance (up to 20 µm/N below
~5 N) and the piezo (10 µm/N within its servo bandwidth). Coupled explicitly, one tick
apart, such a loop chatters at the sampling rate. This module solves the tick's force
balance instead, from a non-destructive probe of the surface at the tick's inputs:

- ``i_j``: interference of scan line j (m): how far the surface reaches above the
  deflected tool circle (max of h - c over the contact window; negative = gap);
- ``D_j``: engaged depth of line j (m): height of the material in contact above the
  lowest circle point (models/surface.py), at least ``i_j``.

If the force becomes ``Fn`` instead of the previous tick's ``Fn0``, line j approaches the
workpiece by ``s_j(Fn) = (Fn0 - Fn)·c_support - (dz_j(Fn) - dz_j(Fn0))`` (the support
yields by its compliance, the tool springs by its deflection). The contact carries

    Fn = min( hardness · F_law(mean_j max(D_j + s_j - Fn/k_c, 0)),  k_c · max(max_j (i_j + s_j), 0) )

- the cutting law where the material gives way, the elastic interference of the loop
  (stiffness ``k_c = 1/LOOP_COMPLIANCE``) where it does not; the loop is one spring,
  compressed by the line that reaches furthest into the material. The chip is thinner than the
  engaged height by the interference ``Fn/k_c`` the loop keeps (the floor is left that
  far above the tool circle), which is the uniform give of
  ``flattening_pass.steady_state``. ``Fn - rhs(Fn)`` increases
  from ``-rhs(0)``, so the root is unique; Illinois regula falsi finds it in a few steps.
The caller then cuts at the balanced position with the circle raised by the elastic
interference ``Fn/k_c``, so the loop keeps carrying the force.
"""


def solve_contact(i_up, i_btm, d_up, d_btm, fn0, dz0_up, dz0_btm, support_compliance,
                  contact_stiffness, tool, force, feed, omega, hardness=1.0, tol=1e-7):
    """Balanced normal force of a tick (see module docstring); SI units.

    Returns ``(fn, s_up, s_btm, d_up, d_btm)``: the force (N), each line's approach
    (m, to apply to the probed circle), and each line's engaged depth at the balance (m,
    0 where the line is not in contact).
    """
    ratio = force.ft_over_fn
    c = support_compliance
    kc = contact_stiffness
    law = force.forces
    defl = tool.deflection
    d_up = max(d_up, i_up)
    d_btm = max(d_btm, i_btm)

    def shifts(fn):
        dzu, dzb, _, _ = defl(fn, fn * ratio)
        s0 = (fn0 - fn) * c
        return s0 - (dzu - dz0_up), s0 - (dzb - dz0_btm)

    def rhs(fn):
        su, sb = shifts(fn)
        iu, ib = i_up + su, i_btm + sb
        delta = iu if iu > ib else ib
        if delta <= 0.0:
            return 0.0
        e = fn / kc
        du, db = d_up + su - e, d_btm + sb - e
        dm = 0.5 * ((du if du > 0.0 else 0.0) + (db if db > 0.0 else 0.0))
        fc = hardness * law(dm, feed, omega)[0]
        fe = kc * delta
        return fc if fc < fe else fe

    hi = rhs(0.0)
    fn = 0.0
    if hi > 0.0:
        a, fa = 0.0, -hi
        b = hi
        fb = b - rhs(b)
        side = 0
        for _ in range(60):
            if fb == 0.0 or b - a < tol:
                break
            x = (a * fb - b * fa) / (fb - fa)
            fx = x - rhs(x)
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
            if abs(fx) < tol:
                b = x
                fb = fx
                break
        fn = b if abs(fb) <= abs(fa) else a
    su, sb = shifts(fn)
    e = fn / kc
    du = d_up + su - e if i_up + su > 0.0 else 0.0
    db = d_btm + sb - e if i_btm + sb > 0.0 else 0.0
    return fn, su, sb, max(du, 0.0), max(db, 0.0)


def elastic_offset(fn, contact_stiffness):
    """Interference (m) the loop keeps under ``fn`` (N): the cut leaves the surface this
    far above the tool circle."""
    return fn / contact_stiffness if contact_stiffness > 0 else 0.0

