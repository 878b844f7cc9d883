"""The !AutoDeburr scenarios (diagrams/scenario.py) and their diagram's ports."""
import pytest

from diagrams import cli
from diagrams.auto import build_auto, options_of
from diagrams.scenario import AutoDeburr, ScenarioError, controller_kind, load_scenario


@pytest.mark.parametrize("k, last", [(1, 150.0), (2, 300.0), (3, 450.0)])
def test_appendix_b_scenarios_have_the_thesis_last_layers(k, last):
    sc = load_scenario(f"auto_appendix_b{k}")
    assert isinstance(sc.controller, AutoDeburr) and controller_kind(sc) == "auto"
    assert sc.controller.last_layer_um == last and sc.workpiece.shape == f"appendix_b{k}"
    assert options_of(sc).last_layer_um == last


def test_default_run_is_the_automatic_process_on_appendix_b1():
    # issue 7: `deburr run` with no scenario runs the process on the Appendix B.1 workpiece
    # (its completion is measured in benchmarks/process_comparison.py; tests/test_auto.py
    # completes the same process on a small wall)
    assert cli.DEFAULT_SCENARIO == "auto_appendix_b1"
    sc = load_scenario(cli.DEFAULT_SCENARIO)
    assert controller_kind(sc) == "auto" and sc.workpiece.shape == "appendix_b1"


def test_a_bad_process_is_refused_naming_the_key():
    with pytest.raises(ScenarioError, match=r"controller.process"):
        load_scenario("auto_appendix_b1", ["controller.process=spiral"])
    with pytest.raises(ScenarioError, match=r"last_layer_um' = 600"):
        load_scenario("auto_appendix_b1", ["controller.last_layer_um=600"])


def test_auto_diagram_talks_to_the_cell_through_its_ports():
    sc = load_scenario("auto_sine_zigzag")
    a = build_auto(sc, library=None)
    cell = a.diagram.GetSubsystemByName("cell")
    for name in ("hexapod.pose_command", "piezo.command_voltage", "spindle.speed_command"):
        assert cell.GetInputPort(name).size() >= 1
    sup = a.diagram.GetSubsystemByName("supervisor")
    assert sup.num_input_ports() == 7 and sup.num_output_ports() == 5
    assert "supervisor.force_limit" in a.loggers
    assert "supervisor.state" in a.loggers
    assert a.plan.process == "zigzag" and a.plan.last_layer == pytest.approx(150e-6)
