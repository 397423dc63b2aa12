"""Traffic in the scenario (MODEL.md section 12): [[vehicles]], [vehicle_types],
traffic files, and their errors; reading only, no FMUs and no solver runs."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

# The package's own imports stay one block however ruff classifies cbv_cosim.
# isort: split
from cli_helpers import assert_one_line_error, cbv

from cbv_cosim.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
)

ROOT = Path(__file__).resolve().parents[1]
L = 25.0  # the default span


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
    return path


def error_of(data: dict) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    message = str(info.value)
    assert "\n" not in message
    return message


# --- [[vehicles]] ---------------------------------------------------------------------------

def test_listed_vehicles_inherit_vehicle_and_tire_but_not_positions():
    s = scenario_from_dict({
        "vehicle": {"m_v": 3.0e4, "speed": 8.0, "x_start": -4.0, "direction": "right-to-left"},
        "tire": {"model": "NSST", "k_t": 2.0e6},
        "vehicles": [{}, {"m_v": 2.0e4, "tire": {"k_t": 3.0e6}}],
    })
    first, second = s.fleet
    assert len(s.fleet) == 2 and s.vehicles == s.fleet
    assert (first.vehicle.m_v, first.vehicle.speed) == (3.0e4, 8.0)
    assert (second.vehicle.m_v, second.vehicle.speed) == (2.0e4, 8.0)
    assert (first.tire.model, first.tire.k_t) == ("NSST", 2.0e6)
    assert (second.tire.model, second.tire.k_t) == ("NSST", 3.0e6)
    # [vehicle]'s position keys are its own: listed vehicles enter from the left at t = 0
    for spec in s.fleet:
        assert (spec.vehicle.direction, spec.vehicle.x_start) == ("left-to-right", 0.0)
        assert spec.road is None and s.road_of(spec) == s.road


def test_types_sit_between_the_vehicle_table_and_the_defaults():
    s = scenario_from_dict({
        "vehicle": {"m_v": 3.0e4, "c_s": 1.0e5},
        "tire": {"model": "NMST", "n_springs": 11},
        "vehicle_types": {"car": {"m_v": 1.2e3, "k_s": 8.0e4,
                                  "tire": {"k_t": 8.0e5, "n_springs": 5}}},
        "vehicles": [{"type": "car"}, {"type": "car", "m_v": 1.5e3, "tire": {"n_springs": 3}}],
    })
    car, heavier = s.vehicles
    assert (car.vehicle.m_v, car.vehicle.k_s, car.vehicle.c_s) == (1.2e3, 8.0e4, 1.0e5)
    assert (car.tire.model, car.tire.n_springs, car.tire.k_t) == ("NMST", 5, 8.0e5)
    assert (heavier.vehicle.m_v, heavier.tire.n_springs, heavier.tire.k_t) == (1.5e3, 3, 8.0e5)


def test_a_vehicle_road_overrides_the_road_of_its_lane():
    s = scenario_from_dict({
        "road": {"class": "B", "seed": 1},
        "vehicles": [{}, {"road": {"seed": 2}}, {"road": {"type": "flat"}}],
    })
    shared, own, flat = s.vehicles
    assert shared.road is None and s.road_of(shared).seed == 1
    assert (own.road.road_class, own.road.seed) == ("B", 2)  # the rest from [road]
    assert (s.road_of(flat).type, s.road_of(flat).seed) == ("flat", 1)


@pytest.mark.parametrize(("direction", "x_start"), [
    ("left-to-right", -10.0 * 1.5),  # -v t_e
    ("right-to-left", L + 10.0 * 1.5),  # L + v t_e
])
def test_entry_time_sets_x_start(direction, x_start):
    s = scenario_from_dict({"vehicles": [{"direction": direction, "speed": 10.0,
                                          "entry_time": 1.5}]})
    assert s.vehicles[0].vehicle.x_start == pytest.approx(x_start)
    assert s.stop_time == pytest.approx(1.5 + L / 10.0)


def test_entry_time_zero_and_no_position():
    s = scenario_from_dict({"vehicles": [{"entry_time": 0.0}, {"direction": "right-to-left"},
                                         {"direction": "right-to-left", "entry_time": 0}]})
    starts = [spec.vehicle.x_start for spec in s.vehicles]
    assert starts == [0.0, L, L]
    assert str(starts[0]) == "0.0"  # not -0.0, as written back


def test_entry_time_in_the_single_vehicle_form():
    s = scenario_from_dict({"vehicle": {"speed": 10.0, "entry_time": 2.0}})
    assert s.vehicles == () and s.vehicle.x_start == -20.0
    assert s.stop_time == pytest.approx(4.5)


@pytest.mark.parametrize("data, key", [
    ({"vehicles": [{}, {"x_start": -1.0, "entry_time": 1.0}]}, "vehicles[2]"),
    ({"vehicle": {"x_start": -1.0, "entry_time": 1.0}}, "vehicle"),
])
def test_x_start_and_entry_time_together_is_an_error(data, key):
    message = error_of(data)
    assert f"{key}.x_start and {key}.entry_time are both set" in message


def test_stop_time_default_waits_for_the_last_vehicle():
    # MODEL.md section 12: max_j (exit_j - x_start_j) / V_j, exit L or 0
    s = scenario_from_dict({"vehicles": [
        {"speed": 5.0},  # 25 / 5 = 5 s
        {"speed": 10.0, "direction": "right-to-left", "entry_time": 3.0},  # 3 + 2.5 s
        {"speed": 20.0, "x_start": -100.0},  # 125 / 20 = 6.25 s
    ]})
    assert s.stop_time == pytest.approx(6.25)
    assert s.n_steps == 6250
    assert scenario_from_dict({"simulation": {"stop_time": 2.0},
                               "vehicles": [{}, {}]}).stop_time == 2.0


def test_round_trip():
    s = scenario_from_dict({
        "vehicle_types": {"car": {"m_v": 1.2e3, "tire": {"model": "NSST"}}},
        "vehicles": [{"entry_time": 0.5}, {"type": "car", "direction": "right-to-left",
                                           "speed": 12, "road": {"seed": 3}}],
    })
    data = scenario_to_dict(s)
    assert scenario_from_dict(data) == s
    assert "vehicle_types" not in data and "entry_time" not in data["vehicles"][0]
    assert data["vehicles"][1]["road"]["seed"] == 3


def test_the_single_vehicle_form_is_unchanged():
    data = scenario_to_dict(Scenario())
    assert "vehicles" not in data and set(data) == {
        "vehicle", "tire", "bridge", "road", "simulation", "coupling"}
    s = scenario_from_dict({})
    assert s.vehicles == () and s.fleet[0].vehicle == s.vehicle and s.fleet[0].tire == s.tire
    assert s == Scenario() and s.stop_time == 5.0


# --- errors naming the vehicle ----------------------------------------------------------------

def test_an_out_of_range_key_names_its_vehicle():
    message = error_of({"vehicles": [{}, {}, {"speed": -2}]})
    assert message == "vehicles[3].speed = -2 must be > 0"


@pytest.mark.parametrize("data, fragments", [
    ({"vehicles": [{"sped": 3.0}]}, ["vehicles[1].sped is not a scenario key",
                                     "did you mean 'speed'?"]),
    ({"vehicles": [{}, {"tire": {"modle": "NSST"}}]}, ["vehicles[2].tire.modle",
                                                       "did you mean 'model'?"]),
    ({"vehicles": [{"tire": {"model": "XYZ"}}]}, ["vehicles[1].tire.model", "NSST"]),
    ({"vehicles": [{"road": {"n_min": 30.0}}]}, ["vehicles[1].road.n_min = 30",
                                                 "vehicles[1].road.n_max"]),
    ({"vehicles": [{"direction": "up"}]}, ["vehicles[1].direction", "right-to-left"]),
    ({"vehicle_types": {"truck": {"x_start": 1.0}}}, ["vehicle_types.truck.x_start"]),
    ({"vehicles": [{}, {"x_start": 30.0}]}, ["vehicles[2].x_start = 30",
                                             "bridge.length"]),
])
def test_errors_name_the_vehicle_and_key(data, fragments):
    message = error_of(data)
    for fragment in fragments:
        assert fragment in message, message


def test_an_unknown_type_is_named_with_the_nearest_one():
    message = error_of({"vehicle_types": {"truck": {}, "car": {}},
                        "vehicles": [{"type": "car"}, {"type": "truk"}]})
    assert message.startswith(
        'vehicles[2].type = "truk" is neither a vehicle type nor a [vehicle_types] entry')
    assert "did you mean 'truck'?" in message
    assert "(quarter_car, half_car)" in error_of({"vehicles": [{"type": "car"}]})


# --- traffic files ----------------------------------------------------------------------------

GOOD = """
    # entry_time in s, speed in m/s
    entry_time,direction,speed,type,tire.model,road.seed,m_v

    0.0,left-to-right,10.0,,,,
    1.0,right-to-left,20,car,NSST,2,1.5e3
"""


def traffic_case(folder: Path, rows: str, name: str = "traffic.csv") -> Path:
    write(folder, name, rows)
    return write(folder, "case.toml", f"""
        [traffic]
        file = "{name}"
        [vehicle_types.car]
        m_v = 1.2e3
        [[vehicles]]
        speed = 5.0
    """)


def test_a_traffic_file_appends_its_rows(tmp_path):
    s = load_scenario(traffic_case(tmp_path, GOOD))
    listed, first, second = s.vehicles
    assert listed.vehicle.speed == 5.0
    assert (first.vehicle.speed, first.vehicle.x_start, first.vehicle.m_v) == (10.0, 0.0, 4.8e4)
    assert first.road is None and first.tire.model == "RNMST"  # empty cells: the defaults
    assert second.vehicle.direction == "right-to-left"
    assert second.vehicle.x_start == pytest.approx(L + 20.0)
    assert (second.vehicle.m_v, second.tire.model, second.road.seed) == (1.5e3, "NSST", 2)
    assert scenario_from_dict(scenario_to_dict(s)) == s


BAD_ROWS = [
    ("entry_time,direction\n0,left-to-right\n", ["the header lacks the column speed"]),
    ("entry_time,direction,speed\n0,left-to-right,5\n1,left-to-right,\n",
     ["row 2 (line 3), column speed: missing (required)"]),
    ("entry_time,direction,speed\n0,left-to-right,5\n# a comment\n1,left-to-right,-2\n",
     ["row 2 (line 4), column speed", "speed = -2.0 must be > 0"]),
    ("entry_time,direction,speed\nabc,left-to-right,5\n",
     ["row 1 (line 2), column entry_time", "'abc' is not a number"]),
    ("entry_time,direction,speed\n0,up,5\n", ["row 1 (line 2), column direction"]),
    ("entry_time,direction,speed,sped\n0,left-to-right,5,5\n",
     ["line 1", "'sped' is not a traffic column", "did you mean 'speed'?"]),
    ("entry_time,direction,speed,tire.n_springs\n0,left-to-right,5,2.5\n",
     ["row 1 (line 2), column tire.n_springs", "not an integer"]),
    ("entry_time,direction,speed,type\n0,left-to-right,5,truk\n",
     ['vehicles[2].type = "truk"', "traffic.csv row 1"]),
    ("entry_time,direction,speed,x_start\n0,left-to-right,5,1\n",
     ["vehicles[2].x_start and vehicles[2].entry_time", "traffic.csv row 1"]),
    ("# only a comment\n", ["empty traffic file"]),
]


@pytest.mark.parametrize(("rows", "fragments"), BAD_ROWS, ids=[b[1][0] for b in BAD_ROWS])
def test_a_bad_traffic_file_is_one_line_naming_file_row_and_column(tmp_path, rows, fragments):
    with pytest.raises(ScenarioError) as info:
        load_scenario(traffic_case(tmp_path, rows))
    message = str(info.value)
    assert "\n" not in message and "traffic.csv" in message
    for fragment in fragments:
        assert fragment in message, message


def test_a_missing_traffic_file(tmp_path):
    path = write(tmp_path, "case.toml", '[traffic]\nfile = "nowhere.csv"\n')
    with pytest.raises(ScenarioError, match="traffic file .*nowhere.csv.* not found"):
        load_scenario(path)


@pytest.mark.parametrize(("rows", "fragments"), [
    ("entry_time,direction\n0,left-to-right\n", ["header lacks the column speed"]),
    ("entry_time,direction,speed\n0,left-to-right,\n", ["row 1 (line 2), column speed"]),
    ("entry_time,direction,speed\n0,left-to-right,-3\n",
     ["row 1 (line 2), column speed", "must be > 0"]),
    ("entry_time,direction,speed\nabc,left-to-right,5\n",
     ["row 1 (line 2), column entry_time", "'abc'"]),
])
def test_cbv_run_with_a_bad_traffic_file(tmp_path, capsys, rows, fragments):
    out = tmp_path / "out"
    status, _, err = cbv(capsys, "run", str(traffic_case(tmp_path, rows)), "--out", str(out))
    assert status == 2
    assert_one_line_error(err, "traffic.csv", *fragments)
    assert not out.exists()


# --- file names relative to the scenario file ---------------------------------------------------

def test_traffic_and_lane_road_files_are_relative_to_the_scenario(tmp_path, monkeypatch):
    folder = tmp_path / "cases"
    write(folder, "data/traffic.csv", "entry_time,direction,speed\n0.5,right-to-left,10\n")
    write(folder, "data/lane.csv", "x,z\n-50.0,0.0\n80.0,0.0\n")
    path = write(folder, "case.toml", """
        [traffic]
        file = "data/traffic.csv"
        [[vehicles]]
        road = { type = "file", file = "data/lane.csv" }
    """)
    monkeypatch.chdir(tmp_path)  # elsewhere than the scenario's folder
    s = load_scenario(path)
    assert s.vehicles[0].road.file == str((folder / "data" / "lane.csv").resolve())
    assert s.vehicles[1].vehicle.x_start == pytest.approx(L + 5.0)
    missing = write(folder, "missing.toml", """
        [[vehicles]]
        road = { type = "file", file = "data/nowhere.csv" }
    """)
    with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.road\.file = .*nowhere.csv.* "
                                            r"not found \(in "):
        load_scenario(missing)


# --- --set on a listed vehicle ------------------------------------------------------------------

def test_set_a_key_of_one_vehicle(tmp_path):
    path = traffic_case(tmp_path, GOOD)
    s = load_scenario(path, ["vehicles[2].speed=12", "vehicles[3].tire.model=NMST",
                             "vehicles[1].road.seed=7"])
    listed, first, second = s.vehicles
    assert (listed.vehicle.speed, first.vehicle.speed, second.vehicle.speed) == (5.0, 12.0, 20.0)
    assert second.tire.model == "NMST" and listed.road.seed == 7
    # a vehicle placed by its entry time keeps it: x_start follows the new speed
    s = load_scenario(path, ["vehicles[3].speed=10"])
    assert s.vehicles[2].vehicle.x_start == pytest.approx(L + 10.0)


@pytest.mark.parametrize(("override", "fragments"), [
    ("vehicles[9].speed=12", ["vehicles[9].speed", "lists 3 vehicles"]),
    ("vehicles[2].speed=-1", ["vehicles[2].speed = -1 must be > 0", "from --set"]),
    ("vehicles[2].sped=1", ["vehicles[2].sped is not a scenario key", "did you mean"]),
    ("vehicles[0].speed=1", ["vehicles[2].speed=10"]),  # J counts from 1: the usage line
    ("vehicles.speed=1", ["vehicles[2].speed=10"]),  # which vehicle: the usage line
])
def test_set_on_a_vehicle_errors(tmp_path, override, fragments):
    with pytest.raises(ScenarioError) as info:
        load_scenario(traffic_case(tmp_path, GOOD), [override])
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, message


def test_set_on_a_vehicle_of_the_single_vehicle_form():
    with pytest.raises(ScenarioError, match=r"vehicles\[1\]\.speed: the scenario lists 0 "):
        load_scenario(None, ["vehicles[1].speed=3"])


# --- the example --------------------------------------------------------------------------------

def test_the_traffic_example_parses():
    s = load_scenario(ROOT / "scenarios" / "traffic_example.toml")
    assert len(s.vehicles) == 4
    assert [spec.vehicle.direction for spec in s.vehicles] == [
        "left-to-right", "right-to-left", "left-to-right", "right-to-left"]
    assert {spec.vehicle.m_v for spec in s.vehicles} == {2.4e4, 1.2e3}
    assert all(spec.tire.model == "NMST" and spec.tire.n_springs <= 11 for spec in s.vehicles)
    assert 3.0 < s.stop_time < 6.0
