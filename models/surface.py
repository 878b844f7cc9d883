"""Two-line workpiece height field and its removal by the tool circle (§6.2, App. B).

The workpiece surface is kept on the two scan lines of thesis Appendix B, ``up`` and
``btm`` (models/README.md), as heights ``h[j, i]`` (m) at ``y_i = y0 + i·dy`` in the
workpiece frame. The default spacing ``dy = 10 µm`` is fine enough: the chord error of the
2 mm-radius tool circle over one cell is ``dy² / (8 r) ≈ 6 nm``, about 1/1000 of the
smallest form error of interest (Table 8.2: 16 µm), and one cell is 50 ticks of travel at
0.2 mm/s and 1 kHz.

Removal (:meth:`TwoLineSurface.cut`): the tool is a cylinder along X of radius ``r`` whose
lowest point on line j is ``(yc_j, zc_j)`` (deflected, workpiece frame). Wherever its
circle passes below the surface the heights are clipped to it,
``h <- min(h, zc + r - sqrt(r² - (y - yc)²))`` for ``|y - yc| < r``.
The engaged depth of line j is how far the surface in contact reaches above the lowest
point of the circle in contact: with ``E`` the cells where ``h > circle - ε`` (in
contact within a band ``ε = CONTACT_BAND``),
``d_j = max(0, max(h over E) - min(circle over E))``.
When the tool bottom is in contact this is models/README.md's
``d_j = surface - (z_tool + dz_j)``; when only the side of the circle touches (entering a
wall, a burr) it grows continuously from 0; a tool hovering above the surface (even
within ε) gets exactly 0. Because ε >= slope · dy at the contact point (depths up to
0.45 mm on the 10 µm grid), the uncut cell just ahead of the contact point is always in
E, so the depth does not ripple as the contact point moves through the grid (deeper cuts
ripple by at most ``slope · dy - ε``). Why the band: while feeding, each tick removes only a sliver
(``slope · v · dt`` ≈ 0.08 µm thick at 0.2 mm/s), so with strict contact (ε = 0) a tool
that springs back by more than that in one tick touches nothing, its depth jumps from
the full depth to 0 and the force/deflection loop chatters between 0 and full force. With
the band the depth falls smoothly by the retraction (the freshly ground surface within ε
still counts as in contact, like the µm-scale elastic contact of a real tool) and drops
to 0 only when the tool lifts off by more than ε. The price: a surface that passes
within ε below the circle without touching it also counts as in contact.

Built-in shapes: :meth:`~TwoLineSurface.flat`, :meth:`~TwoLineSurface.sinusoidal` (the St37
workpiece of §6.2; the thesis gives no dimensions, so its defaults are assumptions),
:meth:`~TwoLineSurface.from_appendix_b` (the "before" scans, PCHIP-interpolated, which keeps
peaks where they are, Fritsch & Carlson 1980, SIAM J. Numer. Anal. 17(2)) and :meth:`~TwoLineSurface.from_csv`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from numba import njit

DATA = Path(__file__).parent / "data"
DY_DEFAULT = 10e-6  # m, see module docstring
R_TOOL = 2e-3  # m, thesis §6.2: 4 mm diameter tool
#: *assumption*: contact band (m), see the module docstring: of the order of the elastic
#: contact deflection / spring-back of a small grinding tool (a few µm), 100x the largest
#: retraction per tick that the front arc absorbs at 0.2 mm/s (slope 0.4 · 0.2 µm), and
#: >= slope · dy at the contact point for depths up to 0.45 mm (slope 0.8, dy = 10 µm).
CONTACT_BAND = 8e-6

#: Appendix B scan files, by figure number.
APPENDIX_B_FILES = {
    1: "appendix_b1_last_layer_150um.csv",
    2: "appendix_b2_last_layer_300um.csv",
    3: "appendix_b3_last_layer_450um.csv",
}


@dataclass(frozen=True)
class GrindingGeometry:
    """Where the workpiece and the tool are in W (models/README.md), SI units.

    ``z_wp0``, ``y_wp0``: W position of the height-field datum and of ``y = 0`` of the
    workpiece with the piezo retracted (*assumption* 0, 0: a scenario sets them).
    ``r_tool``: tool radius (thesis §6.2). ``x_up``, ``x_btm``: scan-line positions along
    the tool axis (models/tool_compliance.py, *assumption*), for plots and reports.
    """

    z_wp0: float = 0.0
    y_wp0: float = 0.0
    r_tool: float = R_TOOL
    x_up: float = 2.5e-3
    x_btm: float = 7.5e-3

    def __post_init__(self):
        for name in ("z_wp0", "y_wp0", "x_up", "x_btm"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite (m), got {getattr(self, name)!r}")
        if not (math.isfinite(self.r_tool) and self.r_tool > 0):
            raise ValueError(f"r_tool must be > 0 (m), got {self.r_tool!r}")


_TABLES: dict = {}


def _circle_table(dy: float, r: float, q: int, margin: int) -> tuple[np.ndarray, int]:
    """``T[k, i] = r - sqrt(r² - u²)``, ``u = (i - K0)·dy - k·dy/q`` (clamped at r)."""
    key = (dy, r, q, margin)
    if key not in _TABLES:
        k0 = int(math.ceil(r / dy)) + margin
        u = (np.arange(2 * k0 + 1)[None, :] - k0 - np.arange(q + 1)[:, None] / q) * dy
        _TABLES[key] = (r - np.sqrt(np.maximum(r * r - u * u, 0.0)), k0)
    return _TABLES[key]


@njit(cache=True, nogil=True)
def cut_kernel(h, table, k0, nq, y0, dy, r, eps, yc_up, zc_up, yc_btm, zc_btm, hmax, probe):
    """Removal and engaged depth of both lines (module docstring), compiled; the one source
    of the cut (:meth:`CircleCutter.cut`, models/contact.py, the grinding system).

    ``table``, ``k0``, ``nq``: the circle table of :class:`CircleCutter` (``table``,
    ``k0``, ``SUBCELLS``); ``y0``, ``dy``: the grid; ``r``: tool radius; ``eps``: contact
    band (m). Returns ``(d_up, d_btm, area, interference_up, interference_btm)``; the interference is
    ``-inf`` when the tool is out of reach or ``probe`` is False. ``h`` is clipped in
    place unless ``probe``.
    """
    neg = -math.inf
    zlow = zc_up if zc_up < zc_btm else zc_btm
    reach = hmax + eps - zlow
    if not reach > 0.0:
        return 0.0, 0.0, 0.0, neg, neg
    w = r if reach >= r else math.sqrt(reach * (2.0 * r - reach))
    if yc_up < yc_btm:
        ya, yb = yc_up, yc_btm
    else:
        ya, yb = yc_btm, yc_up
    n = h.shape[1]
    i0 = int(math.ceil((ya - w - y0) / dy)) - 1
    i1 = int(math.floor((yb + w - y0) / dy)) + 2
    if i0 < 0:
        i0 = 0
    if i1 > n:
        i1 = n
    nw = i1 - i0
    if nw < 2:
        return 0.0, 0.0, 0.0, neg, neg
    ntab = table.shape[1]
    # One pass per line (no temporary arrays): circle, interference, contact set, area and
    # the clip; the centre cells' contact is noted on the way for the fast minimum.
    iu = neg
    ib = neg
    hm0 = neg
    hm1 = neg
    cmin0 = math.inf
    cmin1 = math.inf
    slow0 = math.inf
    slow1 = math.inf
    anym = False
    fast = True
    area = 0.0
    for j in range(2):
        yc = yc_up if j == 0 else yc_btm
        zc = zc_up if j == 0 else zc_btm
        s = (yc - y0) / dy
        ic = int(math.floor(s))
        q = int((s - ic) * nq + 0.5)
        if q == nq:
            ic += 1
            q = 0
        k = i0 - ic + k0
        use_table = 0 <= k and k + nw <= ntab
        ic -= i0
        imax = neg
        hm = neg
        vfast = math.inf
        slow = math.inf
        for i in range(nw):
            if use_table:
                cv = table[q, k + i] + zc
            else:
                u = (y0 + dy * (i0 + i)) - yc
                cv = zc + r - math.sqrt(max(r * r - u * u, 0.0))
            hv = h[j, i0 + i]
            d = hv - cv
            if d > imax:
                imax = d
            if d > -eps:
                anym = True
                if hv > hm:
                    hm = hv
                if cv < slow:
                    slow = cv
                if i == ic:
                    vfast = cv
                elif i == ic + 1 and cv < vfast:
                    vfast = cv
                if d > 0.0:
                    area += d
                    if not probe:
                        h[j, i0 + i] = cv
        if vfast == math.inf:
            fast = False
        if j == 0:
            iu, hm0, cmin0, slow0 = imax, hm, vfast, slow
        else:
            ib, hm1, cmin1, slow1 = imax, hm, vfast, slow
    if not probe:
        iu = neg
        ib = neg
    if not fast:
        if not anym:
            return 0.0, 0.0, 0.0, iu, ib
        cmin0 = slow0
        cmin1 = slow1
    d_up = hm0 - cmin0
    d_btm = hm1 - cmin1
    return (d_up if d_up > 0.0 else 0.0), (d_btm if d_btm > 0.0 else 0.0), area * dy, iu, ib


class CircleCutter:
    """Windowed removal kernel on a ``(2, n)`` height array (see module docstring).

    Holds only the grid and a table of the circle (no surface state), so one cutter
    serves any array of the same grid, e.g. the height field in each Drake context. The
    circle comes from a table of sub-cell offsets (``yc`` rounded to ``dy / SUBCELLS`` =
    0.05 µm: height error <= slope · 0.025 µm, < 0.03 µm for depths up to 0.5 mm), and
    the minimum of the circle over the contact set is read at the two cells around the
    centre whenever the bottom is in contact (exact: the circle is lowest there). The
    work is :func:`cut_kernel`'s; tests check it against a plain whole-array
    implementation.
    """

    SUBCELLS = 200
    MARGIN = 64  # cells of the table beyond r, for the two lines' different yc

    def __init__(self, n: int, dy: float, y0: float, r: float,
                 contact_band: float = None):
        if contact_band is None:
            contact_band = CONTACT_BAND
        if not (math.isfinite(contact_band) and contact_band >= 0):
            raise ValueError(f"contact_band must be >= 0 m, got {contact_band!r}")
        if int(n) != n or n < 2:
            raise ValueError(f"n (number of grid cells) must be an integer >= 2, got {n!r}")
        if not (math.isfinite(dy) and dy > 0):
            raise ValueError(f"dy (grid spacing) must be > 0 m, got {dy!r}")
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"r (tool radius) must be > 0 m, got {r!r}")
        self.contact_band = float(contact_band)
        self.n, self.dy, self.y0, self.r = int(n), float(dy), float(y0), float(r)
        #: circle table ``T[k, i]`` and its centre column (arguments of :func:`cut_kernel`)
        self.table, self.k0 = _circle_table(self.dy, self.r, self.SUBCELLS, self.MARGIN)
        self.interference = [-math.inf, -math.inf]

    def kernel_args(self) -> tuple:
        """``(table, k0, nq, y0, dy, r, eps)``: the grid arguments of :func:`cut_kernel`."""
        return (self.table, self.k0, self.SUBCELLS, self.y0, self.dy, self.r, self.contact_band)

    def cut(self, h: np.ndarray, yc_up: float, zc_up: float, yc_btm: float, zc_btm: float,
            hmax: float, probe: bool = False) -> tuple[float, float, float]:
        """Clip ``h`` (2, n) in place; return (d_up, d_btm, removed area) in m, m, m².

        ``probe=True`` computes the same depths and area but leaves ``h`` untouched, and
        sets ``self.interference`` = [max(h - c) per line] (m; -inf when the tool is out of
        reach): the grinding system probes a position before it balances the contact force.

        ``hmax`` must bound ``h`` from above (it only limits the window); ``yc_j``, ``zc_j``
        are the lowest point of the circle of line j. The area is summed over both lines.
        """
        d_up, d_btm, area, iu, ib = cut_kernel(
            h, self.table, self.k0, self.SUBCELLS, self.y0, self.dy, self.r,
            self.contact_band, yc_up, zc_up, yc_btm, zc_btm, hmax, probe)
        self.interference = [iu, ib]
        return d_up, d_btm, area


class TwoLineSurface:
    """Heights (m) of the scan lines ``up`` (row 0) and ``btm`` (row 1) on a uniform grid.

    ``TwoLineSurface(h, dy=10e-6, y0=0.0)``: ``h`` is a (2, n) array (copied), sample i at
    ``y = y0 + i·dy`` (m, workpiece frame).
    """

    def __init__(self, h, dy: float = DY_DEFAULT, y0: float = 0.0):
        h = np.array(h, dtype=float)  # copy: a surface owns its heights
        if h.ndim != 2 or h.shape[0] != 2 or h.shape[1] < 2:
            raise ValueError(f"h must have shape (2, n >= 2) (rows up, btm), got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("h (heights, m) must be finite")
        if not (math.isfinite(dy) and dy > 0):
            raise ValueError(f"dy (grid spacing) must be > 0 m, got {dy!r}")
        if not math.isfinite(y0):
            raise ValueError(f"y0 must be finite (m), got {y0!r}")
        self._h = h
        self.dy = float(dy)
        self.y0 = float(y0)
        self._hmax = float(h.max())
        self._cutter = None

    # ------------------------------------------------------------------ access
    @property
    def heights(self) -> np.ndarray:
        """The (2, n) height array (a view: write through :meth:`set_heights`)."""
        return self._h

    @property
    def h_up(self) -> np.ndarray:
        return self._h[0]

    @property
    def h_btm(self) -> np.ndarray:
        return self._h[1]

    @property
    def n(self) -> int:
        return self._h.shape[1]

    @property
    def y(self) -> np.ndarray:
        """Grid positions (m)."""
        return self.y0 + self.dy * np.arange(self.n)

    @property
    def y_end(self) -> float:
        return self.y0 + self.dy * (self.n - 1)

    def height_bound(self) -> float:
        """An upper bound of all heights (m): the initial maximum (cuts only lower h)."""
        return self._hmax

    def set_heights(self, h) -> None:
        """Replace the heights by a (2, n) array (same grid)."""
        h = np.asarray(h, dtype=float)
        if h.shape != self._h.shape:
            raise ValueError(f"h must have shape {self._h.shape}, got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("h (heights, m) must be finite")
        self._h[...] = h
        self._hmax = float(h.max())

    def copy(self) -> "TwoLineSurface":
        return TwoLineSurface(self._h, self.dy, self.y0)

    def flat_vector(self) -> np.ndarray:
        """Heights as one vector ``[h_up..., h_btm...]`` (for Drake state)."""
        return self._h.reshape(-1).copy()

    @classmethod
    def from_flat_vector(cls, v, dy: float = DY_DEFAULT, y0: float = 0.0) -> "TwoLineSurface":
        v = np.asarray(v, dtype=float)
        if v.ndim != 1 or v.size % 2:
            raise ValueError(f"v must be a 1-D vector of even length, got shape {v.shape}")
        return cls(v.reshape(2, -1), dy, y0)

    def make_cutter(self, r: float = R_TOOL) -> CircleCutter:
        return CircleCutter(self.n, self.dy, self.y0, r)

    # ----------------------------------------------------------------- removal
    def cut(self, yc_up: float, zc_up: float, yc_btm: float, zc_btm: float,
            r: float = R_TOOL) -> tuple[float, float, float]:
        """Clip both lines by the tool circles; return (d_up, d_btm, area) (m, m, m²).

        ``(yc_j, zc_j)``: lowest point of the deflected tool circle on line j in the
        workpiece frame (m). See the module docstring for the engaged depth.
        """
        if self._cutter is None or self._cutter.r != r:
            self._cutter = self.make_cutter(r)
        return self._cutter.cut(self._h, yc_up, zc_up, yc_btm, zc_btm, self._hmax)

    def resample_at(self, y_positions) -> np.ndarray:
        """Heights (2, m) at the given positions (m), linear between grid samples
        (e.g. Appendix B's 31 positions, every 0.5 mm)."""
        yq = np.asarray(y_positions, dtype=float)
        if yq.ndim != 1 or not np.all(np.isfinite(yq)):
            raise ValueError("y_positions must be a finite 1-D array (m)")
        tol = 1e-9 * max(1.0, abs(self.y_end))
        if yq.size and (yq.min() < self.y0 - tol or yq.max() > self.y_end + tol):
            raise ValueError(f"y_positions must lie in [{self.y0}, {self.y_end}] m, "
                             f"got [{yq.min()}, {yq.max()}]")
        y = self.y
        return np.stack([np.interp(yq, y, self._h[0]), np.interp(yq, y, self._h[1])])

    # ------------------------------------------------------------- constructors
    @staticmethod
    def _grid(length: float, dy: float) -> int:
        if not (math.isfinite(length) and length > 0):
            raise ValueError(f"length must be > 0 m, got {length!r}")
        if not (math.isfinite(dy) and dy > 0):
            raise ValueError(f"dy (grid spacing) must be > 0 m, got {dy!r}")
        n = int(math.floor(length / dy + 1e-9)) + 1
        if n < 2:
            raise ValueError(f"length {length!r} m is shorter than one cell dy={dy!r} m")
        return n

    @classmethod
    def flat(cls, length: float = 20e-3, height: float = 1e-3, dy: float = DY_DEFAULT,
             y0: float = 0.0) -> "TwoLineSurface":
        """Both lines at ``height`` (m) over ``length`` (m)."""
        n = cls._grid(length, dy)
        if not math.isfinite(height):
            raise ValueError(f"height must be finite (m), got {height!r}")
        return cls(np.full((2, n), float(height)), dy, y0)

    @classmethod
    def sinusoidal(cls, length: float = 20e-3, amplitude: float = 0.2e-3,
                   wavelength: float = 10e-3, mean_height: float = 1e-3, phase: float = 0.0,
                   dy: float = DY_DEFAULT, y0: float = 0.0) -> "TwoLineSurface":
        """The sinusoidal St37 workpiece of thesis §6.2, ``h = mean + A sin(2π y/λ + φ)``.

        *assumption*: the thesis gives no dimensions; the defaults (20 mm long, 0.2 mm
        amplitude, 10 mm wavelength, 1 mm mean height) are plausible for a workpiece
        scanned over 15 mm (App. B) and ground in layers of 150-450 µm (§9.4). Both
        lines get the same profile (a profile extruded along the tool axis).
        """
        n = cls._grid(length, dy)
        if not (math.isfinite(wavelength) and wavelength > 0):
            raise ValueError(f"wavelength must be > 0 m, got {wavelength!r}")
        for name, v in (("amplitude", amplitude), ("mean_height", mean_height), ("phase", phase)):
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
        y = y0 + dy * np.arange(n)
        h = mean_height + amplitude * np.sin(2 * math.pi * y / wavelength + phase)
        return cls(np.stack([h, h]), dy, y0)

    @classmethod
    def from_profile(cls, y, h_up, h_btm, dy: float = DY_DEFAULT) -> "TwoLineSurface":
        """PCHIP interpolation of sampled profiles (m) onto the grid from y[0] to y[-1].

        PCHIP (SciPy) is shape-preserving: no overshoot, peaks stay where they are.
        """
        from scipy.interpolate import PchipInterpolator

        y = np.asarray(y, dtype=float)
        hu = np.asarray(h_up, dtype=float)
        hb = np.asarray(h_btm, dtype=float)
        if y.ndim != 1 or y.size < 2:
            raise ValueError("y must be a 1-D array of at least 2 positions (m)")
        if hu.shape != y.shape or hb.shape != y.shape:
            raise ValueError(f"h_up and h_btm must have the shape of y {y.shape}, "
                             f"got {hu.shape} and {hb.shape}")
        for name, v in (("y", y), ("h_up", hu), ("h_btm", hb)):
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite")
        if not np.all(np.diff(y) > 0):
            raise ValueError("y must be strictly increasing")
        n = cls._grid(y[-1] - y[0], dy)
        yg = y[0] + dy * np.arange(n)
        h = np.stack([PchipInterpolator(y, hu)(yg), PchipInterpolator(y, hb)(yg)])
        return cls(h, dy, float(y[0]))

    @classmethod
    def from_appendix_b(cls, figure: int = 1, which: str = "before",
                        dy: float = DY_DEFAULT) -> "TwoLineSurface":
        """Scan of Appendix B figure ``1``, ``2`` or ``3`` (``which``: before / after)."""
        scan = load_appendix_b(figure)
        if which not in ("before", "after"):
            raise ValueError(f"which must be 'before' or 'after', got {which!r}")
        k = "b" if which == "before" else "a"
        return cls.from_profile(scan["y"], scan[f"z{k}_up"], scan[f"z{k}_btm"], dy)

    @classmethod
    def from_csv(cls, path, dy: float = DY_DEFAULT, up: str | None = None,
                 btm: str | None = None) -> "TwoLineSurface":
        """Profile from a CSV file, PCHIP onto the grid: ``y_pos_mm`` plus two height
        columns in mm, read by :func:`models.scan.read_scan` (``up``/``btm`` name them;
        an Appendix B file gives its before lines, :attr:`models.scan.Scan.profile`).
        Raises :class:`models.scan.ScanError` (a ValueError naming the file and line)."""
        from models.scan import read_scan  # models.scan imports this module

        scan = read_scan(path, up, btm, min_rows=2)
        return cls.from_profile(scan.y, *scan.profile, dy)


def read_csv_columns(path) -> dict:
    """Numeric columns of a CSV table with a header line ('#' lines skipped; the thesis
    tables in models/data); ValueError naming the file and line otherwise."""
    from models.scan import read_csv_lines  # models.scan imports this module

    path = Path(path)
    lines = read_csv_lines(path)
    if len(lines) < 2:
        raise ValueError(f"{path}: needs a header line and at least one data row")
    header_line, header = lines[0]
    data = {h: [] for h in header}
    for k, row in lines[1:]:
        if len(row) != len(header):
            raise ValueError(f"{path} line {k}: {len(row)} fields, expected {len(header)} "
                             f"like the header (line {header_line})")
        for h, v in zip(header, row):
            try:
                data[h].append(float(v))
            except ValueError:
                raise ValueError(f"{path} line {k}: {h} = {v!r} is not a number") from None
    return {h: np.asarray(v) for h, v in data.items()}


def load_appendix_b(figure: int) -> dict:
    """Appendix B scan ``figure`` (1, 2, 3) in m: y, zb_up, zb_btm, za_up, za_btm
    (read by :func:`models.scan.read_scan`)."""
    from models.scan import read_scan  # models.scan imports this module

    if figure not in APPENDIX_B_FILES:
        raise ValueError(f"figure must be one of {sorted(APPENDIX_B_FILES)}, got {figure!r}")
    path = DATA / APPENDIX_B_FILES[figure]
    scan = read_scan(path)
    if scan.before is None:
        raise ValueError(f"{path}: expected the Appendix B columns zb_up_mm, zb_btm_mm, "
                         f"za_up_mm, za_btm_mm")
    return {"y": scan.y, "zb_up": scan.before[0], "zb_btm": scan.before[1],
            "za_up": scan.after[0], "za_btm": scan.after[1]}
