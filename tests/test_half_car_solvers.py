"""The half car on the bridge (MODEL.md section 14): the decoupled half car is two
quarter cars, in the monolithic solver and in co-simulation; co-simulation equals
the monolithic solution; bad keys are one line naming the vehicle and the key."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cbv_cosim.api import run
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.scenario import ScenarioError, scenario_from_dict

MONO = {"method": "monolithic"}
A1, A2, MB = 1.5, 2.5, 4.0e4
AXLE = {"k_s1": 4.0e7, "c_s1": 2.0e5, "m_t1": 5.0e3, "k_s2": 5.0e7, "c_s2": 3.0e5, "m_t2": 7.0e3}
TIRE = {"model": "RNMST", "n_springs": 50}
ROAD = {"type": "iso8608", "seed": 3}


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(a)), np.max(np.abs(b)), 1e-300))


def _decoupled(speed: float = 10.0, direction: str = "left-to-right") -> tuple[dict, dict]:
    """A half car with I_b = m_b a_1 a_2 and its two quarter cars, the rear one
    a_1 + a_2 behind (MODEL.md section 14)."""
    l = A1 + A2
    x0 = 0.0 if direction == "left-to-right" else 25.0
    behind = -l if direction == "left-to-right" else l
    common = {"speed": speed, "direction": direction}
    half = {"type": "half_car", "m_b": MB, "I_b": MB * A1 * A2, "a_1": A1, "a_2": A2, **AXLE,
            "x_start": x0, **common}
    front = {"m_v": MB * A2 / l, "m_t": AXLE["m_t1"], "k_s": AXLE["k_s1"], "c_s": AXLE["c_s1"],
             "x_start": x0, **common}
    rear = {"m_v": MB * A1 / l, "m_t": AXLE["m_t2"], "k_s": AXLE["k_s2"], "c_s": AXLE["c_s2"],
            "x_start": x0 + behind, **common}
    base = {"road": ROAD, "tire": TIRE, "simulation": {"stop_time": 2.0}}
    return {**base, "vehicles": [half]}, {**base, "vehicles": [front, rear]}


def _compare_decoupled(h, q, bound: float) -> None:
    z1 = h["v1.u_b"] + A1 * h["v1.theta"]
    z2 = h["v1.u_b"] - A2 * h["v1.theta"]
    assert rel(z1, q["v1.u_v"]) < bound
    assert rel(z2, q["v2.u_v"]) < bound
    for k in (1, 2):
        for col in ("u_t", "v_t", "Fz", "Fz_bridge", "My"):
            assert rel(h[f"v1.{col}{k}"], q[f"v{k}.{col}"]) < bound, (k, col)
        np.testing.assert_array_equal(h[f"v1.n_active{k}"], q[f"v{k}.n_active"])
    for col in ("w_mid", "v_mid"):
        assert rel(h[col], q[col]) < bound, col


@pytest.mark.parametrize("direction", ["left-to-right", "right-to-left"])
def test_decoupled_half_car_is_two_quarter_cars_monolithic(direction):
    half, quarters = _decoupled(direction=direction)
    h = run({**half, "coupling": MONO})
    q = run({**quarters, "coupling": MONO})
    _compare_decoupled(h, q, 1e-10)


@pytest.fixture(scope="module")
def fmus(fmu_dir):
    for k in (2, 3):
        ensure_fmus(fmu_dir, contacts=k)
    return fmu_dir


def test_decoupled_half_car_is_two_quarter_cars_cosimulated(fmus):
    half, quarters = _decoupled()
    tight = {"tolerance": 1e-13, "max_iterations": 100}
    h = run({**half, "coupling": tight}, fmu_dir=fmus)
    q = run({**quarters, "coupling": tight}, fmu_dir=fmus)
    _compare_decoupled(h, q, 1e-10)


def _worst(mono, cosim) -> tuple[float, str]:
    return max((rel(mono[c], cosim[c]), c) for c in mono.columns
               if c in cosim.columns and c != "t")


def test_cosimulated_half_car_equals_monolithic_pt1(fmus):
    s = {"simulation": {"stop_time": 2.0}, "tire": {"model": "RNMST", "n_springs": 250},
         "vehicles": [{"type": "half_car"}]}
    mono = run({**s, "coupling": MONO})
    cosim = run(s, fmu_dir=fmus)
    worst, name = _worst(mono, cosim)
    assert worst < 1e-8, name


def test_half_car_and_quarter_car_together(fmus):
    s = {"simulation": {"stop_time": 1.5}, "road": ROAD,
         "vehicles": [{"type": "half_car", "x_start": 4.0, "tire": {"model": "NSST"},
                       "tire2": {"model": "NMST", "n_springs": 25}},
                      {"direction": "right-to-left", "speed": 10.0, "tire": TIRE}]}
    mono = run({**s, "coupling": MONO})
    cosim = run(s, fmu_dir=fmus)
    worst, name = _worst(mono, cosim)
    assert worst < 1e-8, name
    assert scenario_from_dict(s).contact_points == 3


@pytest.mark.parametrize("key,value", [("I_b", 0.0), ("a_1", -1.0), ("a_2", 0)])
def test_a_bad_half_car_key_names_the_vehicle(key, value):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"vehicles": [{}, {"type": "half_car", key: value}]})
    assert str(info.value) == f"vehicles[2].{key} = {value!r} must be > 0"


def test_a_bad_half_car_key_through_the_cli(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[[vehicles]]\ntype = "half_car"\nI_b = -3.0\n')
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "cbv_cosim", "run", str(path), "--out", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "vehicles[1].I_b = -3.0 must be > 0" in lines[0]
    assert not out.exists()


def test_a_half_car_in_a_traffic_file(tmp_path):
    (tmp_path / "t.csv").write_text(
        "entry_time,direction,speed,type,m_b,I_b,tire2.model\n"
        "0.0,left-to-right,10,half_car,3.0e4,9.0e4,NSST\n"
        "0.5,right-to-left,15,,,,\n")
    s = scenario_from_dict({"traffic": {"file": str(tmp_path / "t.csv")}})
    half, quarter = s.fleet
    assert half.half_car.m_b == 3.0e4 and half.tires[1].model == "NSST"
    assert quarter.half_car is None and quarter.vehicle.x_start == 25.0 + 15 * 0.5
