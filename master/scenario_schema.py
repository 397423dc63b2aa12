"""The scenario's JSON Schema, the one place where keys, types and ranges are stated,
and the one-line messages its violations become (naming the key, with the nearest
known one): what :mod:`cbv_cosim.scenario` checks every scenario against.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from difflib import get_close_matches
from typing import Any

import jsonschema

from cbv_cosim.errors import InputError
from cbv_cosim.scenario_types import (
    VEHICLE_TYPES,
    BridgeConfig,
    CouplingConfig,
    RoadConfig,
    SimulationConfig,
    TireConfig,
    VehicleConfig,
)
from cbv_cosim.vehicle_tire.contact import TIRE_MODELS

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

DIRECTIONS = ("left-to-right", "right-to-left")

_SECTION_SCHEMAS: dict[str, dict[str, dict]] = {
    "vehicle": {
        "m_v": _POSITIVE, "m_t": _POSITIVE, "k_s": _POSITIVE, "c_s": _NON_NEGATIVE,
        "speed": _POSITIVE, "x_start": _number(),
        "initial_state": _choice("static", "unloaded"), "g": _POSITIVE,
        "direction": _choice(*DIRECTIONS),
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
        "spans": {"type": "array", "items": _POSITIVE, "minItems": 1},
        "segments": {"type": "array", "minItems": 1, "items": {
            "type": "array", "items": _POSITIVE, "minItems": 3, "maxItems": 3}},
        "modes_file": {"type": ["string", "null"]},
        "mode_shapes": _choice("auto", "fe"),
        "damping_ratios": {"type": "array", "minItems": 1,
                           "items": _number(minimum=0, exclusiveMaximum=1)},
        "rayleigh": {"type": "array", "items": _NON_NEGATIVE, "minItems": 2, "maxItems": 2},
        "sensor_span": _integer(1),  # against the number of spans: _check_bridge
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

# Keys read when the scenario is read and then resolved away: entry_time becomes
# x_start (MODEL.md section 12), so a written scenario holds positions only.
_POSITION_KEYS = {"entry_time": _number(nullable=True)}
POSITION_KEYS = ("x_start", "entry_time", "direction")  # each vehicle's own, never inherited


def _table(keys: Mapping[str, dict]) -> dict:
    return {"type": "object", "additionalProperties": False, "properties": dict(keys)}


_VEHICLE_KEYS = {**_SECTION_SCHEMAS["vehicle"], **_POSITION_KEYS}
QUARTER_CAR_KEYS = ("m_v", "m_t", "k_s", "c_s")  # a quarter car's own (not a half car's)
HALF_CAR_SCHEMA = {
    "m_b": _POSITIVE, "I_b": _POSITIVE, "a_1": _POSITIVE, "a_2": _POSITIVE,
    "k_s1": _POSITIVE, "c_s1": _NON_NEGATIVE, "m_t1": _POSITIVE,
    "k_s2": _POSITIVE, "c_s2": _NON_NEGATIVE, "m_t2": _POSITIVE,
}
# A named type: vehicle and tire keys, no position.
_TYPE_SCHEMA = _table({
    **{k: v for k, v in _SECTION_SCHEMAS["vehicle"].items() if k not in POSITION_KEYS},
    **HALF_CAR_SCHEMA, "type": _choice(*VEHICLE_TYPES),
    "tire": _table(_SECTION_SCHEMAS["tire"]), "tire2": _table(_SECTION_SCHEMAS["tire"]),
})
# One [[vehicles]] table: the vehicle's keys, its type, its tire and its lane's road.
VEHICLE_SCHEMA = _table({
    **_VEHICLE_KEYS, **HALF_CAR_SCHEMA, "type": {"type": "string"},
    "tire": _table(_SECTION_SCHEMAS["tire"]), "tire2": _table(_SECTION_SCHEMAS["tire"]),
    "road": _table(_SECTION_SCHEMAS["road"]),
})

SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "cbv_cosim scenario",
    "type": "object",
    "additionalProperties": False,
    "properties": {
        **{section: _table(keys) for section, keys in _SECTION_SCHEMAS.items()},
        "vehicle": _table(_VEHICLE_KEYS),
        "vehicles": {"type": "array", "items": VEHICLE_SCHEMA},
        "vehicle_types": {"type": "object", "additionalProperties": _TYPE_SCHEMA},
        "traffic": _table({"file": {"type": ["string", "null"]}}),
    },
}


def key_of_path(path: Iterable[Any]) -> str:
    """``vehicles[3].tire.model`` from the path ``["vehicles", 2, "tire", "model"]``:
    vehicles are numbered from 1, as their result columns (``v3.u_v``)."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part + 1}]"
        else:
            out += f".{part}" if out else str(part)
    return out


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


def _unknown_key_message(path: list, instance: dict, known: Iterable[str],
                         prefix: str = "") -> ScenarioError:
    known = list(known)
    extra = sorted(set(instance) - set(known))[0]
    hint = did_you_mean(extra, known)
    if not path and not prefix:
        return ScenarioError(
            f"[{extra}] is not a scenario section (sections: {', '.join(known)}){hint}", extra
        )
    where = prefix + key_of_path(path)
    key = f"{where}.{extra}"
    return ScenarioError(
        f"{key} is not a scenario key ([{where}] has: {', '.join(known)}){hint}", key
    )


def _schema_error(error, prefix: str = "") -> ScenarioError:
    """One line naming the key, from a jsonschema ValidationError (``prefix``: where
    the validated table sits, e.g. ``"vehicles[2]."``)."""
    path = list(error.absolute_path)
    key = prefix + key_of_path(path)
    kind, bound, value = error.validator, error.validator_value, error.instance
    if kind == "additionalProperties":
        properties = error.schema.get("properties")
        if properties is None:  # a table of named tables: any name goes
            return ScenarioError(f"{key}: {error.message}", key)  # pragma: no cover
        return _unknown_key_message(path, value, properties, prefix)
    if kind == "type":
        expected = bound[0] if isinstance(bound, list) else bound
        if expected == "object":
            what = (f"[{key}]" if key else "the scenario") if len(path) <= 1 and not prefix \
                else key
            return ScenarioError(f"{what} must be a table of keys, got {_fmt(value)}", key)
        if expected == "array":
            return ScenarioError(f"{key} must be a list of tables ([[{key}]]), got "
                                 f"{_fmt(value)}", key)
        return ScenarioError(f"{key} = {_fmt(value)} must be {_TYPE_WORDS[expected]}", key)
    if kind == "enum":
        return ScenarioError(f"{key} = {_fmt(value)} must be {_choices(bound)}", key)
    relation = {
        "exclusiveMinimum": ">", "minimum": ">=", "exclusiveMaximum": "<", "maximum": "<=",
    }.get(kind)
    if relation:
        return ScenarioError(f"{key} = {_fmt(value)} must be {relation} {_fmt(bound)}", key)
    return ScenarioError(f"{key or 'scenario'}: {error.message}", key)  # pragma: no cover


def _check_finite(data: Any, path: tuple = (), prefix: str = "") -> None:
    """JSON Schema bounds do not reject nan (every comparison is false), TOML allows it."""
    items = data.items() if isinstance(data, Mapping) else \
        enumerate(data) if isinstance(data, list) else ()
    for name, value in items:
        if isinstance(value, float) and not math.isfinite(value):
            key = prefix + key_of_path((*path, name))
            raise ScenarioError(f"{key} = {_fmt(value)} must be a finite number", key)
        if isinstance(value, Mapping | list):
            _check_finite(value, (*path, name), prefix)


def _validator(schema: dict = SCHEMA):
    return jsonschema.Draft202012Validator(schema)


def _validate_schema(data: Mapping, schema: dict = SCHEMA, prefix: str = "") -> None:
    _check_finite(data, (), prefix)
    errors = sorted(_validator(schema).iter_errors(data),
                    key=lambda e: list(map(str, e.path)))
    if not errors:
        return
    first = _schema_error(errors[0], prefix)
    others = sorted({_schema_error(e, prefix).key or "scenario" for e in errors[1:]}
                    - {first.key})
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
    if "array" in kinds:  # lists of numbers (bridge.spans, .segments): tuples of floats
        return tuple(tuple(map(float, v)) if isinstance(v, list) else float(v)
                     for v in value)
    return value
