"""Workpiece profiles from CSV, checked before a run against what the cell can reach.

Format (read by ``models.scan.read_scan``, like the Appendix B scans
``models/data/appendix_b*.csv`` and ``models.surface.TwoLineSurface.from_csv``): ``#``
lines are comments; a header line with ``y_pos_mm`` and height columns in mm; the two
scan lines are the columns ``up`` and ``btm`` name, else the before lines
``zb_up_mm``, ``zb_btm_mm`` of an Appendix B file (the surface before deburring), else
the only two ``*_mm`` height columns.

``load_profile_csv(path) -> (y_m, h_up_m, h_btm_m)`` (SI, m) refuses, in one line naming
the file and the line: an empty file, a missing column, a value that is not a finite
number, a Y that does not increase, and (``check_reach``) a profile the cell cannot reach:

* **length**: the hexapod feeds the tool along Y within its travel, ±22.5 mm on the
  H-824 (PI datasheet, ``models.hexapod.HexapodModel.travel``): a profile longer than
  45 mm cannot be ground in one set-up;
* **heights**: the tool follows the surface by the piezo's 1 mm closed-loop stroke
  (P-602, thesis §3.2, ``models.piezo.PiezoModel.stroke``) on top of the hexapod's Z
  travel, ±12.5 mm (datasheet, ``HexapodModel.travel``) used to set the tool's height:
  heights spanning more than 1 + 25 = 26 mm cannot be cleared.

Heights are relative (a scanner's zero is arbitrary); only their span matters.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from models.hexapod import HexapodModel
from models.piezo import PiezoModel
from models.scan import ScanError, read_scan

__all__ = ["ProfileError", "load_profile_csv", "check_reach", "reach_limits"]


class ProfileError(ScanError):
    """A profile file is malformed or out of the cell's reach; names file and line (a
    :class:`~models.scan.ScanError`, hence a one-line ValueError)."""


def reach_limits(hexapod: HexapodModel | None = None, piezo: PiezoModel | None = None) -> dict:
    """The longest profile (m) and the largest height span (m) the cell can reach
    (module docstring): ``{"length_m": 2 * y travel, "height_span_m": stroke + 2 * z travel}``."""
    hexapod = hexapod or HexapodModel()
    piezo = piezo or PiezoModel()
    return {"length_m": 2.0 * hexapod.travel[1],
            "height_span_m": piezo.stroke + 2.0 * hexapod.travel[2]}


def check_reach(y_m, h_up_m, h_btm_m, *, hexapod: HexapodModel | None = None,
                piezo: PiezoModel | None = None, source: str = "profile", lines=None) -> dict:
    """Refuse (ProfileError naming ``source`` and the first line beyond reach) a profile
    longer than the hexapod's Y travel or whose heights span more than the piezo stroke
    plus the hexapod's Z travel; return the figures: ``length_m``, ``height_span_m`` and
    the limits (``reach_limits``). ``lines``: the file's line number of each sample."""
    y = np.asarray(y_m, dtype=float)
    h = np.vstack([np.asarray(h_up_m, dtype=float), np.asarray(h_btm_m, dtype=float)])
    if y.ndim != 1 or y.size < 2 or h.shape != (2, y.size):
        raise ProfileError(f"{source}: expected at least 2 samples of y, h_up and h_btm "
                           f"of one length, got {y.shape}, {h.shape}")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(h))):
        raise ProfileError(f"{source}: positions and heights must be finite numbers")
    lines = list(lines) if lines is not None else [f"sample {i + 1}" for i in range(y.size)]

    def where(i):
        return f"{source} line {lines[i]}" if isinstance(lines[i], int) else f"{source} {lines[i]}"

    lim = reach_limits(hexapod, piezo)
    length = float(y[-1] - y[0])
    if length > lim["length_m"] * (1 + 1e-12):
        i = int(np.argmax(y - y[0] > lim["length_m"]))
        raise ProfileError(
            f"{where(i)}: y = {y[i] * 1e3:g} mm makes the profile longer than the hexapod "
            f"can feed (profile {length * 1e3:g} mm > {lim['length_m'] * 1e3:g} mm, the H-824's "
            f"Y travel)")
    top = np.maximum.accumulate(h.max(axis=0))
    bottom = np.minimum.accumulate(h.min(axis=0))
    span = top - bottom
    if span[-1] > lim["height_span_m"] * (1 + 1e-12):
        i = int(np.argmax(span > lim["height_span_m"]))
        raise ProfileError(
            f"{where(i)}: heights span {span[i] * 1e3:g} mm, more than the piezo stroke plus "
            f"the hexapod's Z travel can clear ({lim['height_span_m'] * 1e3:g} mm)")
    return {"length_m": length, "height_span_m": float(span[-1]), **{f"max_{k}": v for k, v in lim.items()}}


def load_profile_csv(path, up: str | None = None, btm: str | None = None, *,
                     hexapod: HexapodModel | None = None, piezo: PiezoModel | None = None):
    """(y_m, h_up_m, h_btm_m) of a profile CSV (module docstring), checked for format and
    reach; ProfileError naming the file and line otherwise (also for an unreadable or
    binary file). The file is read by :func:`models.scan.read_scan`: the profile of an
    Appendix B file is its before lines, of a 3-column file its two height columns."""
    try:
        scan = read_scan(path, up, btm, min_rows=2)
    except ScanError as err:
        raise ProfileError(str(err)) from None
    y, (hu, hb) = scan.y, scan.profile
    check_reach(y, hu, hb, hexapod=hexapod, piezo=piezo, source=str(Path(path)), lines=scan.lines)
    return y, hu, hb
