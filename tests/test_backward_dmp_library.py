"""Tests of models/backward_dmp_library.py (thesis §8.5.3, Figure 8.17)."""
import numpy as np
import pytest

from models.backward_dmp_library import BackwardDMPLibrary, NoFeasiblePathError
from models.backward_motion import APPROACH, CURVE
from models.dmp_database import DMPDatabase

# A §9.2-like request: from a peak found by the ramp search back and down to a new start
START = np.array([0.030, 0.0012])  # m
GOAL = np.array([0.018, 0.0003])  # m
WIDE_Y, WIDE_Z = (0.0, 0.045), (-0.001, 0.012)  # m


@pytest.fixture(scope="module")
def library():
    return BackwardDMPLibrary.from_dataset(seed=0)


def test_library_from_dataset(library):
    assert len(library) == 16  # 4 people x 4 backward motions
    for e in library.entries:
        assert e.kinds == ((CURVE, APPROACH, CURVE) if e.role == "expert" else (APPROACH, CURVE))
        pts = e.points
        for j, s in enumerate(e.segments):  # single-demo chains are contiguous
            np.testing.assert_allclose(pts[j], s.start, atol=1e-15)
            np.testing.assert_allclose(pts[j + 1], s.goal, atol=1e-15)
        # loops of 10-16 mm chords (generator), lengths from the smoothed path
        assert 9e-3 < e.length < 17e-3


def test_closest_length_is_used(library):
    L = np.linalg.norm(GOAL - START)
    ranked = library.ranked(START, GOAL)
    diffs = [d for _, d in ranked]
    assert diffs == sorted(diffs)
    best = min(library.entries, key=lambda e: abs(e.length - L))
    path = library.generate(START, GOAL, WIDE_Y, WIDE_Z, dt=1e-3)
    assert path.entry_id == best.entry_id == ranked[0][0].entry_id and path.tried == ()
    # the similarity transform hardly scales the closest entry (|dL| / L)
    assert abs(path.scale - 1) == pytest.approx(ranked[0][1] / best.length, rel=1e-9)


def test_goal_reached_and_inside_box(library):
    path = library.generate(START, GOAL, WIDE_Y, WIDE_Z, dt=1e-3)
    assert np.array_equal(path.yz[0], START)
    # 2 tau of settling on the last segment: measured goal errors 0.05-0.3 um; bound 1 um
    assert path.goal_error < 1e-6
    assert np.linalg.norm(path.yz[-1] - GOAL) == pytest.approx(path.goal_error)
    assert np.all(path.yz[:, 0] >= WIDE_Y[0]) and np.all(path.yz[:, 0] <= WIDE_Y[1])
    assert np.all(path.yz[:, 1] >= WIDE_Z[0]) and np.all(path.yz[:, 1] <= WIDE_Z[1])
    np.testing.assert_allclose(np.diff(path.t), 1e-3, rtol=1e-9)
    assert len(path.boundaries) == len(path.kinds) and path.boundaries[0] == 0
    # the path is continuous: no step between samples larger than v_max dt (50 mm/s)
    assert np.max(np.linalg.norm(np.diff(path.yz, axis=0), axis=1)) < 0.05 * 1e-3
    # the loop goes over the workpiece (it rises several mm above both ends)
    assert path.yz[:, 1].max() > max(START[1], GOAL[1]) + 3e-3


def test_range_fallback(library):
    ranked = [e for e, _ in library.ranked(START, GOAL)]
    zmax = [library.render(e, START, GOAL)[1][:, 1].max() for e in ranked]
    # constructed: a ceiling just below the closest entry's highest point
    z_hi = zmax[0] - 1e-5
    expected = next(e for e, z in zip(ranked, zmax) if z <= z_hi)
    path = library.generate(START, GOAL, WIDE_Y, (WIDE_Z[0], z_hi))
    assert path.entry_id == expected.entry_id != ranked[0].entry_id
    assert path.tried[0][0] == ranked[0].entry_id
    assert all("leaves the allowed range" in r for _, r in path.tried)
    assert path.yz[:, 1].max() <= z_hi + 1e-9


def test_no_entry_fits(library):
    with pytest.raises(NoFeasiblePathError, match="no library entry") as exc:
        library.generate(START, GOAL, WIDE_Y, (WIDE_Z[0], 2e-3))  # 2 mm ceiling: too low
    assert "16 tried" in str(exc.value)
    # a forward request would mirror goal-scaled segment dimensions: all rejected
    with pytest.raises(NoFeasiblePathError, match="reverses"):
        library.generate(GOAL, START, WIDE_Y, WIDE_Z)


def test_bad_requests(library):
    with pytest.raises(ValueError, match="start_yz"):
        library.generate([0.05, 0.0], GOAL, WIDE_Y, WIDE_Z)  # outside the Y range
    with pytest.raises(ValueError, match="different"):
        library.generate(START, START, WIDE_Y, WIDE_Z)
    with pytest.raises(ValueError, match="y_range"):
        library.generate(START, GOAL, (0.04, 0.0), WIDE_Z)
    with pytest.raises(ValueError, match="goal_yz"):
        library.generate(START, [np.nan, 0.0], WIDE_Y, WIDE_Z)
    with pytest.raises(ValueError, match="dt"):
        library.generate(START, GOAL, WIDE_Y, WIDE_Z, dt=0.0)


def test_save_and_load_through_database(library, tmp_path):
    path = tmp_path / "backward.sqlite"
    with DMPDatabase(path) as db:
        ids = library.save(db, seed=0)
        assert sum(len(v) for v in ids.values()) == 4 * 3 + 12 * 2  # segments stored
    with DMPDatabase(path) as db:
        loaded = BackwardDMPLibrary.load(db)
        assert len(BackwardDMPLibrary.load(db, participant="expert")) == 4
    assert sorted(e.entry_id for e in loaded.entries) == sorted(e.entry_id for e in library.entries)
    a = library.generate(START, GOAL, WIDE_Y, WIDE_Z)
    b = loaded.generate(START, GOAL, WIDE_Y, WIDE_Z)
    assert a.entry_id == b.entry_id
    # same DMP parameters; dmp.py's own from_dict round-off is ~1e-14 relative
    np.testing.assert_allclose(b.yz, a.yz, rtol=0, atol=1e-12)


def test_combinations_increase_solutions(library):
    combined = BackwardDMPLibrary.from_entries(library.entries, combine=True)
    # 4^3 expert chains + 12^2 participant chains (3 participants pool their motions)
    assert len(combined) == 4**3 + 12**2
    mixed = [e for e in combined.entries if e.is_combination]
    assert all("+" in e.entry_id for e in mixed)
    path = combined.generate(START, GOAL, WIDE_Y, WIDE_Z)
    L = np.linalg.norm(GOAL - START)
    # the best of 208 chains is at least as close in length as the best of 16
    assert abs(combined.entry(path.entry_id).length - L) <= library.ranked(START, GOAL)[0][1]
    assert path.goal_error < 1e-6
