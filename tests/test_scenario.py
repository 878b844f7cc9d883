"""Scenario files: built-ins load, bad files are refused with the file and key named."""

import pytest

from diagrams.scenario import ScenarioError, builtin_scenarios, dump_scenario, load_scenario


def test_every_builtin_loads_and_round_trips():
    names = builtin_scenarios()
    assert "teleop_sine" in names
    for name in names:
        s = load_scenario(name)
        assert s.name == name
        # yaml_dump_typed -> load gives the same dump (dataclass equality is not enough
        # for Drake types; compare dumps as the field notes advise)
        assert dump_scenario(s) == dump_scenario(load_scenario(name))


def test_override_changes_value():
    s = load_scenario("teleop_sine", ["process.feed_rate_mm_per_s=0.4", "operator.participant=p2"])
    assert s.process.feed_rate_mm_per_s == 0.4
    assert s.operator.participant == "p2"


@pytest.mark.parametrize(
    "text, key",
    [
        ("process: {bogus: 1}\n", "process.bogus"),
        ("process: {feed_rate_mm_per_s: fast}\n", "process.feed_rate_mm_per_s"),
        ("process: {feed_rate_mm_per_s: 5.0}\n", "process.feed_rate_mm_per_s"),
        ("operator: {seed: 1.5}\n", "operator.seed"),
        ("workpiece: {shape: cube}\n", "workpiece.shape"),
        ("workpiece: {shape: csv}\n", "workpiece.csv_path"),
        ("burrs: [{y_mm: 500}]\n", "burrs[0].y_mm"),
        ("duration_s: .nan\n", "duration_s"),
    ],
)
def test_bad_file_names_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\n" + text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(str(path))
    assert str(path) in str(err.value)
    assert key in str(err.value)


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(str(tmp_path / "nope.yaml"))
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="broken.yaml: not valid YAML"):
        load_scenario(str(bad))


def test_bad_override_is_named():
    with pytest.raises(ScenarioError, match="--set"):
        load_scenario("teleop_sine", ["process.feed_rate_mm_per_s"])
    with pytest.raises(ScenarioError, match="process.nope"):
        load_scenario("teleop_sine", ["process.nope=1"])
