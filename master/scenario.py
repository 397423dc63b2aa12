"""The scenario: one typed object, built and validated once at the edge (CLI or API).

Sections and keys are those of CONTRACT.md; every default is MODEL.md section 10
(an empty scenario is the paper's PT1 case with RNMST and 250 springs). The
dataclasses are :mod:`cbv_cosim.scenario_types`, the JSON Schema and its messages
:mod:`cbv_cosim.scenario_schema`; here the rules that tie keys together, the vehicle
list and traffic files, ``--set`` overrides and reading TOML files. Every name of
those two modules a caller needs is importable from here.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

from cbv_cosim.bridge.beams import deck_of
from cbv_cosim.bridge.continuous import file_beam, read_modes_file
from cbv_cosim.common.errors import ModelError
from cbv_cosim.scenario_schema import (
    _FIELD_OF_KEY,
    _KEY_OF_FIELD,
    _SECTION_SCHEMAS,
    _SECTIONS,
    _VEHICLE_KEYS,
    COUPLING_METHODS,
    DIRECTIONS,
    HALF_CAR_SCHEMA,
    MAX_STEPS,
    POSITION_KEYS,
    QUARTER_CAR_KEYS,
    ROAD_CLASSES,
    ROAD_TYPES,
    SCHEMA,
    VEHICLE_SCHEMA,
    ScenarioError,
    _coerce,
    _fmt,
    _validate_schema,
    did_you_mean,
    key_of_path,
)
from cbv_cosim.scenario_types import (
    VEHICLE_TYPES,
    BridgeConfig,
    CouplingConfig,
    HalfCarConfig,
    RoadConfig,
    Scenario,
    SimulationConfig,
    TireConfig,
    VehicleConfig,
    VehicleSpec,
)
from cbv_cosim.traffic import TrafficError, read_traffic


def _check_vehicle(spec: VehicleSpec, road: RoadConfig, b: BridgeConfig, has_stop: bool,
                   where: tuple[str, str, str], origin: str) -> None:
    """The rules tying one vehicle's keys together; ``where``: the prefixes of its
    vehicle, tire and road keys (``vehicle``, ``tire``, ``road`` or ``vehicles[2]``, ...)."""
    v = spec.vehicle
    vk, tk, rk = where
    for t, name in zip(spec.tires, (tk, f"{vk}.tire2"), strict=False):
        if t.model == "RNMST" and not t.footprint_length < 2.0 * t.radius:
            raise ScenarioError(
                f"{name}.footprint_length = {t.footprint_length:g} must be < 2*{name}.radius "
                f"= {2.0 * t.radius:g} for RNMST (MODEL.md section 4){origin}",
                f"{name}.footprint_length",
            )
    if not road.n_min < road.n_max:
        raise ScenarioError(
            f"{rk}.n_min = {road.n_min:g} must be < {rk}.n_max = {road.n_max:g}{origin}",
            f"{rk}.n_min",
        )
    if road.type == "file" and not road.file:
        raise ScenarioError(f'{rk}.file is required when {rk}.type = "file"{origin}',
                            f"{rk}.file")
    if road.type != "file" and road.file:
        raise ScenarioError(
            f'{rk}.file is set but {rk}.type = "{road.type}"; set {rk}.type = "file" to use '
            f"it{origin}", f"{rk}.file",
        )
    if not has_stop:
        entering_left = v.sign > 0
        if entering_left and not v.x_start < b.length:
            raise ScenarioError(
                f"{vk}.x_start = {v.x_start:g} must be < bridge.length = {b.length:g} "
                f"unless simulation.stop_time is set{origin}", f"{vk}.x_start",
            )
        if not entering_left and not v.x_start > 0.0:
            raise ScenarioError(
                f"{vk}.x_start = {v.x_start:g} must be > 0 for a vehicle driving right to "
                f"left unless simulation.stop_time is set{origin}", f"{vk}.x_start",
            )


def _check_consistency(s: Scenario, origins: tuple[str, ...] = ()) -> None:
    """Rules that tie several keys together (JSON Schema cannot compare values)."""
    b, sim = s.bridge, s.simulation
    has_stop = sim.stop_time is not None
    if s.vehicles:
        for j, spec in enumerate(s.vehicles, start=1):
            vk = f"vehicles[{j}]"
            rk = f"{vk}.road" if spec.road is not None else "road"
            origin = f" ({origins[j - 1]})" if j <= len(origins) and origins[j - 1] else ""
            _check_vehicle(spec, s.road_of(spec), b, has_stop, (vk, f"{vk}.tire", rk), origin)
    else:
        _check_vehicle(s.fleet[0], s.road, b, has_stop, ("vehicle", "tire", "road"), "")
    _check_bridge(b)
    if b.sensor_x is not None and not 0.0 <= b.sensor_x <= b.length:
        raise ScenarioError(
            f"bridge.sensor_x = {b.sensor_x:g} must be in [0, bridge.length = {b.length:g}]",
            "bridge.sensor_x",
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


def _config(section: str, given: Mapping[str, Any]):
    """The dataclass of ``section`` from its TOML keys (validated)."""
    cls = _SECTIONS[section]
    return cls(**{_FIELD_OF_KEY.get((section, key), key): _coerce(section, key, value)
                  for key, value in given.items()})


def _resolve_position(table: Mapping[str, Any], length: float, key: str,
                      origin: str = "") -> dict[str, Any]:
    """The vehicle keys with ``entry_time`` turned into ``x_start`` (MODEL.md section 12);
    a right-to-left vehicle without either enters at ``x = L``."""
    out = {k: v for k, v in table.items() if k != "entry_time"}
    entry = table.get("entry_time")
    rtl = table.get("direction") == "right-to-left"
    if entry is not None:
        if table.get("x_start") is not None:
            raise ScenarioError(f"{key}.x_start and {key}.entry_time are both set: give one"
                                f"{origin}", f"{key}.entry_time")
        speed = float(table.get("speed", VehicleConfig.speed))
        # 0.0 - ...: an entry at t = 0 starts at x = 0.0, not -0.0
        out["x_start"] = length + speed * float(entry) if rtl else 0.0 - speed * float(entry)
    elif rtl and table.get("x_start") is None:
        out["x_start"] = length
    return out


def _bridge_length(data: Mapping[str, Any]) -> float:
    """The deck length: the sum of ``bridge.spans`` when given, else ``bridge.length``."""
    bridge = data.get("bridge", {})
    if bridge.get("spans"):
        return float(sum(float(s) for s in bridge["spans"]))
    return float(bridge.get("length", BridgeConfig.length))


def _resolve_bridge(given: dict[str, Any]) -> dict[str, Any]:
    """``length`` from ``spans`` (MODEL.md section 13): their sum, which a given
    ``length`` must equal."""
    if not given.get("spans"):
        return given
    total = float(sum(float(s) for s in given["spans"]))
    if "length" in given and abs(float(given["length"]) - total) > 1e-9 * total:
        raise ScenarioError(
            f"bridge.length = {float(given['length']):g} but bridge.spans add up to "
            f"{total:g} m: leave length out or make it their sum", "bridge.length")
    return {**given, "length": total}


def _check_bridge(b: BridgeConfig) -> None:
    """The rules tying the bridge keys together (MODEL.md section 13)."""
    try:
        deck_of({"length": b.length, "E": b.E, "I": b.I, "A": b.A, "rho": b.rho,
                 "spans": b.fmu_spans, "segments": b.fmu_segments})
    except ModelError as exc:
        raise ScenarioError(f"bridge.{exc}", "bridge.segments") from None
    if not b.sensor_span <= len(b.span_lengths):
        raise ScenarioError(f"bridge.sensor_span = {b.sensor_span} must be at most the "
                            f"number of spans, {len(b.span_lengths)}", "bridge.sensor_span")
    if b.damping_ratios is not None and len(b.damping_ratios) != b.modes:
        raise ScenarioError(f"bridge.damping_ratios has {len(b.damping_ratios)} values for "
                            f"bridge.modes = {b.modes}: give one per mode",
                            "bridge.damping_ratios")
    if b.damping_ratios is not None and b.rayleigh is not None:
        raise ScenarioError("bridge.damping_ratios and bridge.rayleigh are both set: give "
                            "one", "bridge.rayleigh")
    if b.modes_file is not None:
        if b.mode_shapes == "fe":
            raise ScenarioError('bridge.mode_shapes = "fe" and bridge.modes_file are both '
                                "set: give one", "bridge.mode_shapes")
        try:
            file_beam(read_modes_file(b.modes_file), b.modes, b.length)
        except ModelError as exc:
            raise ScenarioError(f"bridge.modes_file: {exc}", "bridge.modes_file") from None


def _vehicle_list(data: Mapping[str, Any], tables: list[Mapping[str, Any]],
                  origins: list[str]) -> tuple[VehicleSpec, ...]:
    """The [[vehicles]] tables (validated) resolved over [vehicle], [tire], [road] and
    the named [vehicle_types]."""
    base_vehicle = {k: v for k, v in data.get("vehicle", {}).items() if k not in POSITION_KEYS}
    base_tire = dict(data.get("tire", {}))
    base_road = dict(data.get("road", {}))
    types = data.get("vehicle_types", {})
    length = _bridge_length(data)
    specs = []
    for j, table in enumerate(tables, start=1):
        key = f"vehicles[{j}]"
        origin = f" ({origins[j - 1]})" if origins[j - 1] else ""
        kind: Mapping[str, Any] = {}
        name = table.get("type")
        if name is not None and name not in VEHICLE_TYPES:
            if name not in types:
                known = ", ".join([*VEHICLE_TYPES, *types])
                raise ScenarioError(
                    f"{key}.type = {_fmt(name)} is neither a vehicle type nor a "
                    f"[vehicle_types] entry ({known}){did_you_mean(name, [*VEHICLE_TYPES, *types])}"
                    f"{origin}", f"{key}.type")
            kind = types[name]
        model = name if name in VEHICLE_TYPES else kind.get("type", "quarter_car")
        nested = ("type", "tire", "tire2", "road")
        own = {k: v for k, v in table.items() if k not in nested}
        merged = {**{k: v for k, v in kind.items() if k not in nested}, **own}
        wrong = QUARTER_CAR_KEYS if model == "half_car" else tuple(HALF_CAR_SCHEMA)
        for k in wrong:
            if k in merged:
                has = ", ".join(HALF_CAR_SCHEMA) if model == "half_car" else \
                    ", ".join(QUARTER_CAR_KEYS)
                raise ScenarioError(
                    f"{key}.{k} is not a key of a {model.replace('_', ' ')} (it has {has})"
                    f"{origin}", f"{key}.{k}")
        half = {k: merged.pop(k) for k in list(merged) if k in HALF_CAR_SCHEMA}
        vehicle = {**base_vehicle, **merged}
        if model == "half_car":  # the quarter car's masses of [vehicle] are not a half car's
            vehicle = {k: v for k, v in vehicle.items() if k not in QUARTER_CAR_KEYS}
        tire = {**base_tire, **kind.get("tire", {}), **table.get("tire", {})}
        tire2 = {**tire, **kind.get("tire2", {}), **table.get("tire2", {})}
        if model != "half_car" and ("tire2" in table or "tire2" in kind):
            raise ScenarioError(f"{key}.tire2 is the rear tire of a half car: set "
                                f'{key}.type = "half_car"{origin}', f"{key}.tire2")
        road = None
        if "road" in table:
            road = _config("road", {**base_road, **table["road"]})
        specs.append(VehicleSpec(
            vehicle=_config("vehicle", _resolve_position(vehicle, length, key, origin)),
            tire=_config("tire", tire), road=road,
            half_car=HalfCarConfig(**{k: float(v) for k, v in half.items()})
            if model == "half_car" else None,
            tire2=_config("tire", tire2) if model == "half_car" else None,
        ))
    return tuple(specs)


def _traffic_tables(data: Mapping[str, Any]) -> tuple[list[dict], list[str]]:
    """The rows of ``traffic.file`` as [[vehicles]] tables, each checked against the
    vehicle schema with errors naming the file, the row and the column."""
    name = data.get("traffic", {}).get("file")
    if not name:
        return [], []
    tables, origins = [], []
    try:
        rows = read_traffic(name, _traffic_columns())
    except TrafficError as exc:  # a ScenarioError, as any problem of the scenario's input
        raise ScenarioError(str(exc), "traffic.file") from None
    for row in rows:
        try:
            _validate_schema(row.table, VEHICLE_SCHEMA)
        except ScenarioError as exc:
            raise ScenarioError(f"{name}: row {row.number} (line {row.line}), column "
                                f"{exc.key}: {exc}", "traffic.file") from None
        tables.append(row.table)
        origins.append(f"{Path(name).name} row {row.number}")
    return tables, origins


def _traffic_columns() -> dict[str, str]:
    """Column name -> ``number``, ``integer`` or ``string``: the keys a traffic file
    may give, as in a [[vehicles]] table (``tire.model``, ``road.seed``)."""
    def kind(schema: dict) -> str:
        types = schema.get("type", "string")
        types = types if isinstance(types, list) else [types]
        return next(t for t in types if t != "null")

    columns = {k: kind(v) for k, v in {**_VEHICLE_KEYS, **HALF_CAR_SCHEMA}.items()}
    columns["type"] = "string"
    for section, keys in (("tire", "tire"), ("tire2", "tire"), ("road", "road")):
        columns.update({f"{section}.{k}": kind(v) for k, v in _SECTION_SCHEMAS[keys].items()})
    return columns


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """A validated Scenario from nested ``{section: {key: value}}`` (TOML keys)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"the scenario must be a table of sections, got {_fmt(data)}")
    _validate_schema(data)
    length = _bridge_length(data)
    parts: dict[str, Any] = {}
    for section in _SECTIONS:
        given = dict(data.get(section, {}))
        if section == "vehicle":
            given = _resolve_position(given, length, "vehicle")
        if section == "bridge":
            given = _resolve_bridge(given)
        parts[section] = _config(section, given)
    tables = list(data.get("vehicles", []))
    origins = [""] * len(tables)
    more, more_origins = _traffic_tables(data)
    tables += more
    origins += more_origins
    if tables:
        parts["vehicles"] = _vehicle_list(data, tables, origins)
    scenario = Scenario(**parts)
    _check_consistency(scenario, tuple(origins))
    return scenario


def _section_dict(section: str, config) -> dict[str, Any]:
    return {
        _KEY_OF_FIELD.get((section, f.name), f.name): _listed(getattr(config, f.name))
        for f in fields(config)
        if getattr(config, f.name) is not None
    }


def _listed(value: Any) -> Any:
    """Tuples (bridge.spans, .segments) as the lists TOML and JSON write."""
    return [_listed(v) for v in value] if isinstance(value, tuple) else value


def scenario_to_dict(s: Scenario) -> dict[str, Any]:
    """Nested ``{section: {key: value}}`` with TOML keys; unset optional keys are left out,
    so the result is valid TOML and JSON and ``scenario_from_dict`` reads it back equal.
    Listed vehicles are written whole (a traffic file's rows too, named types resolved)."""
    out: dict[str, Any] = {section: _section_dict(section, getattr(s, section))
                           for section in _SECTIONS}
    if s.vehicles:
        out["vehicles"] = []
        for spec in s.vehicles:
            table = {**_section_dict("vehicle", spec.vehicle),
                     "tire": _section_dict("tire", spec.tire)}
            if spec.half_car is not None:
                for k in QUARTER_CAR_KEYS:
                    del table[k]
                table.update(type="half_car", **{f.name: getattr(spec.half_car, f.name)
                                                 for f in fields(spec.half_car)})
                table["tire2"] = _section_dict("tire", spec.tires[1])
            if spec.road is not None:
                table["road"] = _section_dict("road", spec.road)
            out["vehicles"].append(table)
    return out


def validate(s: Scenario) -> Scenario:
    """Check a Scenario built in Python (the dataclasses themselves do not check)."""
    return scenario_from_dict(scenario_to_dict(s))


_VEHICLE_KEY = re.compile(r"^vehicles\[(\d+)\]\.((?:tire2?\.|road\.)?[A-Za-z_]\w*)$")


def split_key(key: str) -> tuple[Any, ...] | None:
    """The path of a dotted scenario key, or None if it is not one: ``section.key``, or
    one listed vehicle's ``vehicles[J].key``, ``vehicles[J].tire.key``,
    ``vehicles[J].tire2.key``, ``vehicles[J].road.key`` (J from 1) ->
    ``("vehicles", J - 1, "tire", "key")``."""
    m = _VEHICLE_KEY.match(key)
    if m:
        j = int(m.group(1))
        return ("vehicles", j - 1, *m.group(2).split(".")) if j >= 1 else None
    section, dot, name = key.partition(".")
    if not (dot and section and name) or "." in name or "[" in key or section == "vehicles":
        return None  # vehicles.key: which vehicle? (vehicles[J].key)
    return (section, name)


def parse_override(text: str) -> tuple[str, Any]:
    """``section.key=value`` -> (``section.key``, value): the value is read as TOML,
    and as a plain string when it is not TOML (so ``tire.model=NSST`` needs no quotes)."""
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or split_key(key) is None:
        raise ScenarioError(
            f"--set {text!r}: expected section.key=value, e.g. tire.model=NSST "
            "or vehicles[2].speed=10", key or None
        )
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def expand_traffic(data: Mapping[str, Any]) -> dict:
    """A copy of ``data`` with the rows of ``traffic.file`` appended to [[vehicles]], so
    that each can be addressed as ``vehicles[J]``."""
    out = copy.deepcopy(dict(data))
    traffic = out.get("traffic")
    if isinstance(traffic, dict) and traffic.get("file"):
        _validate_schema({"traffic": traffic})
        tables, _ = _traffic_tables(out)
        vehicles = out.setdefault("vehicles", [])
        if not isinstance(vehicles, list):
            raise ScenarioError(f"vehicles must be a list of tables ([[vehicles]]), got "
                                f"{_fmt(vehicles)}", "vehicles")
        vehicles.extend(tables)
        del out["traffic"]
    return out


def get_key(data: Mapping[str, Any], key: str) -> Any:
    """The value of a dotted key in scenario data (None if unset)."""
    node: Any = data
    for part in split_key(key) or ():
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict:
    """A copy of ``data`` with ``{"section.key": value}`` set (validated later, as file keys);
    ``vehicles[J].key`` sets a key of the J-th listed vehicle (a traffic file's rows count,
    after the [[vehicles]] tables)."""
    out = copy.deepcopy(dict(data))
    if any(k.startswith("vehicles[") for k in overrides):
        out = expand_traffic(out)
    for dotted, value in overrides.items():
        path = split_key(dotted)
        if path is None:
            raise ScenarioError(f"{dotted!r} is not a scenario key: expected section.key or "
                                "vehicles[J].key", dotted)
        if path[0] == "vehicles":
            vehicles = out.get("vehicles", [])
            j = path[1]
            if not isinstance(vehicles, list) or j >= len(vehicles):
                n = len(vehicles) if isinstance(vehicles, list) else 0
                raise ScenarioError(f"{dotted}: the scenario lists {n} vehicle"
                                    f"{'' if n == 1 else 's'} ([[vehicles]])", dotted)
            table = vehicles[j]
            for part in path[2:-1]:
                table = table.setdefault(part, {})
            table[path[-1]] = value
            continue
        section, key = path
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
    """Relative file names of the scenario (road, traffic, each vehicle's road) taken
    relative to ``base``."""
    tables = [data.get("road"), data.get("traffic")]
    vehicles = data.get("vehicles")
    if isinstance(vehicles, list):
        tables += [v.get("road") for v in vehicles if isinstance(v, dict)]
    for table in tables:
        if isinstance(table, dict) and "file" in table:
            table["file"] = resolve_file(table["file"], base)


def load_scenario(path: str | Path | None = None, overrides: Iterable[str] = ()) -> Scenario:
    """Read a scenario file (None: the defaults), apply ``--set`` overrides, validate.

    A relative ``road.file`` is taken relative to the scenario file's folder; given
    with ``--set`` it is relative to the current folder, like any command-line path.
    """
    path = None if path is None else Path(path)
    data = _read_toml(path) if path is not None else {}
    _resolve_road_file(data, path.parent if path is not None else Path.cwd())
    parsed = dict(parse_override(item) for item in overrides)
    for key, value in parsed.items():
        if key.endswith("road.file") or key == "traffic.file":
            if isinstance(value, str) and value:
                parsed[key] = str(Path(value).expanduser().resolve())
    data = apply_overrides(data, parsed)
    try:
        scenario = scenario_from_dict(data)
    except ScenarioError as exc:
        from_set = exc.key is not None and any(
            k == exc.key or k.startswith(f"{exc.key}.") for k in parsed
        )
        origin = " (from --set)" if from_set else f" (in {path})" if path else ""
        raise ScenarioError(f"{exc}{origin}", exc.key) from None
    lanes = [("road", scenario.road)] + [
        (f"vehicles[{j}].road", spec.road) for j, spec in enumerate(scenario.vehicles, 1)
        if spec.road is not None]
    for key, road in lanes:
        if road.type == "file" and road.file and not Path(road.file).is_file():
            origin = " (from --set)" if f"{key}.file" in parsed or path is None \
                else f" (in {path})"
            raise ScenarioError(f"{key}.file = {_fmt(road.file)} not found{origin}",
                                f"{key}.file")
    return scenario


__all__ = [
    "COUPLING_METHODS", "DIRECTIONS", "HALF_CAR_SCHEMA", "MAX_STEPS", "POSITION_KEYS",
    "QUARTER_CAR_KEYS", "ROAD_CLASSES", "ROAD_TYPES", "SCHEMA", "VEHICLE_SCHEMA",
    "VEHICLE_TYPES", "BridgeConfig", "CouplingConfig", "HalfCarConfig", "RoadConfig",
    "Scenario", "ScenarioError", "SimulationConfig", "TireConfig", "VehicleConfig",
    "VehicleSpec", "_SECTIONS", "_SECTION_SCHEMAS", "_fmt", "apply_overrides",
    "did_you_mean", "expand_traffic", "get_key", "key_of_path", "load_scenario",
    "parse_override", "resolve_file", "scenario_from_dict", "scenario_to_dict", "split_key",
    "validate",
]
