"""The sweep file, read and checked once, into the list of tasks it asks for
(CONTRACT.md, "Sweep file (TOML) for `cbv sweep`").

    base = "paper_pt1.toml"        # optional, relative to this file
    seeds = 3                      # road.seed = 0, 1, 2 for every combination
    [axes]
    "vehicle.speed" = [5.0, 10.0]
    "tire.model" = ["NSST", "RNMST"]
    [set]
    "coupling.method" = "monolithic"

Every task's scenario is checked here, on the client, before anything is
submitted, so a wrong value fails in one line naming its axis rather than as N
failed rows. Each task is named by :func:`task_id`, a hash of its scenario as run
(every key) and of the project's version: the name under which its row is kept,
so that a second run of the same sweep knows what is already done.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from cbv_cosim import __version__
from cbv_cosim.scenario import (
    SCHEMA,
    VEHICLE_SCHEMA,
    ScenarioError,
    _fmt,
    _read_toml,
    _resolve_road_file,
    apply_overrides,
    did_you_mean,
    expand_traffic,
    get_key,
    load_scenario,
    resolve_file,
    scenario_from_dict,
    scenario_to_dict,
    split_key,
)

SWEEP_KEYS = ("base", "seeds", "axes", "set")
TASK_ID_LENGTH = 16  # hex digits of the hash: 64 bits, no collision in any real sweep


class SweepError(ScenarioError):
    """A sweep file the project cannot accept: one line naming the key and the file."""


@dataclass(frozen=True)
class Sweep:
    path: Path
    base: Path | None
    seeds: int | None  # None: every task keeps the road.seed of its scenario
    axes: dict[str, list[Any]]  # "section.key" -> values, in file order
    overrides: dict[str, Any]  # the [set] table, "section.key" -> value


@dataclass(frozen=True)
class Task:
    """One run: a validated scenario as a plain dict (picklable, read by ``api.run``)."""

    index: int
    scenario: dict[str, dict[str, Any]]
    labels: dict[str, Any]  # axis key -> value as run
    seed: int
    task_id: str  # see task_id(): the name of its row in the results store


def task_id(scenario: Mapping[str, Any], road_file_hash: str | None = None) -> str:
    """The stable name of a task: a hash of every key of its scenario as run, of the
    project's version (another version may compute other numbers) and, for a road
    file, of the file's bytes (the same name with other heights is another task)."""
    identity: dict[str, Any] = {"cbv_cosim": __version__, "scenario": scenario}
    if road_file_hash is not None:
        identity["road_file_sha256"] = road_file_hash
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:TASK_ID_LENGTH]


def _check_top_level(data: Mapping[str, Any], path: Path) -> None:
    for key in data:
        if key in SWEEP_KEYS:
            continue
        sections = SCHEMA["properties"]
        if key in sections:
            keys = sections[key].get("properties")
            example = f"{key}.{next(iter(keys))}" if keys else "vehicles[1].speed"
            hint = f'; scenario keys go in [set] (e.g. "{example}") or in the base file'
        else:
            near = get_close_matches(key, SWEEP_KEYS, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
        raise SweepError(
            f"{key} is not a sweep key (keys: {', '.join(SWEEP_KEYS)}){hint} (in {path})", key
        )


def _flatten(table: Any, where: str, path: Path) -> dict[str, Any]:
    """``{"vehicle.speed": v}`` from either spelling of TOML: the quoted key
    ``"vehicle.speed" = v`` or the dotted ``vehicle.speed = v`` (a nested table)."""
    if not isinstance(table, Mapping):
        raise SweepError(f"[{where}] must be a table of section.key entries, got {_fmt(table)} "
                         f"(in {path})", where)
    flat: dict[str, Any] = {}
    for key, value in table.items():
        items = (
            [(f"{key}.{sub}", v) for sub, v in value.items()]
            if isinstance(value, Mapping) and "." not in key
            else [(key, value)]
        )
        for dotted, v in items:
            if dotted in flat:
                raise SweepError(f'[{where}] "{dotted}" is given twice (in {path})', dotted)
            flat[dotted] = v
    return flat


def _check_scenario_key(key: str, where: str, path: Path) -> None:
    """``key`` names a scenario key (``section.key`` or one listed vehicle's
    ``vehicles[J].key``, ``vehicles[J].tire.key``, ``vehicles[J].road.key``), else one
    line with the nearest one."""
    parts = split_key(key)
    sections = SCHEMA["properties"]
    table_key = re.match(r"^vehicles\[[1-9]\d*\]\.(\w+)\.\w+$", key)
    if parts is None and table_key:  # vehicles[J].tyre.model
        name = table_key.group(1)
        raise SweepError(
            f'{where} "{key}": {name} is not a table of a listed vehicle (tables: tire, road)'
            f"{did_you_mean(name, ('tire', 'road'))} (in {path})", key,
        )
    if parts is None:
        raise SweepError(
            f'{where} "{key}" must be section.key or vehicles[J].key, e.g. "vehicle.speed" '
            f'or "vehicles[2].speed" (in {path})', key
        )
    if parts[0] == "vehicles":
        table, names = VEHICLE_SCHEMA, parts[2:]
        where_table = f"vehicles[{parts[1] + 1}]"
        for name in names[:-1]:  # tire or road (split_key allows no other)
            table, where_table = table["properties"][name], f"{where_table}.{name}"
        keys = [k for k, v in table["properties"].items() if "properties" not in v]
        name = names[-1]
        if name not in keys:
            raise SweepError(
                f'{where} "{key}" is not a scenario key ([{where_table}] has: '
                f"{', '.join(keys)}){did_you_mean(name, keys, f'{where_table}.')} (in {path})",
                key,
            )
        return
    section, name = parts
    if section not in sections or "properties" not in sections[section]:
        known = [s for s, v in sections.items() if "properties" in v]
        raise SweepError(
            f'{where} "{key}": [{section}] is not a scenario section (sections: '
            f"{', '.join(known)}){did_you_mean(section, known)} (in {path})", key,
        )
    keys = sections[section]["properties"]
    if name not in keys:
        raise SweepError(
            f'{where} "{key}" is not a scenario key ([{section}] has: {", ".join(keys)})'
            f"{did_you_mean(name, keys, f'{section}.')} (in {path})", key,
        )


def _check_axis_values(key: str, values: Any, path: Path) -> list[Any]:
    if not isinstance(values, list) or not values:
        raise SweepError(
            f'axis "{key}" = {_fmt(values)} must be a non-empty array of values, '
            f"e.g. [5.0, 10.0] (in {path})", key,
        )
    for i, value in enumerate(values):
        if value in values[:i]:  # a repeated value would run the same tasks twice
            raise SweepError(f'axis "{key}" lists {_fmt(value)} twice (in {path})', key)
    return values


def _check_seeds(value: Any, path: Path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepError(f"seeds = {_fmt(value)} must be an integer >= 1 (in {path})", "seeds")
    return value


def _is_file_key(key: str) -> bool:
    return key in ("road.file", "traffic.file") or (
        key.startswith("vehicles[") and key.endswith("].road.file"))


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (its keys; the tasks are checked by :func:`plan_tasks`)."""
    path = Path(path)
    data = _read_toml(path, "sweep", SweepError)
    _check_top_level(data, path)
    folder = path.parent

    base = data.get("base")
    if base is not None and (not isinstance(base, str) or not base):
        raise SweepError(f"base = {_fmt(base)} must be the path of a scenario file (in {path})",
                         "base")
    base_path = None if base is None else folder / Path(base).expanduser()

    seeds = None if "seeds" not in data else _check_seeds(data["seeds"], path)
    axes = _flatten(data.get("axes", {}), "axes", path)
    overrides = _flatten(data.get("set", {}), "set", path)
    for key in axes:
        _check_scenario_key(key, "axis", path)
        axes[key] = _check_axis_values(key, axes[key], path)
    for key in overrides:
        _check_scenario_key(key, "[set]", path)
    both = [key for key in axes if key in overrides]
    if both:
        raise SweepError(f'"{both[0]}" is both an axis and in [set] (in {path})', both[0])
    if seeds is not None and ("road.seed" in axes or "road.seed" in overrides):
        raise SweepError(
            f'seeds sets road.seed = 0..seeds-1: give either seeds or "road.seed" (in {path})',
            "seeds",
        )
    for key in axes:  # file names relative to this file: road.file, vehicles[J].road.file
        if _is_file_key(key):
            axes[key] = [resolve_file(v, folder) for v in axes[key]]
    for key in overrides:
        if _is_file_key(key):
            overrides[key] = resolve_file(overrides[key], folder)
    return Sweep(path=path, base=base_path, seeds=seeds, axes=axes, overrides=overrides)


def _base_scenario(sweep: Sweep) -> dict[str, Any]:
    """The base file's keys as written (file names resolved, a traffic file's rows
    appended to [[vehicles]]), so that a task is ``cbv run BASE --set ...``: an axis on
    ``vehicle.speed`` reaches the listed vehicles that inherit it, an entry time stays
    an entry time."""
    if sweep.base is None:
        return {}
    try:
        load_scenario(sweep.base)  # the base alone is valid and its files exist
        data = _read_toml(sweep.base)
        _resolve_road_file(data, sweep.base.parent)
        return expand_traffic(data)
    except ScenarioError as exc:
        raise SweepError(f"base: {exc} (in {sweep.path})", exc.key) from None


def _task_error(exc: ScenarioError, sweep: Sweep, labels: Mapping[str, Any],
                seed: int | None) -> SweepError:
    """The scenario error of one task, told by where its value came from."""
    key = exc.key
    if key in labels:
        origin = f'axis "{key}" = {_fmt(labels[key])}'
    elif key in sweep.overrides:
        origin = f'[set] "{key}"'
    else:
        parts = [f"{k} = {_fmt(v)}" for k, v in labels.items()]
        if seed is not None:
            parts.append(f"seed {seed}")
        origin = "the task " + ", ".join(parts) if parts else "every task"
    return SweepError(f"{exc} ({origin} in {sweep.path})", key)


class _RoadFiles:
    """The hash of each road file the tasks read, each file read once; a missing one
    fails here, not in every task that reads it."""

    def __init__(self) -> None:
        self._hashes: dict[str, str] = {}

    def hash_of(self, data: Mapping[str, Any]) -> str | None:
        """The hash of the road file of ``[road]`` and, when listed vehicles read files
        of their own, one hash over every lane's file."""
        lanes = [("road", data.get("road", {}))] + [
            (f"vehicles[{j}].road", v["road"]) for j, v in enumerate(data.get("vehicles", []), 1)
            if "road" in v]
        hashes = {key: self._hash(key, road) for key, road in lanes if road.get("type") == "file"}
        if not hashes:
            return None
        if list(hashes) == ["road"]:
            return hashes["road"]
        text = json.dumps(hashes, sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def _hash(self, key: str, road: Mapping[str, Any]) -> str:
        name = road["file"]
        if name not in self._hashes:
            try:
                content = Path(name).read_bytes()
            except OSError:
                raise ScenarioError(f"{key}.file = {_fmt(name)} not found",
                                    f"{key}.file") from None
            self._hashes[name] = hashlib.sha256(content).hexdigest()
        return self._hashes[name]


def _as_run(data: Mapping[str, Any], key: str, value: Any) -> Any:
    run = get_key(data, key)
    if run is None and isinstance(value, int) and not isinstance(value, bool):
        return float(value)  # entry_time, a real
    return value if run is None else run


def _plan_task(sweep: Sweep, base: Mapping[str, Any], index: int, labels: dict[str, Any],
               seed: int | None, road_files: _RoadFiles) -> Task:
    overrides = {**sweep.overrides, **labels}
    if seed is not None:
        overrides["road.seed"] = seed
    try:
        scenario = scenario_from_dict(apply_overrides(base, overrides))
        data = scenario_to_dict(scenario)
        road_hash = road_files.hash_of(data)
    except ScenarioError as exc:
        raise _task_error(exc, sweep, labels, seed) from None
    # The axis values as run (5 becomes 5.0 where a real is wanted): one type per column;
    # a key resolved away (entry_time, into x_start) keeps its value as given.
    as_run = {key: _as_run(data, key, value) for key, value in labels.items()}
    return Task(index, data, as_run, scenario.road.seed, task_id(data, road_hash))


def plan_tasks(sweep: Sweep) -> list[Task]:
    """Every combination of the axes (in file order, the last varying fastest), times
    the seeds; each task's scenario validated here, before anything runs."""
    base = _base_scenario(sweep)
    seeds: Sequence[int | None] = [None] if sweep.seeds is None else range(sweep.seeds)
    road_files = _RoadFiles()
    tasks: list[Task] = []
    for values in itertools.product(*sweep.axes.values()):
        labels = dict(zip(sweep.axes, values, strict=True))
        for seed in seeds:
            tasks.append(_plan_task(sweep, base, len(tasks), labels, seed, road_files))
    return tasks


def sweep_info(tasks: Sequence[Task], sweep: Sweep | None = None) -> dict[str, Any]:
    """What was swept, as plain JSON data: kept with the results table, read by the report."""
    axes: dict[str, list[Any]] = {key: [] for key in (tasks[0].labels if tasks else {})}
    for task in tasks:
        for key, value in task.labels.items():
            if value not in axes[key]:
                axes[key].append(value)
    seeds = sorted({t.seed for t in tasks})
    info: dict[str, Any] = {"cbv_cosim": __version__, "tasks": len(tasks), "axes": axes,
                            "seeds": len(seeds), "seed_range": seeds[:1] + seeds[-1:]}
    if sweep is not None:
        info.update(sweep_file=str(sweep.path), set=sweep.overrides,
                    base=None if sweep.base is None else str(sweep.base))
    return info
