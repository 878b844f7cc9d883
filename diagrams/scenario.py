"""Scenario schema: plain dataclasses loaded with ``pydrake.common.yaml.yaml_load_typed``.

Field units are named in the keys (``feed_rate_mm_per_s``, ``spindle_speed_rpm``,
``depth_um``); the builders convert to SI. Every numeric field declares its allowed
range in ``metadata["range"]``; :func:`load_scenario` checks names, types and ranges
before Drake's loader runs so that a bad file is refused with a message naming the
file and the key (``teleop.yaml: process.feed_rate_mm_per_s = -1 is out of range
[0.01, 1.0]``).
"""

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

SCENARIO_DIR = Path(__file__).parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario file or override is malformed; the message names the file and key."""


def _r(default, lo, hi, doc=""):
    return field(default=default, metadata={"range": (lo, hi), "doc": doc})


@dataclass
class Workpiece:
    """Initial workpiece surface (models.surface).

    shape: ``sine`` (§6.2 St37 workpiece), ``flat``, ``appendix_b1``..``appendix_b3``
    (the Appendix B "before" scans) or ``csv`` (``csv_path``).
    """

    shape: str = "sine"
    csv_path: str = ""
    length_mm: float = _r(20.0, 1.0, 200.0)
    amplitude_um: float = _r(200.0, 0.0, 1000.0)
    wavelength_mm: float = _r(10.0, 0.5, 200.0)
    mean_height_mm: float = _r(1.0, 0.1, 20.0)
    grid_um: float = _r(10.0, 1.0, 100.0)


@dataclass
class Burr:
    """A burr on the workpiece: a raised-cosine bump of the surface, ``hardness`` times
    as hard to cut as the workpiece (it multiplies the cutting force over its width)."""

    y_mm: float = _r(5.0, 0.0, 200.0)
    width_mm: float = _r(0.5, 0.05, 10.0)
    height_um: float = _r(60.0, 0.0, 1000.0)
    hardness: float = _r(1.0, 0.1, 10.0)


@dataclass
class Process:
    """Cutting conditions and the hexapod's feed move along +Y."""

    feed_rate_mm_per_s: float = _r(0.2, 0.01, 1.0, "hexapod speed along Y (thesis: <= 1 mm/s)")
    spindle_speed_rpm: float = _r(30000.0, 1000.0, 40000.0)
    start_y_mm: float = _r(0.5, -50.0, 200.0, "tool position at t = 0, workpiece frame")
    gap_um: float = _r(300.0, 0.0, 900.0, "clearance from the tool to the highest surface point at piezo 0")


@dataclass
class Operator:
    """The simulated participant turning the knob (models.human_operator presets)."""

    participant: str = "p1"
    seed: int = _r(0, 0, 2**31 - 1)


@dataclass
class Controller:
    """The automatic force controller of kinds ``force_dmp`` and ``force_pi`` (§6.3-6.4).

    ``database``: SQLite file of learned reactions (``deburr learn``) for ``force_dmp``;
    ``participant``: restrict the reactions to one participant ("" = all). PI gains in
    SI (m/N, m/(N·s)); 0 picks them from the plant (systems/force_pi.pi_gains_for_plant).
    """

    database: str = ""
    participant: str = ""
    kp_m_per_N: float = _r(0.0, 0.0, 1.0)
    ki_m_per_Ns: float = _r(0.0, 0.0, 10.0)


@dataclass
class Sensor:
    """F/T sensor effects (models.ft_sensor); noise in newtons."""

    noise_N: float = _r(0.02, 0.0, 5.0)
    seed: int = _r(1, 0, 2**31 - 1)


@dataclass
class Scenario:
    """One simulation run of the cell."""

    name: str = "unnamed"
    description: str = ""
    kind: str = "teleop"
    duration_s: float = _r(60.0, 0.001, 3600.0)
    time_step_s: float = _r(1e-3, 1e-4, 1e-2, "the thesis runs everything at 1 kHz")
    workpiece: Workpiece = field(default_factory=Workpiece)
    process: Process = field(default_factory=Process)
    operator: Operator = field(default_factory=Operator)
    controller: Controller = field(default_factory=Controller)
    sensor: Sensor = field(default_factory=Sensor)
    burrs: typing.List[Burr] = field(default_factory=list)


KINDS = ("teleop", "force_dmp", "force_pi")
SHAPES = ("sine", "flat", "appendix_b1", "appendix_b2", "appendix_b3", "csv")


# --------------------------------------------------------------------------------------
# checking

def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _check(node, schema, where: str, problems: list):
    """Walk YAML data against the dataclass ``schema``; append messages to ``problems``."""
    if not isinstance(node, dict):
        problems.append(f"{where or 'top level'}: expected a mapping for {_type_name(schema)}, got {node!r}")
        return
    hints = typing.get_type_hints(schema)
    fields = {f.name: f for f in dataclasses.fields(schema)}
    for key, value in node.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in fields:
            problems.append(f"unknown key '{path}'; expected one of: {', '.join(fields)}")
            continue
        tp = hints[key]
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            _check(value, tp, path, problems)
        elif origin in (list, typing.List):
            (item_tp,) = typing.get_args(tp)
            if not isinstance(value, list):
                problems.append(f"'{path}': expected a list, got {value!r}")
                continue
            for i, item in enumerate(value):
                _check(item, item_tp, f"{path}[{i}]", problems)
        elif tp is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                problems.append(f"'{path}': expected a number, got {value!r}")
            elif not math.isfinite(value):
                problems.append(f"'{path}': expected a finite number, got {value!r}")
            else:
                _check_range(fields[key], float(value), path, problems)
        elif tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                problems.append(f"'{path}': expected an integer, got {value!r}")
            else:
                _check_range(fields[key], value, path, problems)
        elif tp is str:
            if not isinstance(value, str):
                problems.append(f"'{path}': expected a string, got {value!r}")


def _check_range(f, value, path, problems):
    lo, hi = f.metadata.get("range", (-math.inf, math.inf))
    if not lo <= value <= hi:
        problems.append(f"'{path}' = {value} is out of range [{lo}, {hi}]")


def validate(scenario: Scenario, source: str = "scenario") -> Scenario:
    """Check the cross-field rules that a per-key check cannot see."""
    problems = []
    if scenario.kind not in KINDS:
        problems.append(f"'kind' = {scenario.kind!r}; expected one of {KINDS}")
    wp = scenario.workpiece
    if wp.shape not in SHAPES:
        problems.append(f"'workpiece.shape' = {wp.shape!r}; expected one of {SHAPES}")
    if wp.shape == "csv" and not wp.csv_path:
        problems.append("'workpiece.csv_path' is required when workpiece.shape is 'csv'")
    for i, b in enumerate(scenario.burrs):
        if b.y_mm > wp.length_mm:
            problems.append(f"'burrs[{i}].y_mm' = {b.y_mm} lies beyond the workpiece (length {wp.length_mm} mm)")
    if scenario.kind == "force_dmp" and not scenario.controller.database:
        problems.append("'controller.database' is required when kind is 'force_dmp'")
    if scenario.duration_s < scenario.time_step_s:
        problems.append("'duration_s' is shorter than one time step")
    if problems:
        raise ScenarioError(f"{source}: " + "; ".join(problems))
    return scenario


def _load_data(data: dict, source: str, defaults=None) -> Scenario:
    problems: list = []
    _check(data, Scenario, "", problems)
    if problems:
        raise ScenarioError(f"{source}: " + "; ".join(problems))
    try:
        scenario = yaml_load_typed(
            schema=Scenario, data=yaml.safe_dump(data), defaults=defaults or Scenario()
        )
    except (RuntimeError, ValueError) as err:  # Drake's own messages, prefixed by the file
        raise ScenarioError(f"{source}: {err}") from err
    return validate(scenario, source)


def _read_yaml(path: Path):
    try:
        text = path.read_text()
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read scenario file ({err.strerror})") from err
    try:
        return yaml.safe_load(text) or {}
    except yaml.YAMLError as err:
        raise ScenarioError(f"{path}: not valid YAML ({err})") from err


def builtin_scenarios() -> dict:
    """Name -> path of every scenario shipped in ``diagrams/scenarios/``."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml"))}


def load_scenario(name_or_file: str, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Load a built-in scenario by name, or a YAML file, then apply ``key=value`` overrides.

    Overrides use dotted keys (``process.feed_rate_mm_per_s=0.4``); values are parsed
    as YAML scalars. Every error names the file (or ``--set``) and the key.
    """
    builtin = builtin_scenarios()
    path = builtin.get(name_or_file, Path(name_or_file))
    if name_or_file not in builtin and not path.exists():
        raise ScenarioError(
            f"{name_or_file}: no such scenario file, and not a built-in scenario "
            f"(built-ins: {', '.join(builtin)})"
        )
    data = _read_yaml(path)
    scenario = _load_data(data, str(path))
    if not overrides:
        return scenario
    merged = yaml.safe_load(yaml_dump_typed(scenario))
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set {item!r}: expected key=value")
        key, raw = item.split("=", 1)
        node = merged
        parts = key.strip().split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ScenarioError(f"--set {item!r}: '{part}' is not a section of the scenario")
            node = node[part]
        node[parts[-1]] = yaml.safe_load(raw)
    return _load_data(merged, f"{path} with --set {' '.join(overrides)}")


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML (``yaml_dump_typed``), e.g. for the run's output folder."""
    return yaml_dump_typed(scenario)
