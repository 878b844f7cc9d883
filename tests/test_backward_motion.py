"""Tests of models/backward_motion.py (thesis §7.4, §8.5, Figures 8.12-8.16)."""
import numpy as np
import pytest

from models.backward_motion import (
    APPROACH,
    CURVE,
    default_demonstrators,
    find_backward_motions,
    learn_motion,
    make_dataset,
    segment_backward_motion,
    segment_demonstration,
)


@pytest.fixture(scope="module")
def dataset():
    return make_dataset(seed=0)


@pytest.fixture(scope="module")
def segmented(dataset):
    return {d.participant: (d, segment_demonstration(d, surface=dataset.surface))
            for d in dataset.demonstrations}


def test_dataset_is_seeded_and_complete(dataset):
    again = make_dataset(seed=0)
    other = make_dataset(seed=1)
    for a, b in zip(dataset.demonstrations, again.demonstrations):
        assert np.array_equal(a.pose, b.pose) and np.array_equal(a.fn, b.fn)
    assert not np.array_equal(dataset.demonstrations[0].pose[:100],
                              other.demonstrations[0].pose[:100])
    roles = [d.role for d in dataset.demonstrations]
    assert roles.count("expert") == 1 and roles.count("experienced") >= 3
    for d in dataset.demonstrations:
        assert d.pose.shape == (d.t.size, 6) and d.fn.shape == d.t.shape
        assert len(d.loops) == 4
        # thesis §8.5.2: "more than 100 points" per rhythmic motion (200 Hz x >= 0.7 s)
        for lp in d.loops:
            assert (lp.t_end - lp.t_start) * d.sample_rate > 100
    with pytest.raises(ValueError, match="n_experienced"):
        default_demonstrators(2)


def test_backward_motions_found(dataset):
    for d in dataset.demonstrations:
        spans = find_backward_motions(d.t, d.fn)
        assert len(spans) == len(d.loops)
        for (i0, i1), lp in zip(spans, d.loops):
            # the span is the off-contact run plus one contact sample on either side:
            # its ends are the loop's first/last samples to within one sample (5 ms)
            assert abs(d.t[i0] - lp.t_start) <= 1.01 / d.sample_rate
            assert abs(d.t[i1] - lp.t_end) <= 1.01 / d.sample_rate


def test_ellipse_fits_match_truth(segmented):
    for d, motions in segmented.values():
        for m, lp in zip(motions, d.loops):
            # measured <= 16 um centre / 23 um axis error with 30 um noise + 20 um tremor;
            # bound 60 um (2 x the noise sigma)
            assert np.linalg.norm(m.ellipse.center - lp.center) < 6e-5
            assert np.max(np.abs(m.ellipse.semi_axes - lp.semi_axes)) < 6e-5
            # loops cover 60-80 % of their ellipse (theta_s..pi - theta_s)
            true_cov = (lp.theta_end - lp.theta_start) / (2 * np.pi)
            assert abs(m.ellipse.arc_coverage - true_cov) < 0.03


def test_expert_tangential_participants_steep(segmented):
    for name, (d, motions) in segmented.items():
        for m, lp in zip(motions, d.loops):
            # measured within 0.8 deg of the generator's angles; bound 2 deg
            assert abs(m.departure_angle - lp.departure_angle) < np.radians(2)
            assert abs(m.arrival_angle - lp.arrival_angle) < np.radians(2)
            if d.role == "expert":  # Figure 8.16: curve + approach + curve
                assert m.style == "tangential" and m.kinds == (CURVE, APPROACH, CURVE)
            else:  # Figure 8.15: approach + curve
                assert m.style == "steep" and m.kinds == (APPROACH, CURVE)


def test_segment_boundaries_follow_the_rule(segmented):
    for d, motions in segmented.values():
        for m in motions:
            segs = m.segments
            y = m.yz_smooth[:, 0]
            speed = np.max(np.abs(np.diff(y)))  # m per sample: the boundary resolution
            S, G = m.start, m.goal
            # contiguous, covering the motion, vectors sum to the motion's vector
            assert segs[0].i0 == 0 and segs[-1].i1 == m.t.size - 1
            for a, b in zip(segs[:-1], segs[1:]):
                assert a.i1 == b.i0 and np.array_equal(a.goal, b.start)
            np.testing.assert_allclose(sum(s.vector for s in segs), m.vector, atol=1e-15)
            # the last curve starts where the path first reaches the goal's Y
            b2 = segs[-1].i0
            assert abs(y[b2] - G[0]) <= speed and np.all(y[:b2] > G[0])
            if m.style == "tangential":  # the first curve ends back over the start's Y
                b1 = segs[0].i1
                assert abs(y[b1] - S[0]) <= speed and y[:b1].max() > S[0] + 1e-3


def test_expert_touches_down_softer(segmented):
    # §8.5.1: the expert's tangential entry lowers the normal force at touchdown
    peaks = {"expert": [], "experienced": []}
    for d, motions in segmented.values():
        for m in motions:
            i1 = m.record_span[1]
            peaks[d.role].append(d.fn[i1:i1 + 10].max() - 4.0)  # above the 4 N stroke force
    # generator: 300 N/(m/s) x normal speed + 0.1 N noise; measured means 0.85 N vs 1.7-1.9 N
    assert np.mean(peaks["expert"]) < 0.6 * np.mean(peaks["experienced"])


def test_learned_segment_dmps(segmented):
    d, motions = segmented["participant_1"]
    lm = learn_motion(motions[0])
    assert len(lm.segments) == 2
    for ls in lm.segments:
        assert ls.dmp.n_dims == 2
        # reproduction of the smoothed segment: measured RMSE <= 25 um; bound 50 um
        assert np.sqrt(ls.mse) < 5e-5
        _, Y, _, _ = ls.dmp.rollout()
        np.testing.assert_allclose(ls.dmp.goal, ls.segment.goal, atol=1e-15)
        assert np.linalg.norm(Y[0] - ls.segment.start) < 1e-12


def test_bad_input():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        segment_backward_motion(t, np.zeros((100, 3)))
    with pytest.raises(ValueError, match="samples"):
        segment_backward_motion(t[:20], np.zeros((20, 2)))
    with pytest.raises(ValueError, match="equal length"):
        find_backward_motions(t, np.zeros(5))
