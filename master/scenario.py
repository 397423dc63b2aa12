"""The scenario: one typed object, built and validated once at the edge (CLI or API).

Sections and keys are those of CONTRACT.md; every default is MODEL.md section 10
(an empty scenario is the paper's PT1 case with RNMST and 250 springs).
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import jsonschema

from cbv_cosim.errors import InputError
from cbv_cosim.vehicle_tire.contact import TIRE_MODELS


@dataclass(frozen=True)
class VehicleConfig:
    m_v: float = 4.8e4
    m_t: float = 1.2e4
    k_s: float = 9.14e7
    c_s: float = 5.24e5
    speed: float = 5.0
    x_start: float = 0.0
    initial_state: str = "static"
    g: float = 9.81


@dataclass(frozen=True)
class TireConfig:
    model: str = "RNMST"
    n_springs: int = 250
    k_t: float = 1.08e9
    c_t: float = 2.9e3
    footprint_length: float = 0.25
    radius: float = 0.2
    exponent: float = 1.0


@dataclass(frozen=True)
class BridgeConfig:
    length: float = 25.0
    E: float = 27.5e9
    I: float = 0.12
    A: float = 2.0
    rho: float = 2400.0
    modes: int = 5
    damping_ratio: float = 0.02
    sensor_x: float | None = None  # None: midspan

    @property
    def sensor(self) -> float:
        return 0.5 * self.length if self.sensor_x is None else self.sensor_x


@dataclass(frozen=True)
class RoadConfig:
    type: str = "iso8608"
    road_class: str = "A"  # TOML key "class"
    seed: int = 0
    n_min: float = 0.01
    n_max: float = 20.0
    n_harmonics: int | None = None  # None: the paper's L / (2 dx)
    dx: float = 1e-3
    n_c: float = 0.011
    file: str | None = None


@dataclass(frozen=True)
class SimulationConfig:
    dt: float = 1e-3
    stop_time: float | None = None  # None: (L - x_start) / v
    patch: str = "linear"  # monolithic only: "linear" (as the FMUs) or "exact"


@dataclass(frozen=True)
class CouplingConfig:
    method: str = "implicit"
    scheme: str = "gauss-seidel"
    # Which FMU a Gauss-Seidel step advances first. Bridge first iterates on the contact
    # load and needs fewer iterations on rough roads (3.2 vs 3.6 per step on PT1).
    order: str = "bridge-first"
    acceleration: str = "iqn-ils"
    tolerance: float = 1e-10
    max_iterations: int = 50
    accept_unconverged: bool = False


@dataclass(frozen=True)
class Scenario:
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    tire: TireConfig = field(default_factory=TireConfig)
    bridge: BridgeConfig = field(default_factory=BridgeConfig)
    road: RoadConfig = field(default_factory=RoadConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    coupling: CouplingConfig = field(default_factory=CouplingConfig)

    @property
    def stop_time(self) -> float:
        s = self.simulation.stop_time
        if s is None:
            return (self.bridge.length - self.vehicle.x_start) / self.vehicle.speed
        return s

    @property
    def n_steps(self) -> int:
        return int(round(self.stop_time / self.simulation.dt))


# ---------------------------------------------------------------------------
# Reading, validating and writing scenarios. The JSON Schema below is the one
# place where keys, types and ranges are stated; everything past the edge
# receives a typed, checked Scenario.


class ScenarioError(InputError):
    """A scenario the project cannot accept; the message is one line naming the key."""


_SECTIONS: dict[str, type] = {
    "vehicle": VehicleConfig,
    "tire": TireConfig,
    "bridge": BridgeConfig,
    "road": RoadConfig,
    "simulation": SimulationConfig,
    "coupling": CouplingConfig,
}

# TOML keys that are not valid Python field names.
_FIELD_OF_KEY = {("road", "class"): "road_class"}
_KEY_OF_FIELD = {(s, f): k for (s, k), f in _FIELD_OF_KEY.items()}

# Scenario vocabularies; the generators and solvers dispatch on these names.
ROAD_TYPES = ("iso8608", "filtered_noise", "file", "flat")
ROAD_CLASSES = tuple("ABCDEFGH")
COUPLING_METHODS = ("implicit", "explicit", "monolithic")
MAX_STEPS = 1e12  # a step count beyond any machine's time; the run budget checks the rest


def _number(*, nullable: bool = False, **bounds: float) -> dict:
    return {"type": ["number", "null"] if nullable else "number", **bounds}


def _integer(minimum: int, *, nullable: bool = False) -> dict:
    return {"type": ["integer", "null"] if nullable else "integer", "minimum": minimum}


def _choice(*values: str) -> dict:
    return {"type": "string", "enum": list(values)}


_POSITIVE = _number(exclusiveMinimum=0)
_NON_NEGATIVE = _number(minimum=0)

_SECTION_SCHEMAS: dict[str, dict[str, dict]] = {
    "vehicle": {
        "m_v": _POSITIVE, "m_t": _POSITIVE, "k_s": _POSITIVE, "c_s": _NON_NEGATIVE,
        "speed": _POSITIVE, "x_start": _number(),
        "initial_state": _choice("static", "unloaded"), "g": _POSITIVE,
    },
    "tire": {
        "model": _choice(*TIRE_MODELS), "n_springs": _integer(1),
        "k_t": _POSITIVE, "c_t": _NON_NEGATIVE, "footprint_length": _POSITIVE,
        "radius": _POSITIVE, "exponent": {"type": "number", "enum": [1, 1.5]},
    },
    "bridge": {
        "length": _POSITIVE, "E": _POSITIVE, "I": _POSITIVE, "A": _POSITIVE,
        "rho": _POSITIVE, "modes": _integer(1),
        "damping_ratio": _number(minimum=0, exclusiveMaximum=1),
        "sensor_x": _number(nullable=True),  # range against bridge.length: _check_consistency
    },
    "road": {
        "type": _choice(*ROAD_TYPES), "class": _choice(*ROAD_CLASSES),
        "seed": _integer(0), "n_min": _POSITIVE, "n_max": _POSITIVE,
        "n_harmonics": _integer(1, nullable=True), "dx": _POSITIVE, "n_c": _POSITIVE,
        "file": {"type": ["string", "null"]},
    },
    "simulation": {
        "dt": _POSITIVE, "stop_time": _number(nullable=True, exclusiveMinimum=0),
        "patch": _choice("linear", "exact"),
    },
    "coupling": {
        "method": _choice(*COUPLING_METHODS), "scheme": _choice("gauss-seidel", "jacobi"),
        "order": _choice("vehicle-first", "bridge-first"),
        "acceleration": _choice("iqn-ils", "aitken", "none"), "tolerance": _POSITIVE,
        "max_iterations": _integer(1), "accept_unconverged": {"type": "boolean"},
    },
}

SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "cbv_cosim scenario",
    "type": "object",
    "additionalProperties": False,
    "properties": {
        section: {"type": "object", "additionalProperties": False, "properties": keys}
        for section, keys in _SECTION_SCHEMAS.items()
    },
}


def _fmt(value: Any) -> str:
    """A value as the user would write it in TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return repr(value)


def _choices(values: Iterable[Any]) -> str:
    words = [v if isinstance(v, str) else _fmt(v) for v in values]
    return ", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0]


_TYPE_WORDS = {
    "number": "a number", "integer": "an integer", "string": "a string",
    "boolean": "true or false", "object": "a table",
}


def did_you_mean(word: str, known: Iterable[str], prefix: str = "") -> str:
    """``"; did you mean 'x'?"`` with the known name nearest to ``word``, or nothing."""
    near = get_close_matches(word, list(known), n=1)
    return f"; did you mean {prefix + near[0]!r}?" if near else ""


def _unknown_key_message(path: list[str], instance: dict, known: Iterable[str]) -> ScenarioError:
    known = list(known)
    extra = sorted(set(instance) - set(known))[0]
    hint = did_you_mean(extra, known)
    if not path:
        return ScenarioError(
            f"[{extra}] is not a scenario section (sections: {', '.join(known)}){hint}", extra
        )
    key = f"{path[0]}.{extra}"
    return ScenarioError(
        f"{key} is not a scenario key ([{path[0]}] has: {', '.join(known)}){hint}", key
    )


def _schema_error(error) -> ScenarioError:
    """One line naming the key, from a jsonschema ValidationError."""
    path = [str(p) for p in error.absolute_path]
    key = ".".join(path)
    kind, bound, value = error.validator, error.validator_value, error.instance
    if kind == "additionalProperties":
        return _unknown_key_message(path, value, error.schema.get("properties", {}))
    if kind == "type" and len(path) <= 1:
        what = f"[{key}]" if path else "the scenario"
        return ScenarioError(f"{what} must be a table of keys, got {_fmt(value)}", key)
    if kind == "type":
        expected = bound[0] if isinstance(bound, list) else bound
        return ScenarioError(f"{key} = {_fmt(value)} must be {_TYPE_WORDS[expected]}", key)
    if kind == "enum":
        return ScenarioError(f"{key} = {_fmt(value)} must be {_choices(bound)}", key)
    relation = {
        "exclusiveMinimum": ">", "minimum": ">=", "exclusiveMaximum": "<", "maximum": "<=",
    }.get(kind)
    if relation:
        return ScenarioError(f"{key} = {_fmt(value)} must be {relation} {_fmt(bound)}", key)
    return ScenarioError(f"{key or 'scenario'}: {error.message}", key)  # pragma: no cover


def _check_finite(data: Mapping) -> None:
    """JSON Schema bounds do not reject nan (every comparison is false), TOML allows it."""
    for section, keys in data.items():
        if not isinstance(keys, Mapping):
            continue
        for key, value in keys.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ScenarioError(
                    f"{section}.{key} = {_fmt(value)} must be a finite number", f"{section}.{key}"
                )


def _validator():
    return jsonschema.Draft202012Validator(SCHEMA)


def _validate_schema(data: Mapping) -> None:
    _check_finite(data)
    errors = sorted(_validator().iter_errors(data), key=lambda e: list(map(str, e.path)))
    if not errors:
        return
    first = _schema_error(errors[0])
    others = sorted({_schema_error(e).key or "scenario" for e in errors[1:]} - {first.key})
    if others:
        first = ScenarioError(f"{first} (also check: {', '.join(others)})", first.key)
    raise first


def _coerce(section: str, key: str, value: Any) -> Any:
    """An int where a float is wanted becomes a float (and 250.0 springs become 250)."""
    if value is None:
        return None
    kind = _SECTION_SCHEMAS[section][key].get("type")
    kinds = kind if isinstance(kind, list) else [kind]
    if "number" in kinds:
        return float(value)
    if "integer" in kinds:
        return int(value)
    return value


def _check_consistency(s: Scenario) -> None:
    """Rules that tie several keys together (JSON Schema cannot compare values)."""
    t, b, r, v, sim = s.tire, s.bridge, s.road, s.vehicle, s.simulation
    if t.model == "RNMST" and not t.footprint_length < 2.0 * t.radius:
        raise ScenarioError(
            f"tire.footprint_length = {t.footprint_length:g} must be < 2*tire.radius = "
            f"{2.0 * t.radius:g} for RNMST (MODEL.md section 4)", "tire.footprint_length",
        )
    if not r.n_min < r.n_max:
        raise ScenarioError(
            f"road.n_min = {r.n_min:g} must be < road.n_max = {r.n_max:g}", "road.n_min"
        )
    if r.type == "file" and not r.file:
        raise ScenarioError('road.file is required when road.type = "file"', "road.file")
    if r.type != "file" and r.file:
        raise ScenarioError(
            f'road.file is set but road.type = "{r.type}"; set road.type = "file" to use it',
            "road.file",
        )
    if b.sensor_x is not None and not 0.0 <= b.sensor_x <= b.length:
        raise ScenarioError(
            f"bridge.sensor_x = {b.sensor_x:g} must be in [0, bridge.length = {b.length:g}]",
            "bridge.sensor_x",
        )
    if sim.stop_time is None and not v.x_start < b.length:
        raise ScenarioError(
            f"vehicle.x_start = {v.x_start:g} must be < bridge.length = {b.length:g} "
            "unless simulation.stop_time is set", "vehicle.x_start",
        )
    steps = s.stop_time / sim.dt
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise ScenarioError(
            f"simulation.dt = {sim.dt:g} gives {steps:.3g} steps over the run of "
            f"{s.stop_time:g} s, more than any run can take ({MAX_STEPS:.0e})", "simulation.dt",
        )
    if sim.dt > s.stop_time:
        raise ScenarioError(
            f"simulation.dt = {sim.dt:g} must be <= the run length {s.stop_time:g} s",
            "simulation.dt",
        )


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """A validated Scenario from nested ``{section: {key: value}}`` (TOML keys)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"the scenario must be a table of sections, got {_fmt(data)}")
    _validate_schema(data)
    parts = {}
    for section, cls in _SECTIONS.items():
        given = data.get(section, {})
        kwargs = {
            _FIELD_OF_KEY.get((section, key), key): _coerce(section, key, value)
            for key, value in given.items()
        }
        parts[section] = cls(**kwargs)
    scenario = Scenario(**parts)
    _check_consistency(scenario)
    return scenario


def scenario_to_dict(s: Scenario) -> dict[str, dict[str, Any]]:
    """Nested ``{section: {key: value}}`` with TOML keys; unset optional keys are left out,
    so the result is valid TOML and JSON and ``scenario_from_dict`` reads it back equal."""
    out: dict[str, dict[str, Any]] = {}
    for section in _SECTIONS:
        config = getattr(s, section)
        out[section] = {
            _KEY_OF_FIELD.get((section, f.name), f.name): getattr(config, f.name)
            for f in fields(config)
            if getattr(config, f.name) is not None
        }
    return out


def validate(s: Scenario) -> Scenario:
    """Check a Scenario built in Python (the dataclasses themselves do not check)."""
    return scenario_from_dict(scenario_to_dict(s))


def parse_override(text: str) -> tuple[str, Any]:
    """``section.key=value`` -> (``section.key``, value): the value is read as TOML,
    and as a plain string when it is not TOML (so ``tire.model=NSST`` needs no quotes)."""
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or key.count(".") != 1 or not all(key.split(".")):
        raise ScenarioError(
            f"--set {text!r}: expected section.key=value, e.g. tire.model=NSST", key or None
        )
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict:
    """A copy of ``data`` with ``{"section.key": value}`` set (validated later, as file keys)."""
    out = copy.deepcopy(dict(data))
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise ScenarioError(
                f"[{section}] must be a table of keys, got {_fmt(table)}", section
            )
        table[key] = value
    return out


def _read_toml(path: Path, what: str = "scenario",
               error: type[ScenarioError] = ScenarioError) -> dict:
    """The tables of a TOML file; a missing, unreadable or malformed file is one ``error``
    naming the ``what`` file (a scenario file here, a sweep file for ``cbv sweep``)."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{what} file {str(path)!r} not found") from None
    except UnicodeDecodeError as exc:
        raise error(f"{what} file {str(path)!r}: not UTF-8 text (byte "
                    f"{exc.object[exc.start]:#04x} at position {exc.start}); TOML files are "
                    "UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise error(f"{what} file {str(path)!r}: {exc.strerror or exc}") from None


def resolve_file(value: Any, base: Path) -> Any:
    """A non-empty path string taken relative to ``base``; anything else unchanged."""
    if isinstance(value, str) and value:
        return str((base / Path(value).expanduser()).resolve())
    return value


def _resolve_road_file(data: dict, base: Path) -> None:
    road = data.get("road")
    if isinstance(road, dict) and "file" in road:
        road["file"] = resolve_file(road["file"], base)


def load_scenario(path: str | Path | None = None, overrides: Iterable[str] = ()) -> Scenario:
    """Read a scenario file (None: the defaults), apply ``--set`` overrides, validate.

    A relative ``road.file`` is taken relative to the scenario file's folder; given
    with ``--set`` it is relative to the current folder, like any command-line path.
    """
    path = None if path is None else Path(path)
    data = _read_toml(path) if path is not None else {}
    _resolve_road_file(data, path.parent if path is not None else Path.cwd())
    parsed = dict(parse_override(item) for item in overrides)
    if isinstance(parsed.get("road.file"), str) and parsed["road.file"]:
        parsed["road.file"] = str(Path(parsed["road.file"]).expanduser().resolve())
    data = apply_overrides(data, parsed)
    try:
        scenario = scenario_from_dict(data)
    except ScenarioError as exc:
        from_set = exc.key is not None and any(
            k == exc.key or k.startswith(f"{exc.key}.") for k in parsed
        )
        origin = " (from --set)" if from_set else f" (in {path})" if path else ""
        raise ScenarioError(f"{exc}{origin}", exc.key) from None
    road_file = scenario.road.file
    if scenario.road.type == "file" and road_file and not Path(road_file).is_file():
        origin = " (from --set)" if "road.file" in parsed or path is None else f" (in {path})"
        raise ScenarioError(f"road.file = {_fmt(road_file)} not found{origin}", "road.file")
    return scenario
