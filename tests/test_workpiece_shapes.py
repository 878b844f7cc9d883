"""Every built-in workpiece shape, and a user CSV, runs in the teleop cell."""

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from diagrams.scenario import load_scenario
from diagrams.teleop import build_teleop
from models.force_metrics import first_contact_time


def _first_contact(overrides, seconds=2.0):
    scenario = load_scenario("teleop_sine", overrides)
    tp = build_teleop(scenario)
    sim = Simulator(tp.diagram)
    ctx = sim.get_mutable_context()
    tp.diagram.SetRandomContext(ctx, RandomGenerator(0))
    sim.AdvanceTo(seconds)
    log = tp.loggers["truth.forces"][0].FindLog(ctx)
    fn = log.data()[0]
    assert np.all(np.isfinite(fn)) and fn.max() < 25.0  # Table 8.3's range, no blow-up
    return first_contact_time(log.sample_times(), fn)


@pytest.mark.parametrize("shape", ["flat", "appendix_b1", "appendix_b2", "appendix_b3"])
def test_builtin_shape_is_reached(shape):
    # 100 µm gap under the tool at the start, knob ramp of the participant: contact well
    # within a second (teleop_sine: 0.27 s)
    assert _first_contact([f"workpiece.shape={shape}"]) < 1.0


def test_csv_profile(tmp_path):
    y = np.arange(0, 20.01, 0.5)
    h = 1.0 + 0.1 * np.cos(y / 3)
    path = tmp_path / "profile.csv"
    path.write_text("y_pos_mm,zb_up_mm,zb_btm_mm\n" + "\n".join(
        f"{a:.3f},{b:.4f},{b + 0.02:.4f}" for a, b in zip(y, h)))
    assert _first_contact(["workpiece.shape=csv", f"workpiece.csv_path={path}"]) < 1.0


def test_bad_csv_is_named(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("y_pos_mm,height\n0,1\n1,1\n")
    with pytest.raises(ValueError, match="bad.csv"):
        build_teleop(load_scenario("teleop_sine", ["workpiece.shape=csv",
                                                   f"workpiece.csv_path={path}"]))
