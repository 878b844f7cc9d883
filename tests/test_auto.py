"""The automatic process on diagram outputs (issue 7 part 7): the ramp step search on a
wall (Figure 9.3), the layer selection from a 1.20 mm peak (Figure 9.5), the touching
motion's stand-off (§9.3), the force limit (§8.3), the cleaning pass (§8.2), the final
surface against the target line, and safe stops on an injected F/T saturation and a
hexapod refusal. Small workpieces (4 mm, the wall beyond the tool's reach from P_start so the start
touch lands on the base) and a 20 um grid keep the runs short."""
import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.auto import build_auto, last_pass_force, state_spans
from diagrams.scenario import AutoDeburr, load_scenario
from models.layers import RAMP_STEP, STANDOFF
from models.supervisor_logic import CODE

pytestmark = pytest.mark.slow


def wall_scenario(tmp, height_mm, name="wall", length_mm=4.0, wall_at_mm=2.8, **ctrl):
    y = np.arange(0.0, length_mm + 1e-9, 0.02)
    h = np.where(y < wall_at_mm, 1.0, 1.0 + height_mm)
    path = tmp / f"{name}.csv"
    path.write_text("y_pos_mm,h_up_mm,h_btm_mm\n" + "\n".join(
        f"{a:.3f},{b:.4f},{b:.4f}" for a, b in zip(y, h)) + "\n")
    sc = load_scenario("auto_sine_zigzag")
    wp = dataclasses.replace(sc.workpiece, shape="csv", csv_path=str(path), grid_um=20.0)
    c = AutoDeburr(**{"process": "layers", "depth_of_cut_um": 50.0, "travel_clearance_mm": 0.5,
                      "last_layer_um": 0.0, **ctrl})
    pr = dataclasses.replace(sc.process, start_y_mm=0.5, gap_um=300.0)
    return dataclasses.replace(sc, name=name, workpiece=wp, process=pr, controller=c,
                               duration_s=1500.0)


def simulate(sc, until=None, chunk=1.0, library="default"):
    a = build_auto(sc, library=library)
    sim = Simulator(a.diagram)
    ctx = sim.get_mutable_context()
    a.seed(ctx, sc)
    sim.Initialize()
    while ctx.get_time() < sc.duration_s and not a.finished(ctx):
        sim.AdvanceTo(ctx.get_time() + chunk)
        if until is not None and until(a.memory(ctx)):
            break
    series = {}
    for n, (lg, _u) in a.loggers.items():
        log = lg.FindLog(ctx)
        series[n] = (log.sample_times().copy(), log.data().copy().T)
    return a, ctx, series


@pytest.fixture(scope="module")
def peak_run(tmp_path_factory):
    """A 1.25 mm wall 50 um above the target: the search climbs it to a 1.20 mm peak."""
    sc = wall_scenario(tmp_path_factory.mktemp("peak"), 1.25, name="peak")
    return simulate(sc, until=lambda m: bool(m.selected) or m.state == "LAYER_SELECT")


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("small")
    out = {}
    for clean in (True, False):
        sc = wall_scenario(tmp, 0.3, name=f"small_clean{int(clean)}", cleaning_pass=clean)
        out[clean] = simulate(sc)
    return out


def test_ramp_step_search_climbs_the_wall(peak_run):
    a, ctx, series = peak_run
    m = a.memory(ctx)
    ev = m.events
    assert len(ev) == 8  # §9.5: "step ramp search will perform 8 steps" for z + 1.20 mm
    z = np.array([e.z for e in ev])
    assert np.allclose(np.diff(z), RAMP_STEP, atol=1e-9)  # one step up each
    assert z[0] == pytest.approx(m.z_target, abs=1e-9)
    # every excessive force met at the wall's face: the tool's circle reaches 2.8 mm
    y = np.array([e.y for e in ev])
    assert np.all(y < 2.8e-3) and np.all(y > 2.8e-3 - 2e-3)
    # each step commanded one step back and one up (hexapod.pose_command)
    tc, cmd = series["hexapod.pose_command"]
    ty = a.plan.tool_offset[0]
    for e in ev:
        back = np.isclose(cmd[:, 1] + ty, e.y - RAMP_STEP, atol=1e-7) & np.isclose(
            cmd[:, 2], e.z + RAMP_STEP, atol=1e-7)
        assert back.any()


def test_layer_selection_from_a_1_20_mm_peak(peak_run):
    a, ctx, _ = peak_run
    m = a.memory(ctx)
    assert m.peak == pytest.approx(1.20e-3, abs=1e-9)
    assert np.allclose(np.array(m.selected) * 1e6, [450, 450, 300])


def test_touching_motion_starts_100um_short_and_moves_parallel(peak_run):
    a, ctx, series = peak_run
    spans = [s for s in state_spans(series) if s[2] == "TOUCHING"]
    assert spans
    t0, t1, _ = spans[0]
    tp, pose = series["hexapod.pose_measured"]
    td, f = series["display.forces"]
    sel = (tp >= t0) & (tp <= t1)
    z = pose[sel, 2]
    assert np.ptp(z) < 1e-7  # parallel to the target line
    y = pose[sel, 1]
    assert y[-1] - y[0] >= STANDOFF - 5e-6  # at least the stand-off travelled before contact
    assert f[(td >= t0) & (td < t1 - 0.005), 0].max() < a.plan.touch_force


def test_force_never_above_the_limit(peak_run, small_runs):
    for a, ctx, series in [peak_run] + list(small_runs.values()):
        m = a.memory(ctx)
        assert m.max_force_over_limit <= 1.0, a.diagram.get_name()
        td, f = series["display.forces"]
        cap = max(a.plan.limit(d) for d in a.plan.layer_sizes)
        fr = np.hypot(f[:, 0], f[:, 1])
        assert fr.max() <= cap
        # the logged limit (at the depth of cut met) holds at every cutting tick; the
        # supervisor reacts one tick after the force it sees, so the limit of the tick
        # before counts too
        tl, lim = series["supervisor.force_limit"]
        lim = np.maximum(lim[:, 0], np.r_[lim[0, 0], lim[:-1, 0]])
        for t0, t1, name in state_spans(series):
            if name in ("SEARCH", "GRIND", "CLEANING"):
                sel = (td > t0) & (td < t1) & (lim > 0)
                assert np.all(fr[sel] <= lim[sel]), (name, t0)


def test_small_wall_completes_on_the_target_line(small_runs):
    a, ctx, series = small_runs[True]
    m = a.memory(ctx)
    assert m.state == "DONE", m.reason
    s = a.summary(ctx, series)
    assert s["outcome"] == "completed" and s["collisions"] == 0
    # every cell ground along the passes lies within [-20, +70] um of the target line:
    # the tool deflection leaves up to the Table 8.1 form errors (57-66.5 um) above it
    # every cell ground along the passes lies within what the forces explain: above the
    # target by at most the btm line's deflection plus the structural loop's give at the
    # last pass's largest force (the material a deflected tool leaves, §7.1), below it by
    # at most the piezo's compression under the largest cutting force (the E-610 servo
    # overshoots as the load drops)
    dev = s["surface_vs_target"]
    mod = a.cell.models
    f_last = last_pass_force(series)
    assert 1.0 < f_last < a.plan.limit(a.plan.layer_sizes[0])
    _, dz_btm, _, _ = mod.tool.deflection(f_last, f_last / 3)
    above = dz_btm + f_last / mod.contact_stiffness
    # any earlier pass may have dug below the line as its load dropped: the largest
    # cutting force bounds it
    td, fd = series["display.forces"]
    cut = np.zeros(td.size, bool)
    for t0, t1, name in state_spans(series):
        if name in ("SEARCH", "GRIND", "CLEANING"):
            cut |= (td >= t0) & (td <= t1)
    below = float(fd[cut, 0].max()) / mod.piezo.stiffness
    assert 0.0 < dev["max_above_um"] <= above * 1e6, (dev, above)
    assert dev["max_below_um"] <= below * 1e6, (dev, below)
    assert dev["mean_um"] > 0.0  # on the whole the deflected tool leaves material
    assert s["layers_um"][0] == 300.0 and s["feed_rates_mm_per_s"][0] == pytest.approx(0.2)


def test_cleaning_pass_lowers_the_form_error(small_runs):
    # §8.2: the cleaning pass lowers the form error (h_btm - h_up) and brings the surface
    # toward the target line; compared on the cells both runs ground, at the surface's own
    # 20 um resolution (the 9-point scan of a 4 mm piece rounds to 1 um and samples the
    # same few cells in both)
    out = {}
    for clean, (a, ctx, series) in small_runs.items():
        assert a.memory(ctx).state == "DONE"
        surf, before = a.surface(ctx), a.initial_surface
        out[clean] = (surf.heights, (surf.heights < before.heights - 1e-9).all(axis=0),
                      a.summary(ctx, series)["surface_vs_target"])
    both = out[True][1] & out[False][1]
    assert both.sum() >= 50
    fe = {k: np.abs(h[1] - h[0])[both].max() for k, (h, _, _) in out.items()}
    # measured 43 against 61 um (30 % lower); at least 10 % asked: more than the 3-9 % a
    # cleaning pass gives on the flat chapter-8 pieces, less than the thesis's 39-72 %
    assert fe[True] < 0.9 * fe[False], fe
    assert out[True][2]["max_above_um"] < out[False][2]["max_above_um"]
    assert out[True][2]["mean_um"] < out[False][2]["mean_um"]


def test_safe_stop_on_hexapod_refusal(tmp_path):
    # P_end beyond the H-824's +-22.5 mm Y travel: refused while travelling there
    sc = wall_scenario(tmp_path, 0.3, end_y_mm=40.0)
    a, ctx, series = simulate(sc, library=None)
    m = a.memory(ctx)
    assert m.state == "SAFE_STOP" and "hexapod refused" in m.reason
    tp, code = series["supervisor.state"]
    assert code[-1, 0] == CODE["SAFE_STOP"]
    tv, volt = series["piezo.command_voltage"]
    assert volt[-1, 0] == 0.0  # piezo home


def test_safe_stop_on_ft_saturation(tmp_path, monkeypatch):
    # a sensor whose X/Y range (4 N) the first cut exceeds: ATI status "saturated"
    import diagrams.world as world
    from models.ft_sensor import FtSensorModel

    real = world.FtSensorModel
    monkeypatch.setattr(world, "FtSensorModel",
                        lambda **kw: real(**{**kw, "force_range_xy": 4.0}))
    assert FtSensorModel is real
    sc = wall_scenario(tmp_path, 0.3)
    a, ctx, series = simulate(sc, library=None)
    m = a.memory(ctx)
    assert m.state == "SAFE_STOP" and "F/T sensor saturated" in m.reason
    ts, st = series["ft_sensor.status"]
    assert st[:, 0].max() == 1.0


def test_layer_feed_comes_from_the_network_and_paces_the_cut(tmp_path):
    # §9.5: with a desired load the feed network picks each layer's feed (0.2-0.6 mm/s,
    # §8.4); the supervisor paces the cut at it, the search stays at the set feed
    from models.feed_rate_network import FeedRateNetworks

    sc = wall_scenario(tmp_path, 0.3, name="feed", load_percent=20.0)
    a, ctx, series = simulate(sc, library=None,
                              until=lambda m: m.passes >= 2 and m.state != "GRIND")
    m = a.memory(ctx)
    want = FeedRateNetworks.load_default().feed_rate(20.0, m.layers[0], 30000.0)
    assert 0.2e-3 < want < 0.6e-3  # inside the range: the network decides, no clip
    assert m.feeds[0] == pytest.approx(0.2e-3) and m.feeds[1] == pytest.approx(want)
    assert a.cell.models.hexapod.max_velocity == pytest.approx(1e-3)  # VLS: the H-824's top
    tp, pose = series["hexapod.pose_measured"]
    for name, feed in (("SEARCH", 0.2e-3), ("GRIND", want)):
        t0, t1, _ = next(s for s in state_spans(series) if s[2] == name)
        sel = (tp > t0 + 0.2) & (tp < min(t1, t0 + 2.0) - 0.2)
        v = np.diff(pose[sel, 1]) / np.diff(tp[sel])
        # the hexapod (1 mm/s) follows the paced command within a tick, so the median speed
        # is the feed; 2 % leaves room for the 1 ms log's sampling of 0.2-0.6 um steps
        assert np.median(v) == pytest.approx(feed, rel=0.02), name
