"""Scenario schema: defaults, validation at the edge, --set overrides, round trip."""

from __future__ import annotations

import json
import re
from dataclasses import fields, replace
from pathlib import Path

import pytest

# The package's own imports stay one block however ruff classifies cbv_cosim.
# isort: split
from cbv_cosim.scenario import (
    _SECTION_SCHEMAS,
    _SECTIONS,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_override,
    scenario_from_dict,
    scenario_to_dict,
    validate,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


# --- defaults --------------------------------------------------------------------------

# MODEL.md section 10 (paper Table II), the paper's PT1 case with RNMST and 250 springs.
MODEL_DEFAULTS = {
    ("vehicle", "m_v"): 4.8e4, ("vehicle", "m_t"): 1.2e4, ("vehicle", "k_s"): 9.14e7,
    ("vehicle", "c_s"): 5.24e5, ("vehicle", "g"): 9.81, ("vehicle", "speed"): 5.0,
    ("vehicle", "x_start"): 0.0, ("vehicle", "initial_state"): "static",
    ("tire", "model"): "RNMST", ("tire", "n_springs"): 250, ("tire", "k_t"): 1.08e9,
    ("tire", "c_t"): 2.9e3, ("tire", "radius"): 0.2, ("tire", "footprint_length"): 0.25,
    ("tire", "exponent"): 1.0,
    ("bridge", "length"): 25.0, ("bridge", "E"): 27.5e9, ("bridge", "I"): 0.12,
    ("bridge", "A"): 2.0, ("bridge", "rho"): 2400.0, ("bridge", "modes"): 5,
    ("bridge", "damping_ratio"): 0.02, ("bridge", "sensor_x"): None,
    ("road", "type"): "iso8608", ("road", "road_class"): "A", ("road", "dx"): 1e-3,
    ("road", "n_min"): 0.01, ("road", "n_max"): 20.0,
    ("simulation", "dt"): 1e-3, ("simulation", "stop_time"): None,
}


def test_defaults_are_model_section_10():
    s = load_scenario(None)
    for (section, name), value in MODEL_DEFAULTS.items():
        assert getattr(getattr(s, section), name) == value, f"{section}.{name}"
    assert s.bridge.sensor == 12.5
    assert s.stop_time == pytest.approx(5.0)  # (L - x_start) / v
    assert s.n_steps == 5000


def test_empty_file_is_the_default(tmp_path):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    assert load_scenario(empty) == Scenario()


def test_paper_scenarios():
    assert load_scenario(SCENARIOS / "paper_pt1.toml") == Scenario()
    pt2 = load_scenario(SCENARIOS / "paper_pt2.toml")
    default = Scenario()
    expected = replace(
        default,
        vehicle=replace(default.vehicle, speed=20.0),
        road=replace(default.road, type="filtered_noise", n_c=0.011),
    )
    assert pt2 == expected
    assert pt2.stop_time == pytest.approx(1.25)


def test_schema_covers_every_dataclass_field():
    for section, cls in _SECTIONS.items():
        names = {f.name for f in fields(cls)}
        keys = {"road_class" if k == "class" else k for k in _SECTION_SCHEMAS[section]}
        assert names == keys, section


def test_scenario_reference_lists_every_key():
    text = (SCENARIOS / "README.md").read_text()
    for section, keys in _SECTION_SCHEMAS.items():
        part = text.split(f"## `[{section}]`", 1)[1].split("\n## ", 1)[0]
        for key in keys:
            assert re.search(rf"^\| `{key}` \|", part, re.M), f"{section}.{key} undocumented"


# --- validation ------------------------------------------------------------------------

BAD = [
    ({"vehicle": {"m_v": 0}}, "vehicle.m_v", "> 0"),
    ({"vehicle": {"m_t": -1.0}}, "vehicle.m_t", "> 0"),
    ({"vehicle": {"k_s": 0.0}}, "vehicle.k_s", "> 0"),
    ({"vehicle": {"c_s": -1.0}}, "vehicle.c_s", ">= 0"),
    ({"vehicle": {"speed": 0}}, "vehicle.speed", "> 0"),
    ({"vehicle": {"speed": True}}, "vehicle.speed", "a number"),
    ({"vehicle": {"speed": "fast"}}, "vehicle.speed", "a number"),
    ({"vehicle": {"initial_state": "moving"}}, "vehicle.initial_state", "static"),
    ({"vehicle": {"mass": 1.0}}, "vehicle.mass", "not a scenario key"),
    ({"vehicel": {"speed": 1.0}}, "vehicel", "did you mean 'vehicle'"),
    ({"vehicle": 5}, "vehicle", "table"),
    ({"tire": {"model": "XYZ"}}, "tire.model", "NSST, NMST or RNMST"),
    ({"tire": {"exponent": 2}}, "tire.exponent", "1 or 1.5"),
    ({"tire": {"n_springs": 0}}, "tire.n_springs", ">= 1"),
    ({"tire": {"n_springs": 2.5}}, "tire.n_springs", "an integer"),
    ({"tire": {"n_springs": True}}, "tire.n_springs", "an integer"),
    ({"tire": {"k_t": -1}}, "tire.k_t", "> 0"),
    ({"tire": {"c_t": -1}}, "tire.c_t", ">= 0"),
    ({"tire": {"radius": 0}}, "tire.radius", "> 0"),
    ({"tire": {"footprint_length": 0.5}}, "tire.footprint_length", "< 2*tire.radius = 0.4"),
    ({"tire": {"footprint_length": 0.3, "radius": 0.15}}, "tire.footprint_length", "2*tire.radius"),
    ({"bridge": {"length": 0}}, "bridge.length", "> 0"),
    ({"bridge": {"E": -1}}, "bridge.E", "> 0"),
    ({"bridge": {"I": 0}}, "bridge.I", "> 0"),
    ({"bridge": {"A": 0}}, "bridge.A", "> 0"),
    ({"bridge": {"rho": 0}}, "bridge.rho", "> 0"),
    ({"bridge": {"modes": 0}}, "bridge.modes", ">= 1"),
    ({"bridge": {"damping_ratio": 1.0}}, "bridge.damping_ratio", "< 1"),
    ({"bridge": {"damping_ratio": -0.1}}, "bridge.damping_ratio", ">= 0"),
    ({"bridge": {"sensor_x": 26.0}}, "bridge.sensor_x", "[0, bridge.length = 25]"),
    ({"bridge": {"sensor_x": -1.0}}, "bridge.sensor_x", "[0, bridge.length"),
    ({"road": {"type": "cobbles"}}, "road.type", "iso8608"),
    ({"road": {"class": "Z"}}, "road.class", "A, B, C, D, E, F, G or H"),
    ({"road": {"n_min": 20.0}}, "road.n_min", "< road.n_max = 20"),
    ({"road": {"n_c": 0}}, "road.n_c", "> 0"),
    ({"road": {"dx": 0}}, "road.dx", "> 0"),
    ({"road": {"seed": -1}}, "road.seed", ">= 0"),
    ({"road": {"n_harmonics": 0}}, "road.n_harmonics", ">= 1"),
    ({"road": {"type": "file"}}, "road.file", "required"),
    ({"road": {"file": "x.csv"}}, "road.file", 'road.type = "file"'),
    ({"simulation": {"dt": 0}}, "simulation.dt", "> 0"),
    ({"simulation": {"dt": 10.0}}, "simulation.dt", "run length"),
    ({"simulation": {"stop_time": 0}}, "simulation.stop_time", "> 0"),
    ({"simulation": {"dt": float("nan")}}, "simulation.dt", "finite"),
    ({"simulation": {"stop_time": float("inf")}}, "simulation.stop_time", "finite"),
    ({"simulation": {"patch": "cubic"}}, "simulation.patch", "linear or exact"),
    ({"vehicle": {"x_start": 25.0}}, "vehicle.x_start", "< bridge.length"),
    ({"coupling": {"method": "magic"}}, "coupling.method", "implicit, explicit or monolithic"),
    ({"coupling": {"scheme": "newton"}}, "coupling.scheme", "gauss-seidel or jacobi"),
    ({"coupling": {"acceleration": "anderson"}}, "coupling.acceleration", "iqn-ils"),
    ({"coupling": {"tolerance": 0}}, "coupling.tolerance", "> 0"),
    ({"coupling": {"max_iterations": 0}}, "coupling.max_iterations", ">= 1"),
    ({"coupling": {"accept_unconverged": 1}}, "coupling.accept_unconverged", "true or false"),
]


@pytest.mark.parametrize("data, key, fragment", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_values_are_one_line_naming_the_key(data, key, fragment):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    message = str(info.value)
    assert "\n" not in message
    assert key in message
    assert fragment in message
    assert info.value.key == key


def test_the_brief_example_message():
    with pytest.raises(ScenarioError, match=re.escape(
        "tire.footprint_length = 0.5 must be < 2*tire.radius = 0.4"
    )):
        scenario_from_dict({"tire": {"footprint_length": 0.5}})


def test_several_problems_still_one_line():
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"vehicle": {"speed": -1, "m_v": 0}, "tire": {"model": "X"}})
    message = str(info.value)
    assert "\n" not in message
    assert "also check" in message and "tire.model" in message


def test_footprint_rule_is_for_rnmst_only():
    s = scenario_from_dict({"tire": {"model": "NMST", "footprint_length": 0.5}})
    assert s.tire.footprint_length == 0.5


def test_int_for_float_is_fine_and_typed():
    s = scenario_from_dict({"vehicle": {"speed": 20}, "tire": {"n_springs": 100.0}})
    assert s.vehicle.speed == 20.0 and isinstance(s.vehicle.speed, float)
    assert s.tire.n_springs == 100 and isinstance(s.tire.n_springs, int)


def test_scenario_error_is_a_model_error():
    from cbv_cosim.common.errors import ModelError

    assert issubclass(ScenarioError, ModelError)


def test_a_scenario_built_in_python_is_validated():
    bad = replace(Scenario(), tire=replace(Scenario().tire, model="NONE"))
    with pytest.raises(ScenarioError, match="tire.model"):
        validate(bad)


# --- files and --set -------------------------------------------------------------------

def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_file_errors_name_the_file(tmp_path):
    path = write(tmp_path / "s.toml", "[vehicle]\nspeed = -5.0\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert "vehicle.speed = -5.0 must be > 0" in str(info.value)
    assert "s.toml" in str(info.value)


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML") as info:
        load_scenario(write(tmp_path / "s.toml", "[vehicle\nspeed = 1\n"))
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.toml")


@pytest.mark.parametrize("text, key, value", [
    ("tire.model=NSST", "tire.model", "NSST"),
    ("tire.model='NMST'", "tire.model", "NMST"),
    ('tire.model="RNMST"', "tire.model", "RNMST"),
    ("vehicle.speed=20", "vehicle.speed", 20),
    ("vehicle.speed = 12.5", "vehicle.speed", 12.5),
    ("simulation.dt=1e-4", "simulation.dt", 1e-4),
    ("road.class=B", "road.class", "B"),
    ("coupling.accept_unconverged=true", "coupling.accept_unconverged", True),
    ("road.file=data/my road.csv", "road.file", "data/my road.csv"),
])
def test_parse_override(text, key, value):
    assert parse_override(text) == (key, value)


@pytest.mark.parametrize("text", ["tire.model", "model=NSST", "a.b.c=1", ".x=1", "=1"])
def test_malformed_override(text):
    with pytest.raises(ScenarioError, match="section.key=value") as info:
        parse_override(text)
    assert "\n" not in str(info.value)


def test_overrides_apply_and_are_validated(tmp_path):
    path = write(tmp_path / "s.toml", "[vehicle]\nspeed = 10.0\n")
    s = load_scenario(path, ["tire.model=NSST", "vehicle.speed=20", "road.class=C"])
    assert (s.tire.model, s.vehicle.speed, s.road.road_class) == ("NSST", 20.0, "C")
    assert isinstance(s.vehicle.speed, float)
    for bad, key in [("tire.model=NSTT", "tire.model"), ("vehicle.speed=true", "vehicle.speed"),
                     ("tire.colour=red", "tire.colour"), ("wheel.model=NSST", "wheel")]:
        with pytest.raises(ScenarioError) as info:
            load_scenario(path, [bad])
        assert key in str(info.value) and "--set" in str(info.value)
        assert "\n" not in str(info.value)


def test_override_without_file():
    assert load_scenario(None, ["coupling.method=monolithic"]).coupling.method == "monolithic"


def test_relative_road_file_is_relative_to_the_scenario(tmp_path, monkeypatch):
    road = write(tmp_path / "cases" / "data" / "road.csv", "x,z\n-2,0\n30,0\n")
    path = write(tmp_path / "cases" / "s.toml", '[road]\ntype = "file"\nfile = "data/road.csv"\n')
    monkeypatch.chdir(tmp_path)
    assert load_scenario(path).road.file == str(road.resolve())
    # Given with --set, a path is relative to the current folder, as on any command line.
    assert load_scenario(path, ["road.file=cases/data/road.csv"]).road.file == str(road.resolve())


def test_missing_road_file_is_a_scenario_error(tmp_path):
    path = write(tmp_path / "s.toml", '[road]\ntype = "file"\nfile = "nope.csv"\n')
    with pytest.raises(ScenarioError, match="road.file") as info:
        load_scenario(path)
    assert "not found" in str(info.value)


# --- round trip ------------------------------------------------------------------------

ROUND_TRIP = [
    Scenario(),
    load_scenario(SCENARIOS / "paper_pt2.toml"),
    scenario_from_dict({
        "vehicle": {"speed": 12, "initial_state": "unloaded", "x_start": -2},
        "tire": {"model": "NMST", "n_springs": 11, "exponent": 1.5},
        "bridge": {"sensor_x": 6.25, "modes": 3},
        "road": {"type": "flat"},
        "simulation": {"stop_time": 4, "dt": 0.002, "patch": "exact"},
        "coupling": {"method": "explicit", "scheme": "jacobi", "acceleration": "aitken",
                     "accept_unconverged": True},
    }),
]


@pytest.mark.parametrize("scenario", ROUND_TRIP)
def test_round_trip(scenario):
    d = scenario_to_dict(scenario)
    assert scenario_from_dict(d) == scenario
    assert scenario_from_dict(json.loads(json.dumps(d))) == scenario  # as stored in summary.json
    assert set(d) == set(_SECTIONS)
    assert "class" in d["road"] and "road_class" not in d["road"]


def test_to_dict_leaves_unset_keys_out():
    d = scenario_to_dict(Scenario())
    assert "sensor_x" not in d["bridge"] and "stop_time" not in d["simulation"]
    assert "file" not in d["road"] and "n_harmonics" not in d["road"]


def test_null_means_unset():
    # JSON can say "not set" explicitly; TOML cannot, it leaves the key out.
    assert scenario_from_dict({"bridge": {"sensor_x": None}}) == Scenario()
