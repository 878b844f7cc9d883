"""Two-line surface and removal (models/surface.py)."""
import math

import numpy as np
import pytest

from kernel_reference import cut_reference
from models.surface import (CONTACT_BAND, R_TOOL, CircleCutter, TwoLineSurface, cut_kernel,
                            load_appendix_b)

R = R_TOOL


def test_grid_is_fine_enough():
    # Chord error of the 2 mm circle over one 10 µm cell: dy²/(8r) = 6.25 nm.
    s = TwoLineSurface.flat(1e-3)
    assert s.dy**2 / (8 * R) == pytest.approx(6.25e-9)


def test_fast_kernel_matches_reference_on_random_surfaces():
    rng = np.random.default_rng(42)
    for trial in range(40):
        y = np.arange(800) * 1e-5
        base = 1e-3 + 2e-4 * np.sin(2 * np.pi * y / rng.uniform(1e-3, 8e-3))
        h = np.stack([base, base + rng.uniform(-5e-5, 5e-5)]) + rng.normal(0, 3e-6, (2, 800))
        yc = rng.uniform(0.5e-3, 7.5e-3)
        zc = h.max() - rng.uniform(-5e-5, 4e-4)
        args = (yc, zc + rng.uniform(0, 3e-5), yc - rng.uniform(0, 3e-5), zc + rng.uniform(2e-5, 8e-5))
        h_fast, h_ref = h.copy(), h.copy()
        fast = CircleCutter(800, 1e-5, 0.0, R).cut(h_fast, *args, h.max())
        ref = cut_reference(h_ref, y, R, *args)
        # Circle table rounds yc to dy/200 = 0.05 µm: height error <= slope * 0.025 µm.
        assert np.allclose(fast[:2], ref[:2], atol=6e-8), trial
        assert fast[2] == pytest.approx(ref[2], rel=1e-3, abs=2e-12)
        assert np.abs(h_fast - h_ref).max() < 6e-8


def test_no_contact_is_exactly_zero_and_leaves_surface():
    s = TwoLineSurface.flat(5e-3, 1e-3)
    h0 = s.heights.copy()
    # Hovering within the contact band (1 µm < CONTACT_BAND) and far above.
    for gap in (0.5 * CONTACT_BAND, 1e-4):
        assert s.cut(2e-3, 1e-3 + gap, 2e-3, 1e-3 + gap) == (0.0, 0.0, 0.0)
    assert np.array_equal(s.heights, h0)


def test_plunge_depth_and_segment_area():
    s = TwoLineSurface.flat(6e-3, 1e-3)
    view = s.heights
    d = 200e-6
    d_up, d_btm, area = s.cut(3e-3, 1e-3 - d, 3e-3, 1e-3 - d / 2)
    assert s.heights is view  # clipped in place, no copy of the field
    assert d_up == pytest.approx(d, abs=1e-9) and d_btm == pytest.approx(d / 2, abs=1e-9)

    def segment(dd):  # circular segment area (geometry)
        return R * R * math.acos((R - dd) / R) - (R - dd) * math.sqrt(2 * R * dd - dd * dd)
    # Riemann sum on a 10 µm grid: error ~ dy * d per line.
    assert area == pytest.approx(segment(d) + segment(d / 2), abs=2 * 1e-5 * d)
    assert s.h_up.min() == pytest.approx(1e-3 - d, abs=1e-9)


def test_depth_grows_continuously_when_entering_a_wall():
    s = TwoLineSurface.flat(4e-3, 1e-3)
    depths = []
    for yc in np.linspace(-0.9e-3, 0.1e-3, 400):
        depths.append(s.cut(yc, 0.85e-3, yc, 0.85e-3)[0])
    depths = np.array(depths)
    assert depths[0] == 0.0 and depths[-1] == pytest.approx(150e-6, abs=1e-9)
    assert np.max(np.diff(depths)) < 5e-6  # no jump: 2.5 µm of travel per sample


def test_steady_feed_depth_has_no_grid_ripple():
    s = TwoLineSurface.flat(4e-3, 1e-3)
    out = [s.cut(1e-3 + k * 2e-7, 0.85e-3, 1e-3 + k * 2e-7, 0.85e-3) for k in range(300)]
    d = np.array(out)[1:, 0]
    # The uncut neighbour cell counts: depth = 150 µm minus the circle height at the nearest cell (<= 25 nm).
    assert np.all(np.abs(d - 150e-6) < 3e-8)


def test_shapes():
    s = TwoLineSurface.sinusoidal()
    assert s.n == 2001 and s.y_end == pytest.approx(20e-3)
    assert s.h_up.max() == pytest.approx(1.2e-3, abs=1e-9) and np.array_equal(s.h_up, s.h_btm)
    f = TwoLineSurface.flat(1e-3, 0.5e-3)
    assert np.all(f.heights == 0.5e-3) and f.n == 101


@pytest.mark.parametrize("fig", [1, 2, 3])
def test_appendix_b_pchip_passes_through_samples_without_overshoot(fig):
    scan = load_appendix_b(fig)
    s = TwoLineSurface.from_appendix_b(fig)
    hu, hb = s.resample_at(scan["y"])
    assert np.allclose(hu, scan["zb_up"], atol=1e-12) and np.allclose(hb, scan["zb_btm"], atol=1e-12)
    # PCHIP keeps peaks where they are: no value above the largest sample.
    assert s.h_up.max() <= scan["zb_up"].max() + 1e-12
    assert s.h_btm.min() >= scan["zb_btm"].min() - 1e-12


def test_from_csv_formats_and_errors(tmp_path):
    p = tmp_path / "mm.csv"
    p.write_text("# comment\ny_pos_mm,a_mm,b_mm\n0,1.0,1.1\n1,1.2,1.3\n2,1.0,1.0\n")
    s = TwoLineSurface.from_csv(p)
    assert s.y_end == pytest.approx(2e-3) and s.resample_at([1e-3])[1, 0] == pytest.approx(1.3e-3)
    # up/btm pick the columns (here swapped)
    assert TwoLineSurface.from_csv(p, up="b_mm", btm="a_mm").resample_at([1e-3])[0, 0] == \
        pytest.approx(1.3e-3)
    # read by models.scan.read_scan: one line naming the file and line and what was expected
    bad = tmp_path / "bad.csv"
    bad.write_text("y_m,h_up_m,h_btm_m\n0,0.001,0.001\n0.001,0.002,0.002\n")
    with pytest.raises(ValueError, match=r"bad\.csv line 1: the header needs a 'y_pos_mm'"):
        TwoLineSurface.from_csv(bad)
    nan = tmp_path / "nan.csv"
    nan.write_text("y_pos_mm,u_mm,b_mm\n0,1,x\n")
    with pytest.raises(ValueError, match=r"nan\.csv line 2: b_mm = 'x' is not a number"):
        TwoLineSurface.from_csv(nan)
    one = tmp_path / "one.csv"
    one.write_text("y_pos_mm,u_mm,b_mm\n0,1,1\n")
    with pytest.raises(ValueError, match=r"one\.csv: needs at least 2 data lines"):
        TwoLineSurface.from_csv(one)
    with pytest.raises(ValueError, match=r"mm\.csv line 2: height column 'c_mm' missing"):
        TwoLineSurface.from_csv(p, btm="c_mm")


def test_table_reader_names_file_and_line(tmp_path):
    """read_csv_columns (the thesis tables) shares read_scan's lexer: comments skipped,
    errors name the file's own line."""
    from models.surface import read_csv_columns

    t = tmp_path / "t.csv"
    t.write_text("# table\nexp_no,f_N\n1,2.5\n\n2,3.5\n")
    cols = read_csv_columns(t)
    assert list(cols) == ["exp_no", "f_N"] and cols["f_N"].tolist() == [2.5, 3.5]
    t.write_text("# table\nexp_no,f_N\n1,2.5\n2,x\n")
    with pytest.raises(ValueError, match=r"t\.csv line 4: f_N = 'x' is not a number"):
        read_csv_columns(t)
    t.write_text("exp_no,f_N\n1\n")
    with pytest.raises(ValueError, match=r"t\.csv line 2: 1 fields, expected 2"):
        read_csv_columns(t)


def test_resample_and_constructor_validation():
    s = TwoLineSurface.flat(1e-3)
    with pytest.raises(ValueError, match="y_positions"):
        s.resample_at([2e-3])
    with pytest.raises(ValueError, match="shape"):
        TwoLineSurface(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="dy"):
        TwoLineSurface.flat(1e-3, dy=0.0)
    v = s.flat_vector()
    assert np.array_equal(TwoLineSurface.from_flat_vector(v).heights, s.heights)


def test_compiled_kernel_matches_its_python_form():
    # cut_kernel compiled vs cut_kernel.py_func: same depths, interference and surface.
    rng = np.random.default_rng(7)
    for trial in range(200):
        y = np.arange(600) * 1e-5
        base = 1e-3 + 2e-4 * np.sin(2 * np.pi * y / rng.uniform(1e-3, 8e-3))
        h = np.stack([base, base + rng.uniform(-5e-5, 5e-5)]) + rng.normal(0, 3e-6, (2, 600))
        yc = rng.uniform(-2.5e-3, 8.5e-3)  # also near and beyond the ends of the grid
        zc = h.max() - rng.uniform(-5e-5, 4e-4)
        args = (yc, zc + rng.uniform(0, 3e-5), yc - rng.uniform(-3e-5, 3e-5),
                zc + rng.uniform(-2e-5, 8e-5), h.max())
        grid = CircleCutter(600, 1e-5, 0.0, R).kernel_args()
        for probe in (True, False):
            h1, h2 = h.copy(), h.copy()
            r1 = cut_kernel(h1, *grid, *args, probe)
            r2 = cut_kernel.py_func(h2, *grid, *args, probe)
            np.testing.assert_allclose(r1, r2, rtol=1e-12, atol=1e-24, err_msg=str(trial))
            assert np.array_equal(h1, h2)
