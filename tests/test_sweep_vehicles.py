"""Sweep axes and [set] keys on one listed vehicle's key (``vehicles[J].key``):
planning only, nothing runs."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from cbv_cosim.scenario import load_scenario, scenario_to_dict
from cbv_cosim.sweep.plan import SweepError, load_sweep, plan_tasks

L = 25.0

BASE = """
    [vehicle_types.car]
    m_v = 1.2e3
    tire = { k_t = 8.0e5, footprint_length = 0.15 }
    [vehicle]
    m_v = 3.0e4
    [tire]
    model = "NMST"
    n_springs = 5
    [[vehicles]]
    speed = 10.0
    entry_time = 0.0
    [[vehicles]]
    type = "car"
    direction = "right-to-left"
    speed = 20.0
    entry_time = 1.0
    [traffic]
    file = "traffic.csv"
"""
TRAFFIC = "entry_time,direction,speed,type\n2.0,left-to-right,15,car\n"


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
    return path


def sweep_file(folder: Path, text: str) -> Path:
    write(folder, "cases/base.toml", BASE)
    write(folder, "cases/traffic.csv", TRAFFIC)
    return write(folder, "sweep.toml", 'base = "cases/base.toml"\n' + textwrap.dedent(text))


def plan(folder: Path, text: str):
    return plan_tasks(load_sweep(sweep_file(folder, text)))


def test_an_axis_on_one_vehicle(tmp_path):
    tasks = plan(tmp_path, """
        [axes]
        "vehicles[2].speed" = [5, 10.0]
        "vehicles[1].tire.model" = ["NSST", "NMST"]
    """)
    assert [t.labels for t in tasks] == [
        {"vehicles[2].speed": 5.0, "vehicles[1].tire.model": "NSST"},
        {"vehicles[2].speed": 5.0, "vehicles[1].tire.model": "NMST"},
        {"vehicles[2].speed": 10.0, "vehicles[1].tire.model": "NSST"},
        {"vehicles[2].speed": 10.0, "vehicles[1].tire.model": "NMST"},
    ]
    assert all(isinstance(t.labels["vehicles[2].speed"], float) for t in tasks)  # as run
    for t in tasks:
        first, second, third = t.scenario["vehicles"]
        assert second["speed"] == t.labels["vehicles[2].speed"]
        assert first["tire"]["model"] == t.labels["vehicles[1].tire.model"]
        assert (first["speed"], third["speed"]) == (10.0, 15.0)  # the others unchanged
        assert second["tire"]["model"] == "NMST" and second["m_v"] == 1.2e3
        # placed by its entry time, the vehicle keeps it at every speed: x = L + v t_e
        assert second["x_start"] == pytest.approx(L + second["speed"] * 1.0)
    assert len({t.task_id for t in tasks}) == 4


def test_a_vehicle_of_the_traffic_file_and_set_keys(tmp_path):
    tasks = plan(tmp_path, """
        [axes]
        "vehicles[3].entry_time" = [2.0, 3]
        [set]
        "vehicles[3].speed" = 12.0
        "vehicles[1].road.seed" = 4
        "vehicle.m_v" = 3.5e4
    """)
    assert [t.labels for t in tasks] == [{"vehicles[3].entry_time": 2.0},
                                         {"vehicles[3].entry_time": 3.0}]
    for t in tasks:
        first, second, third = t.scenario["vehicles"]
        assert third["speed"] == 12.0
        assert third["x_start"] == pytest.approx(-12.0 * t.labels["vehicles[3].entry_time"])
        assert first["road"]["seed"] == 4 and "road" not in second
        # [vehicle] is the default of the listed vehicles: it reaches those without a type
        assert (first["m_v"], second["m_v"], third["m_v"]) == (3.5e4, 1.2e3, 1.2e3)


def test_an_axis_on_the_type_of_a_vehicle(tmp_path):
    tasks = plan(tmp_path, """
        [axes]
        "vehicles[1].type" = ["car"]
        "vehicle.speed" = [8.0]
    """)
    first, second, third = tasks[0].scenario["vehicles"]
    assert tasks[0].labels == {"vehicles[1].type": "car", "vehicle.speed": 8.0}
    assert first["m_v"] == 1.2e3 and first["tire"]["footprint_length"] == 0.15
    # vehicle.speed is the default of the listed vehicles; each of these sets its own
    assert (first["speed"], second["speed"], third["speed"]) == (10.0, 20.0, 15.0)


def test_tasks_are_cbv_run_with_set(tmp_path):
    path = sweep_file(tmp_path, '[axes]\n"vehicles[2].speed" = [7.0]\n')
    task, = plan_tasks(load_sweep(path))
    direct = load_scenario(tmp_path / "cases" / "base.toml", ["vehicles[2].speed=7.0"])
    assert task.scenario == scenario_to_dict(direct)


def test_a_lane_road_file_is_relative_to_the_sweep_file(tmp_path):
    write(tmp_path, "roads/lane.csv", "x,z\n-100.0,0.0\n100.0,0.001\n")
    tasks = plan(tmp_path, """
        [axes]
        "vehicles[1].road.file" = ["roads/lane.csv"]
        [set]
        "vehicles[1].road.type" = "file"
    """)
    road = tasks[0].scenario["vehicles"][0]["road"]
    assert road["file"] == str((tmp_path / "roads" / "lane.csv").resolve())
    (tmp_path / "roads" / "lane.csv").write_text("x,z\n-100.0,0.0\n100.0,0.002\n")
    again = plan(tmp_path, """
        [axes]
        "vehicles[1].road.file" = ["roads/lane.csv"]
        [set]
        "vehicles[1].road.type" = "file"
    """)
    assert again[0].task_id != tasks[0].task_id  # other heights, another task


BAD = [
    ('[axes]\n"vehicles[2].sped" = [5.0]',
     ['axis "vehicles[2].sped" is not a scenario key', "did you mean 'vehicles[2].speed'?"]),
    ('[axes]\n"vehicles[1].tire.modle" = ["NSST"]',
     ["[vehicles[1].tire] has:", "did you mean 'vehicles[1].tire.model'?"]),
    ('[set]\n"vehicles[1].tyre.model" = "NSST"',
     ['[set] "vehicles[1].tyre.model"', "not a table", "did you mean 'tire'?"]),
    ('[axes]\n"vehicles[0].speed" = [5.0]', ["must be section.key or vehicles[J].key"]),
    ('[axes]\n"vehicles.speed" = [5.0]', ["must be section.key or vehicles[J].key"]),
    ('[axes]\n"vehicles[9].speed" = [5.0]',
     ["vehicles[9].speed: the scenario lists 3 vehicles", 'axis "vehicles[9].speed" = 5.0']),
    ('[axes]\n"vehicles[2].speed" = [5.0, -1.0]',
     ["vehicles[2].speed = -1.0 must be > 0", 'axis "vehicles[2].speed" = -1.0']),
    ('[axes]\n"vehicles[2].x_start" = [1.0]', ["x_start and vehicles[2].entry_time"]),
    ("vehicles = 3", ["vehicles is not a sweep key", "scenario keys go in [set]"]),
]


@pytest.mark.parametrize(("text", "fragments"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_vehicle_key_is_one_line(tmp_path, text, fragments):
    with pytest.raises(SweepError) as info:
        plan(tmp_path, text + "\n")
    message = str(info.value)
    assert "\n" not in message and str(tmp_path / "sweep.toml") in message
    for fragment in fragments:
        assert fragment in message, message


def test_a_row_of_several_vehicles_carries_their_envelope():
    from cbv_cosim.api import run
    from cbv_cosim.sweep.worker import EXTREMA_COLUMNS, result_outcome

    results = run({"coupling": {"method": "monolithic"}, "simulation": {"stop_time": 0.2},
                   "tire": {"model": "NSST"},
                   "vehicles": [{"speed": 10.0}, {"x_start": 5.0, "m_v": 2.0e4}]})
    row = result_outcome(results)
    assert all(f"{c}_min" in row and f"{c}_max" in row for c in EXTREMA_COLUMNS)
    for c in ("u_v", "Fz"):
        both = np.concatenate([results[f"v1.{c}"], results[f"v2.{c}"]])
        assert row[f"{c}_min"] == both.min() and row[f"{c}_max"] == both.max()
    assert row["w_mid_min"] == results["w_mid"].min()
