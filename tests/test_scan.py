"""Appendix B scans and the form-error report (thesis §10.2, App. B; models/scan.py)."""
import json

import numpy as np
import pytest

from diagrams.cli import main
from diagrams.profiles import ProfileError
from diagrams.scan_report import profile_override, scan_report
from models.form_error import appendix_b_form_error
from models.scan import Scan, ScanError, read_scan, scan_from_surface, write_scan
from models.surface import DATA, APPENDIX_B_FILES, TwoLineSurface


@pytest.mark.parametrize("fig", [1, 2, 3])
def test_appendix_b_files_read_as_31_positions(fig):
    scan = read_scan(DATA / APPENDIX_B_FILES[fig])
    assert scan.n == 31
    np.testing.assert_allclose(scan.y, np.arange(31) * 0.5e-3, atol=1e-12)
    ref = appendix_b_form_error(fig, "after")
    got = scan.form_error("after")
    assert got.max == pytest.approx(ref.max) and got.var == pytest.approx(ref.var)


def test_scan_report_values_b1():
    """B.1 after: e = za_btm - za_up ranges 5..16 µm (hand-checked rows: 0.009 at 0 mm,
    0.016 at 1 mm); mean 11.68 µm, variance 5.38 µm²."""
    r = scan_report(DATA / APPENDIX_B_FILES[1])
    assert r["n"] == 31 and r["max_um"] == pytest.approx(16.0, abs=1e-6)
    assert r["mean_um"] == pytest.approx(11.677, abs=1e-3)
    assert r["var_um2"] == pytest.approx(5.38, abs=0.01)


def test_write_read_round_trip(tmp_path):
    y = np.arange(31) * 0.5e-3
    after = np.stack([1e-3 + 1e-6 * np.arange(31), 1.01e-3 + 2e-6 * np.arange(31)])
    write_scan(tmp_path / "s.csv", Scan(y, after, after + 1e-4), comment="test")
    back = read_scan(tmp_path / "s.csv")
    np.testing.assert_allclose(back.after, after, atol=5e-10)
    np.testing.assert_allclose(back.before, after + 1e-4, atol=5e-10)


def test_read_scan_keeps_file_lines_and_takes_named_columns(tmp_path):
    """Each position keeps its file line (comments and blank lines counted); ``up``/``btm``
    read two named columns as a single profile; ``profile`` is the before lines of an
    Appendix B file and the lines read of a profile."""
    p = tmp_path / "s.csv"
    p.write_text("# c\ny_pos_mm,zb_up_mm,zb_btm_mm,za_up_mm,za_btm_mm\n0,1,2,3,4\n\n"
                 "# gap\n0.5,1.1,2.1,3.1,4.1\n")
    scan = read_scan(p)
    assert scan.lines == (3, 6) and scan.n == 2
    np.testing.assert_allclose(scan.profile, [[1e-3, 1.1e-3], [2e-3, 2.1e-3]], atol=1e-15)
    one = read_scan(p, up="za_btm_mm", btm="zb_up_mm")
    assert one.before is None and one.lines == (3, 6)
    np.testing.assert_allclose(one.profile, [[4e-3, 4.1e-3], [1e-3, 1.1e-3]], atol=1e-15)
    with pytest.raises(ScanError, match=r"s\.csv line 2: height column 'x_mm' missing"):
        read_scan(p, up="x_mm")
    with pytest.raises(ScanError, match=r"s\.csv: needs at least 3 data lines .*has 2"):
        read_scan(p, min_rows=3)
    with pytest.raises(ValueError, match="one per position"):
        Scan(scan.y, scan.after, lines=(3,))


def test_scan_from_surface_samples_and_rounds():
    """A surface with a 20 µm step between the lines and a linear slope: the scan reads
    both at the 31 positions, rounded to the 1 µm of Appendix B."""
    s = TwoLineSurface.flat(20e-3, 1e-3)
    h = s.heights.copy()
    h[0] += 0.01 * s.y  # 10 µm per mm
    h[1] = h[0] + 20.3e-6
    s.set_heights(h)
    scan = scan_from_surface(s, 2e-3)
    np.testing.assert_allclose(scan.y, 2e-3 + 0.5e-3 * np.arange(31))
    np.testing.assert_allclose(scan.after[0], np.round((1e-3 + 0.01 * scan.y) / 1e-6) * 1e-6, atol=1e-12)
    fe = scan.form_error()
    assert fe.mean == pytest.approx(20e-6, abs=1.01e-6) and fe.n == 31


def test_line_scatter_needs_rng_and_is_seeded():
    s = TwoLineSurface.flat(20e-3, 1e-3)
    with pytest.raises(ValueError, match="rng"):
        scan_from_surface(s, 0.0, line_scatter_m=3e-6)
    a = scan_from_surface(s, 0.0, line_scatter_m=3e-6, rng=np.random.default_rng(4), resolution_m=0)
    b = scan_from_surface(s, 0.0, line_scatter_m=3e-6, rng=np.random.default_rng(4), resolution_m=0)
    np.testing.assert_array_equal(a.after, b.after)
    # the scatter is antisymmetric: the mean of the two lines is untouched
    np.testing.assert_allclose(a.after.mean(axis=0), 1e-3, atol=1e-15)


@pytest.mark.parametrize("text, where", [
    ("", "empty"),
    ("y_pos_mm,a_mm,b_mm\n", r"needs at least 1 data line after the header \(line 1\), has 0"),
    ("y_pos_mm,a_mm,b_mm,c_mm\n0,1,1,1\n", "line 1: expected the columns y_pos_mm,zb_up_mm"),
    ("y_pos_mm,a_mm,b_mm\n0,1,\n", "line 2: no value in column 'b_mm'"),
    ("y_pos_mm,a_mm,b_mm\n0,1,1\n0.5,nan,1\n", "line 3"),
    ("y_pos_mm,a_mm,b_mm\n0,1,1\n0,1,1\n", "line 3: y_pos_mm = 0 does not increase"),
    ("y_pos_mm,a_mm,b_mm\n0,1,1\n0.5,1\n", r"bad.csv line 3: 2 fields, expected 3 like the header \(line 1\)"),
    ("# c\ny_pos_mm,a_mm,b_mm\n0,1,x\n", "line 3: b_mm = 'x' is not a number"),
    ("y_pos_mm,a_mm,b_mm\n0,1,inf\n", "line 2: b_mm = 'inf' is not a finite number"),
    ("y,a_mm,b_mm\n0,1,1\n", "y_pos_mm"),
])
def test_bad_scan_files_are_refused_naming_file_and_line(tmp_path, text, where, capsys):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ScanError, match=where):
        read_scan(p)
    assert main(["scan-report", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.csv" in err


def test_scan_report_cli_strict_json(capsys):
    assert main(["scan-report", str(DATA / APPENDIX_B_FILES[3]), "--json"]) == 0
    r = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(c))
    assert r["n"] == 31 and r["var_um2"] == pytest.approx(44.41, abs=0.01)
    assert r["before"]["n"] == 31


def test_profile_override_and_its_checks(tmp_path):
    from diagrams.scenario import load_scenario

    p = tmp_path / "prof.csv"
    p.write_text("y_pos_mm,up_mm,btm_mm\n0,1.0,1.01\n5,1.2,1.21\n12,1.1,1.11\n")
    s = profile_override(load_scenario("teleop_sine"), p)
    assert s.workpiece.shape == "csv" and s.workpiece.length_mm == pytest.approx(12.0)
    surf = TwoLineSurface.from_csv(s.workpiece.csv_path)
    assert surf.h_btm[0] - surf.h_up[0] == pytest.approx(10e-6)
    p.write_text("y_pos_mm,up_mm,btm_mm\n0,1.0,1.01\n5,nan,1.21\n")
    with pytest.raises(ProfileError, match="prof.csv.*line 3"):
        profile_override(load_scenario("teleop_sine"), p)


def test_run_takes_a_profile_from_a_csv(tmp_path, capsys):
    """`deburr run SCENARIO --profile FILE.csv` runs any scenario on the CSV's profile,
    and a bad profile is refused before the run (exit 2, one line naming the file)."""
    from diagrams.cli import main

    good = tmp_path / "profile.csv"
    good.write_text("y_pos_mm,zb_up_mm,zb_btm_mm\n" +
                    "\n".join(f"{0.5 * i},{1.0 + 0.01 * i},{1.0 + 0.01 * i}" for i in range(31)) + "\n")
    out = tmp_path / "run"
    code = main(["run", "teleop_sine", "--profile", str(good), "--duration", "0.5", "--out", str(out),
                 "--quiet", "--json"])
    assert code == 0
    import yaml
    as_run = yaml.safe_load((out / "scenario.yaml").read_text().replace("!Teleop", ""))
    assert as_run["workpiece"]["shape"] == "csv" and as_run["workpiece"]["length_mm"] == 15.0
    bad = tmp_path / "bad.csv"
    bad.write_text("y_pos_mm,zb_up_mm,zb_btm_mm\n0,1,1\n0.5,nan,1\n")
    capsys.readouterr()
    assert main(["run", "teleop_sine", "--profile", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.csv" in err and len(err.splitlines()) == 1
