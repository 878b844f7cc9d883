"""Profile CSVs (diagrams/profiles.py): the Appendix B scans load as TwoLineSurface reads
them; malformed files and profiles beyond the cell's reach are refused naming file and line."""
from pathlib import Path

import numpy as np
import pytest

from diagrams.profiles import ProfileError, check_reach, load_profile_csv, reach_limits
from models.hexapod import HexapodModel
from models.piezo import PiezoModel
from models.surface import TwoLineSurface

DATA = Path(__file__).parent.parent / "models" / "data"
SCANS = sorted(DATA.glob("appendix_b*.csv"))


@pytest.mark.parametrize("path", SCANS, ids=[p.name for p in SCANS])
def test_appendix_b_scans_load_like_the_surface_reader(path):
    y, hu, hb = load_profile_csv(path)
    surf = TwoLineSurface.from_csv(path, dy=10e-6)
    # the same samples: PCHIP through them reproduces them at the sample positions
    assert y[0] == pytest.approx(surf.y[0]) and y[-1] == pytest.approx(surf.y_end, abs=10e-6)
    np.testing.assert_allclose(np.interp(y, surf.y, surf.heights[0]), hu, atol=1e-9)
    np.testing.assert_allclose(np.interp(y, surf.y, surf.heights[1]), hb, atol=1e-9)
    assert np.all(np.diff(y) > 0) and 1e-4 < hu.mean() < 2e-3  # ~1 mm high, in m


@pytest.mark.parametrize("path", SCANS, ids=[p.name for p in SCANS])
def test_appendix_b_profile_is_the_before_lines_read_independently(path):
    """The profile of an Appendix B file is its before lines zb_up, zb_btm, as numpy's
    own CSV reader reads them (mm -> m): the header is the first line not a comment."""
    n_comments = next(i for i, line in enumerate(path.read_text().splitlines())
                      if not line.startswith("#"))
    ref = np.genfromtxt(path, delimiter=",", skip_header=n_comments, names=True)
    y, hu, hb = load_profile_csv(path)
    np.testing.assert_allclose(y, ref["y_pos_mm"] * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hu, ref["zb_up_mm"] * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(hb, ref["zb_btm_mm"] * 1e-3, rtol=0, atol=1e-12)


def test_profile_columns_can_be_named_and_errors_are_scan_errors(tmp_path):
    from models.scan import ScanError

    p = tmp_path / "named.csv"
    p.write_text("y_pos_mm,a_mm,b_mm,c_mm\n0,1,2,3\n1,1.5,2.5,3.5\n")
    y, hu, hb = load_profile_csv(p, up="c_mm", btm="a_mm")
    np.testing.assert_allclose([hu, hb], [[3e-3, 3.5e-3], [1e-3, 1.5e-3]], atol=1e-15)
    # three height columns and none named: ambiguous, refused saying what was expected
    with pytest.raises(ProfileError, match=r"named\.csv line 1: expected the columns "
                       r"y_pos_mm,zb_up_mm,zb_btm_mm,za_up_mm,za_btm_mm or y_pos_mm plus two"):
        load_profile_csv(p)
    assert issubclass(ProfileError, ScanError) and issubclass(ProfileError, ValueError)


def test_reach_limits_are_the_datasheet_figures():
    lim = reach_limits()
    assert lim["length_m"] == pytest.approx(45e-3)        # H-824: ±22.5 mm in Y
    assert lim["height_span_m"] == pytest.approx(26e-3)   # P-602 1 mm + H-824 ±12.5 mm in Z
    small = reach_limits(HexapodModel(travel=(1e-3, 5e-3, 1e-3, 0.1, 0.1, 0.1)), PiezoModel())
    assert small == {"length_m": pytest.approx(10e-3), "height_span_m": pytest.approx(3e-3)}


def _write(tmp_path, body, name="p.csv"):
    p = tmp_path / name
    p.write_text("# a profile\ny_pos_mm,zb_up_mm,zb_btm_mm\n" + body)
    return p


@pytest.mark.parametrize("body, line, words", [
    ("0,1,1\n1,nan,1\n", 4, "not a finite number"),
    ("0,1,1\n1,abc,1\n", 4, "is not a number"),
    ("0,1,1\n1,1\n", 4, "2 fields, expected 3 like the header (line 2)"),
    ("0,1,1\n1,,1\n", 4, "no value in column 'zb_up_mm' (expected a number in mm)"),
    ("0,1,1\n2,1,1\n2,1,1\n", 5, "does not increase"),
    ("0,1,1\n2,1,1\n1,1,1\n", 5, "does not increase"),
    # 46 mm > the 45 mm the H-824 can feed; the first line beyond reach is named
    ("0,1,1\n40,1,1\n46,1,1\n50,1,1\n", 5, "longer than the hexapod can feed"),
    # heights spanning 27 mm > 1 mm piezo + 25 mm hexapod Z
    ("0,1,1\n1,10,1\n2,28,1\n", 5, "heights span 27 mm"),
])
def test_bad_rows_are_named(tmp_path, body, line, words):
    p = _write(tmp_path, body)
    with pytest.raises(ProfileError) as err:
        load_profile_csv(p)
    msg = str(err.value)
    assert msg.startswith(f"{p} line {line}:") and words in msg and "\n" not in msg


def test_empty_binary_and_headerless_files_are_refused(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("# only a comment\n")
    with pytest.raises(ProfileError, match="empty.csv: empty \\(expected a header line y_pos_mm"):
        load_profile_csv(empty)
    binary = tmp_path / "bin.csv"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ProfileError, match="bin.csv: not a text"):
        load_profile_csv(binary)
    headerless = tmp_path / "x.csv"
    headerless.write_text("a,b\n1,2\n")
    with pytest.raises(ProfileError, match="x.csv line 1: the header needs a 'y_pos_mm'"):
        load_profile_csv(headerless)
    with pytest.raises(ProfileError, match="needs at least 2 data lines"):
        load_profile_csv(_write(tmp_path, "0,1,1\n", name="one.csv"))
    with pytest.raises(ProfileError, match="missing.csv: cannot read"):
        load_profile_csv(tmp_path / "missing.csv")


def test_at_the_limits_is_accepted_just_beyond_is_not():
    y = np.array([0.0, 45e-3])
    fig = check_reach(y, [0.0, 26e-3], [0.0, 0.0])
    assert fig["length_m"] == pytest.approx(45e-3) and fig["height_span_m"] == pytest.approx(26e-3)
    with pytest.raises(ProfileError, match="sample 2"):
        check_reach([0.0, 45.1e-3], [0, 0], [0, 0])
    with pytest.raises(ProfileError, match="heights span 26.1 mm"):
        check_reach(y, [0.0, 0.0], [0.0, -26.1e-3])


def test_a_scenario_with_an_unreachable_csv_is_refused_before_the_run(tmp_path):
    """diagrams/world.py checks a csv workpiece when the cell is built, before any run."""
    from diagrams.scenario import load_scenario
    from diagrams.world import cell_models

    long = tmp_path / "long.csv"
    long.write_text("y_pos_mm,zb_up_mm,zb_btm_mm\n" +
                    "\n".join(f"{y},1.0,1.0" for y in range(0, 61, 2)) + "\n")
    scenario = load_scenario("teleop_sine", ["workpiece.shape=csv", f"workpiece.csv_path={long}"])
    with pytest.raises(ValueError, match="long.csv"):
        cell_models(scenario)
