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
import re
import typing
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from diagrams.drivers import DriverConfig, check_drivers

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
class Teleop:
    """Teleoperation (§6.2): a simulated participant turns the haptic knob
    (models.human_operator presets ``p1``..``p3``)."""

    participant: str = "p1"


@dataclass
class ForcePi:
    """The PI baseline of §6.4 on the normal force. Gains in SI (m/N, m/(N·s)); both 0
    picks them from the plant (systems/force_pi.pi_gains_for_plant)."""

    kp_m_per_N: float = _r(0.0, 0.0, 1.0)
    ki_m_per_Ns: float = _r(0.0, 0.0, 10.0)


@dataclass
class ForceDmp:
    """The human-like force-DMP controller of §6.3-6.4: replays learnt reactions.

    ``database``: SQLite file of learned reactions (``deburr learn``), relative to the
    scenario file (built-in scenarios: to the working directory); ``participant``:
    restrict the reactions to one participant ("" = all).
    """

    database: str = ""
    participant: str = ""


@dataclass
class AutoDeburr:
    """Automatic deburring of an unknown workpiece (§9-10, diagrams/auto.py): the
    supervisor's process ``layers`` (backward DMP motions, §9) or ``zigzag`` (§10.1).
    ``depth_of_cut_um``: target line below the lower touch; ``feed_rate_mm_per_s`` and
    ``spindle_speed_rpm`` replace ``process``'s (the supervisor paces its cuts at the feed);
    ``last_layer_um``: the last layer's depth (0: §9.4's rule alone); ``end_y_mm``: P_end
    (0: the workpiece's end); ``limit_scale``: on the Table 8.3 force limit;
    ``load_percent``: the desired spindle load for the feed-rate network (§9.5)."""

    process: str = "layers"
    depth_of_cut_um: float = _r(50.0, 0.0, 1000.0)
    feed_rate_mm_per_s: float = _r(0.2, 0.01, 1.0)
    spindle_speed_rpm: float = _r(30000.0, 1000.0, 40000.0)
    last_layer_um: float = _r(0.0, 0.0, 450.0)
    cleaning_pass: bool = True
    end_y_mm: float = _r(0.0, 0.0, 200.0)
    limit_scale: float = _r(1.1, 0.5, 2.0)
    travel_clearance_mm: float = _r(2.0, 0.1, 10.0)
    load_percent: float = _r(0.0, 0.0, 100.0, "desired spindle load (eq. 7.4) the feed-rate "
                             "network picks each layer's feed for (§9.5); 0: every pass at "
                             "feed_rate_mm_per_s")


@dataclass
class ForceDmpPi:
    """The DMP-supervised PI of §6.3-6.4 and §11.2 (systems/force_dmp_pi.py): the PI of
    ``!ForcePi`` holds the band; on a sudden disturbance the best learnt reaction of
    ``database`` shapes its reference and adds its piezo motion as feedforward, coupled
    to the measured force.  Gains as ``!ForcePi`` (both 0: from the plant)."""

    database: str = ""
    participant: str = ""
    kp_m_per_N: float = _r(0.0, 0.0, 1.0)
    ki_m_per_Ns: float = _r(0.0, 0.0, 10.0)


@dataclass
class FlatteningPass:
    """Chapter 8's basic experiments (diagrams/passes.py): the hexapod feeds at a fixed
    depth of cut with the piezo held (§8.1, Tables 8.1, 8.3); ``cleaning_pass``: a second
    pass on the same line at the same depth (§8.2, Table 8.2)."""

    depth_of_cut_um: float = _r(300.0, 1.0, 900.0)
    cleaning_pass: bool = False


#: The controller section: which software drives the cell. Later controllers add their
#: tag here and to ``CONTROLLER_KINDS`` (and their builder to diagrams/software.py).
ControllerConfig = typing.Union[Teleop, ForcePi, ForceDmp, ForceDmpPi, FlatteningPass,
                              AutoDeburr]

#: Tag type -> the short kind name used in summaries, recordings and file names.
CONTROLLER_KINDS = {Teleop: "teleop", ForcePi: "force_pi", ForceDmp: "force_dmp",
                    ForceDmpPi: "force_dmp_pi", FlatteningPass: "flattening_pass",
                    AutoDeburr: "auto"}


@dataclass
class Sensor:
    """F/T sensor effects (models.ft_sensor); noise in newtons."""

    noise_N: float = _r(0.02, 0.0, 5.0)


@dataclass
class Variability:
    """Seeded process variability (models/process_variability.py, fitted on Appendix B;
    docs/assumptions.md): hardness scatter of the workpiece (relative std, correlation
    length along Y) and the tool's tilt rattle (form-error std per newton, added to the
    scans). Off unless ``enabled``; its seed is the ``"variability"`` stream."""

    enabled: bool = False
    hardness_std: float = _r(0.090, 0.0, 1.0)
    correlation_length_mm: float = _r(0.74, 0.01, 50.0)
    tilt_scatter_um_per_N: float = _r(0.30, 0.0, 10.0)


@dataclass
class Scenario:
    """One simulation run of the cell.

    ``random_seed`` seeds every noise source, each with its own stream
    (:func:`seed_for`): the operator's remnant, the piezo's strain gauge, the F/T noise.
    ``drivers`` picks per device how it is built (diagrams/drivers.py); every device not
    named is simulated.
    """

    name: str = "unnamed"
    description: str = ""
    duration_s: float = _r(60.0, 0.001, 3600.0)
    time_step_s: float = _r(1e-3, 1e-4, 1e-2, "the thesis runs everything at 1 kHz")
    random_seed: int = _r(0, 0, 2**31 - 1)
    workpiece: Workpiece = field(default_factory=Workpiece)
    process: Process = field(default_factory=Process)
    controller: ControllerConfig = field(default_factory=Teleop)
    sensor: Sensor = field(default_factory=Sensor)
    burrs: typing.List[Burr] = field(default_factory=list)
    drivers: typing.Dict[str, DriverConfig] = field(default_factory=dict)
    variability: Variability = field(default_factory=Variability)


def controller_kind(scenario) -> str:
    """``"teleop"``, ``"force_pi"``, ``"force_dmp"``, ...: the kind of the controller tag."""
    return CONTROLLER_KINDS[type(scenario.controller)]


#: Named noise streams (each source draws its own, so adding one changes no other).
STREAMS = ("operator", "piezo", "ft_sensor", "variability")


def seed_for(scenario, stream: str) -> int:
    """The seed (0 <= s < 2**31) of noise stream ``stream``, drawn from the scenario's
    ``random_seed`` with NumPy's SeedSequence keyed by the stream's name, so streams are
    independent of each other and of how many there are."""
    key = zlib.crc32(stream.encode())
    return int(np.random.SeedSequence([int(scenario.random_seed), key]).generate_state(1)[0] >> 1)


SHAPES = ("sine", "flat", "appendix_b1", "appendix_b2", "appendix_b3", "csv")


# --------------------------------------------------------------------------------------
# YAML text <-> plain data (tags kept), as Drake's loader reads it

class Tagged(dict):
    """A YAML mapping with a ``!Tag`` (a choice of a tagged union), as plain data."""

    def __init__(self, tag: str, items=()):
        super().__init__(items)
        self.tag = tag


class _Loader(yaml.SafeLoader):
    """SafeLoader that keeps ``!Tag`` mappings (as :class:`Tagged`) and reads every YAML
    number form as a number (``1e-3`` and ``2e-1`` are floats, as in YAML 1.2 and in
    Drake's loader; PyYAML's YAML 1.1 resolver would read them as strings)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+][0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def _tagged(loader, tag_suffix, node):
    if not isinstance(node, yaml.MappingNode):
        raise yaml.constructor.ConstructorError(
            None, None, f"!{tag_suffix} must be followed by a mapping ({{}} for no fields)",
            node.start_mark)
    return Tagged(tag_suffix, loader.construct_mapping(node, deep=True))


_Loader.add_multi_constructor("!", _tagged)


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(Tagged, lambda d, v: d.represent_mapping("!" + v.tag, dict(v)))


def parse_yaml(text: str):
    """YAML text -> plain data (dicts, lists, scalars, :class:`Tagged` choices)."""
    return yaml.load(text, Loader=_Loader)


def to_yaml(data) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True)


# --------------------------------------------------------------------------------------
# checking

def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _union_choices(tp):
    """The dataclass choices of a ``typing.Union`` of dataclasses, else None."""
    if typing.get_origin(tp) is typing.Union:
        args = typing.get_args(tp)
        if all(dataclasses.is_dataclass(a) for a in args):
            return {a.__name__: a for a in args}
    return None


def _check_value(value, tp, path, f, problems):
    origin = typing.get_origin(tp)
    choices = _union_choices(tp)
    if choices is not None:
        if not isinstance(value, Tagged):
            problems.append(f"'{path}': expected one of the tags "
                            f"{', '.join('!' + c for c in choices)} (e.g. !{next(iter(choices))} {{}}), "
                            f"got {value!r}")
        elif value.tag not in choices:
            problems.append(f"'{path}': unknown tag !{value.tag}; expected one of "
                            f"{', '.join('!' + c for c in choices)}")
        else:
            _check(value, choices[value.tag], path, problems)
    elif dataclasses.is_dataclass(tp):
        if isinstance(value, Tagged) and value.tag != tp.__name__:
            problems.append(f"'{path}': unexpected tag !{value.tag}")
        _check(value, tp, path, problems)
    elif origin in (list, typing.List):
        (item_tp,) = typing.get_args(tp)
        if not isinstance(value, list):
            problems.append(f"'{path}': expected a list, got {value!r}")
            return
        for i, item in enumerate(value):
            _check_value(item, item_tp, f"{path}[{i}]", None, problems)
    elif origin in (dict, typing.Dict):
        _key_tp, val_tp = typing.get_args(tp)
        if not isinstance(value, dict) or isinstance(value, Tagged):
            problems.append(f"'{path}': expected a mapping, got {value!r}")
            return
        for k, item in value.items():
            _check_value(item, val_tp, f"{path}.{k}", None, problems)
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append(f"'{path}': expected a number, got {value!r}")
        elif not math.isfinite(value):
            problems.append(f"'{path}': expected a finite number, got {value!r}")
        elif f is not None:
            _check_range(f, float(value), path, problems)
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append(f"'{path}': expected an integer, got {value!r}")
        elif f is not None:
            _check_range(f, value, path, problems)
    elif tp is str:
        if not isinstance(value, str):
            problems.append(f"'{path}': expected a string, got {value!r}")
    elif tp is bool:
        if not isinstance(value, bool):
            problems.append(f"'{path}': expected true or false, got {value!r}")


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
            expected = ", ".join(fields) if fields else "no keys"
            problems.append(f"unknown key '{path}'; expected {'one of: ' if fields else ''}{expected}")
            continue
        _check_value(value, hints[key], path, fields[key], problems)


def _check_range(f, value, path, problems):
    lo, hi = f.metadata.get("range", (-math.inf, math.inf))
    if not lo <= value <= hi:
        problems.append(f"'{path}' = {value} is out of range [{lo}, {hi}]")


def validate(scenario: Scenario, source: str = "scenario") -> Scenario:
    """Check the cross-field rules that a per-key check cannot see."""
    problems = []
    wp = scenario.workpiece
    if wp.shape not in SHAPES:
        problems.append(f"'workpiece.shape' = {wp.shape!r}; expected one of {SHAPES}")
    if wp.shape == "csv" and not wp.csv_path:
        problems.append("'workpiece.csv_path' is required when workpiece.shape is 'csv'")
    for i, b in enumerate(scenario.burrs):
        if b.y_mm > wp.length_mm:
            problems.append(f"'burrs[{i}].y_mm' = {b.y_mm} lies beyond the workpiece (length {wp.length_mm} mm)")
    if isinstance(scenario.controller, ForceDmp) and not scenario.controller.database:
        problems.append("'controller.database' is required by !ForceDmp")
    if isinstance(scenario.controller, AutoDeburr) and scenario.controller.process not in (
            "layers", "zigzag"):
        problems.append(f"'controller.process' = {scenario.controller.process!r}; expected "
                        "'layers' or 'zigzag'")
    if isinstance(scenario.controller, ForceDmpPi) and not scenario.controller.database:
        problems.append("'controller.database' is required by !ForceDmpPi")
    if scenario.duration_s < scenario.time_step_s:
        problems.append("'duration_s' is shorter than one time step")
    problems += check_drivers(scenario.drivers)
    if problems:
        raise ScenarioError(f"{source}: " + "; ".join(problems))
    return scenario


# --------------------------------------------------------------------------------------
# loading

#: Keys of a scenario holding file paths; relative ones are taken from the scenario file's
#: folder (built-in scenarios: the working directory, since they live in the package).
PATH_KEYS = (("workpiece", "csv_path"), ("controller", "database"))


def _deep_merge(base, over):
    """``over`` on top of ``base``: mappings merge key by key; a tagged choice, a list or
    a scalar replaces (a tagged choice with the same tag merges its fields)."""
    if isinstance(base, dict) and isinstance(over, dict):
        if isinstance(over, Tagged) and getattr(base, "tag", over.tag) != over.tag:
            return over
        out = Tagged(over.tag) if isinstance(over, Tagged) else (
            Tagged(base.tag) if isinstance(base, Tagged) else {})
        out.update(base)
        for k, v in over.items():
            out[k] = _deep_merge(base[k], v) if k in base else v
        return out
    return over


def _resolve_paths(data, folder: Path):
    for section, key in PATH_KEYS:
        node = data.get(section)
        if isinstance(node, dict) and isinstance(node.get(key), str) and node[key]:
            p = Path(node[key]).expanduser()
            if not p.is_absolute():
                node[key] = str((folder / p).resolve())


def _read_yaml(path: Path, seen=()):
    """The data of scenario file ``path`` with its ``base:`` chain merged under it and
    its relative paths resolved (a base's paths relative to the base's own folder)."""
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a folder, expected a scenario YAML file") from None
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read scenario file ({err.strerror})") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (expected a scenario in YAML)") from None
    if "\x00" in text:
        raise ScenarioError(f"{path}: not a text file (expected a scenario in YAML)")
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as err:
        raise ScenarioError(f"{path}: not valid YAML ({' '.join(str(err).split())})") from err
    if data is None:
        data = {}
    if not isinstance(data, dict) or isinstance(data, Tagged):
        raise ScenarioError(f"{path}: expected a mapping of scenario keys at the top level")
    builtin = path.resolve().parent == SCENARIO_DIR.resolve()
    _resolve_paths(data, Path.cwd() if builtin else path.resolve().parent)
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base:
        raise ScenarioError(f"{path}: 'base' must name a scenario file, got {base!r}")
    bpath = (path.resolve().parent / base).resolve()
    if bpath in seen:
        raise ScenarioError(f"{path}: 'base' {base!r} includes itself")
    if not bpath.is_file():
        raise ScenarioError(f"{path}: 'base' {base!r}: no such file {bpath}")
    return _deep_merge(_read_yaml(bpath, seen + (bpath,)), data)


def _load_data(data: dict, source: str, defaults=None) -> Scenario:
    problems: list = []
    _check(data, Scenario, "", problems)
    if problems:
        raise ScenarioError(f"{source}: " + "; ".join(problems))
    try:
        scenario = yaml_load_typed(schema=Scenario, data=to_yaml(data),
                                   defaults=defaults or Scenario())
    except (RuntimeError, ValueError) as err:  # Drake's own messages, prefixed by the file
        raise ScenarioError(f"{source}: {' '.join(str(err).split())}") from err
    return validate(scenario, source)


def builtin_scenarios() -> dict:
    """Name -> path of every scenario shipped in ``diagrams/scenarios/`` (files whose name
    starts with ``_`` are partial bases, not scenarios)."""
    return {p.stem: p for p in sorted(SCENARIO_DIR.glob("*.yaml")) if not p.stem.startswith("_")}


def _apply_override(data: dict, item: str):
    """One ``--set key=value``: dotted keys into the scenario's sections; the value is
    YAML (``0.4``, ``1e-3``, ``p2``, ``!ForcePi {}`` for a tagged section)."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: expected key=value")
    key, raw = item.split("=", 1)
    parts = [p for p in key.strip().split(".")]
    if not all(parts):
        raise ScenarioError(f"--set {item!r}: expected a dotted key such as process.gap_um")
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except yaml.YAMLError as err:
        raise ScenarioError(f"--set {item!r}: the value is not valid YAML "
                            f"({' '.join(str(err).split())})") from err
    node = data
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            raise ScenarioError(f"--set {item!r}: '{part}' is not a section of the scenario")
        node = node[part]
    old = node.get(parts[-1])
    if isinstance(old, dict) and not isinstance(old, Tagged) and not isinstance(value, Tagged):
        raise ScenarioError(f"--set {item!r}: '{key}' is a section; set one of its keys "
                            f"({', '.join(f'{key}.{k}' for k in list(old)[:3])}, ...)"
                            + (" or a tagged choice (!Tag {...})" if isinstance(old, Tagged) else ""))
    node[parts[-1]] = value


def _as_data(obj, tp=None):
    """A loaded scenario (or part) back as plain data, every tagged-union choice with its
    tag (Drake's dumper leaves out the tag of a union's first type)."""
    if dataclasses.is_dataclass(obj):
        hints = typing.get_type_hints(type(obj))
        items = {f.name: _as_data(getattr(obj, f.name), hints[f.name])
                 for f in dataclasses.fields(obj)}
        return Tagged(type(obj).__name__, items) if _union_choices(tp) else items
    if isinstance(obj, list):
        (item_tp,) = typing.get_args(tp) if tp is not None else (None,)
        return [_as_data(v, item_tp) for v in obj]
    if isinstance(obj, dict):
        val_tp = typing.get_args(tp)[1] if tp is not None else None
        return {k: _as_data(v, val_tp) for k, v in obj.items()}
    return obj


def load_scenario(name_or_file: str, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Load a built-in scenario by name, or a YAML file, then apply ``key=value`` overrides.

    Overrides use dotted keys (``process.feed_rate_mm_per_s=0.4``,
    ``controller.participant=p2``, ``controller=!ForcePi {}``); values are parsed as YAML.
    Every error names the file (or ``--set``) and the key.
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
    merged = _as_data(scenario)
    for item in overrides:
        _apply_override(merged, item)
    return _load_data(merged, f"{path} with --set {' '.join(overrides)}")


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML with every tag (``yaml_dump_typed``), e.g. for the run's
    output folder; :func:`load_scenario` reads it back to an equal scenario."""
    return to_yaml(_as_data(scenario))
