"""Several vehicles on one bridge (MODEL.md section 12): the monolithic solver
against closed identities (two vehicles as one doubled, a vehicle that never
arrives, mirror symmetry), and the co-simulation against the monolithic solver."""

from __future__ import annotations

import numpy as np
import pytest

from cbv_cosim.api import run
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.results.data import VEHICLE_COLUMNS
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import scenario_from_dict
from cbv_cosim.vehicle_tire.road import write_road_csv

MONO = {"method": "monolithic"}
VEHICLE = {"m_v": 4.8e4, "m_t": 1.2e4, "k_s": 9.14e7, "c_s": 5.24e5}
TIRE = {"k_t": 1.08e9, "c_t": 2.9e3}


def rel(a, b) -> float:
    """Largest difference relative to the larger column's largest magnitude."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.max(np.abs(a)), np.max(np.abs(b)), 1e-300)
    return float(np.max(np.abs(a - b)) / scale)


def doubled(table: dict, factor: float = 2.0) -> dict:
    return {k: factor * v for k, v in table.items()}


@pytest.fixture(scope="module")
def pair_and_double():
    """Two identical vehicles at the same place, and one with every mass, stiffness and
    damping doubled (RNMST, PT1 road, 10 m/s)."""
    common = {"road": {"type": "iso8608", "seed": 2}, "coupling": MONO,
              "tire": {"model": "RNMST", "n_springs": 50}}
    pair = run({**common, "vehicle": {"speed": 10.0},
                "vehicles": [{}, {}]})
    double = run({**common, "vehicle": {"speed": 10.0, **doubled(VEHICLE)},
                  "tire": {**common["tire"], **doubled(TIRE)}})
    return pair, double


def test_two_identical_vehicles_are_one_doubled(pair_and_double):
    pair, double = pair_and_double
    for col in ("w_mid", "v_mid", "a_mid"):
        assert rel(pair[col], double[col]) < 1e-10, col
    for j in (1, 2):
        for col in ("u_v", "v_v", "u_t", "v_t", "x"):
            assert rel(pair[f"v{j}.{col}"], double[col]) < 1e-10, (j, col)
        assert rel(2.0 * pair[f"v{j}.Fz"], double["Fz"]) < 1e-10
        assert rel(2.0 * pair[f"v{j}.My"], double["My"]) < 1e-10


def test_columns_of_several_vehicles(pair_and_double):
    pair, _ = pair_and_double
    names = list(pair.columns)
    assert names[:4] == ["t", "w_mid", "v_mid", "a_mid"]
    for j in (1, 2):
        assert all(f"v{j}.{c}" in pair.columns for c in VEHICLE_COLUMNS)
    assert "u_v" not in pair.columns


def test_a_vehicle_that_arrives_after_the_run_changes_nothing(tmp_path):
    # A measured road: a generated one is sampled over all vehicles' paths, and the
    # chirp-z sum of PT1 then rounds differently (5e-13) on the longer grid.
    road = road_for_scenario(scenario_from_dict({
        "road": {"type": "iso8608", "seed": 1}, "vehicle": {"x_start": -20.0, "speed": 10.0},
        "simulation": {"stop_time": 5.0}}))
    write_road_csv(tmp_path / "road.csv", road.x, road.z)
    base = {"road": {"type": "file", "file": str(tmp_path / "road.csv")}, "coupling": MONO,
            "simulation": {"stop_time": 1.5},
            "tire": {"model": "NMST", "n_springs": 25}}
    two = [{"speed": 8.0}, {"speed": 12.0, "direction": "right-to-left", "entry_time": 0.2}]
    late = {"speed": 5.0, "entry_time": 3.0}  # reaches x = 0 at 3 s, after the run
    a = run({**base, "vehicles": two})
    b = run({**base, "vehicles": [*two, late]})
    for col in ("w_mid", "v_mid", "a_mid"):
        assert rel(a[col], b[col]) < 1e-14, col
    for j in (1, 2):
        for col in ("u_v", "u_t", "a_v", "Fz", "My", "w_contact"):
            assert rel(a[f"v{j}.{col}"], b[f"v{j}.{col}"]) < 1e-14, (j, col)
    # The late vehicle rides its approach, and loads nothing.
    assert np.all(b["v3.Fz_bridge"] == 0.0) and np.all(b["v3.x"] < 0.0)


@pytest.mark.parametrize("tire", [{"model": "NSST"}, {"model": "RNMST", "n_springs": 60}])
def test_mirror_symmetry_right_to_left(tmp_path, tire):
    """Right to left over the mirrored road is the mirror image of left to right:
    midspan and every vehicle column equal, x mirrored, Fx and My of opposite sign."""
    L = 25.0
    speed = 10.0
    ltr = scenario_from_dict({"vehicle": {"speed": speed}, "tire": tire,
                              "road": {"type": "iso8608", "seed": 4}})
    profile = road_for_scenario(ltr)
    write_road_csv(tmp_path / "road.csv", profile.x, profile.z)
    write_road_csv(tmp_path / "mirrored.csv", (L - profile.x)[::-1], profile.z[::-1])
    common = {"tire": tire, "coupling": MONO}
    a = run({**common, "vehicle": {"speed": speed},
             "road": {"type": "file", "file": str(tmp_path / "road.csv")}})
    b = run({**common, "vehicle": {"speed": speed, "direction": "right-to-left"},
             "road": {"type": "file", "file": str(tmp_path / "mirrored.csv")}})
    assert rel(a["w_mid"], b["w_mid"]) < 1e-9
    assert rel(a["x"], L - b["x"]) < 1e-12
    for col in ("u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "Fz", "Fz_bridge",
                "contact_stiffness", "n_active", "w_contact"):
        assert rel(a[col], b[col]) < 1e-9, col
    for col in ("Fx", "My"):
        if np.any(a[col]):
            assert rel(a[col], -b[col]) < 1e-9, col


# --- co-simulation: N vehicle instances and a bridge with N contacts -------------------

@pytest.fixture(scope="module")
def fmus3(fmu_dir):
    """VehicleTire.fmu, Bridge.fmu and Bridge_K2/K3.fmu in the session's FMU folder."""
    for k in (2, 3):
        ensure_fmus(fmu_dir, contacts=k)
    return fmu_dir


def _worst(mono, cosim) -> tuple[float, str]:
    worst = (0.0, "")
    for name in mono.columns:
        if name in cosim.columns and name != "t":
            worst = max(worst, (rel(mono[name], cosim[name]), name))
    return worst


def test_cosimulated_pair_is_one_doubled_vehicle(fmus3, pair_and_double):
    _, double = pair_and_double
    s = {"road": {"type": "iso8608", "seed": 2}, "tire": {"model": "RNMST", "n_springs": 50},
         "vehicle": {"speed": 10.0}, "vehicles": [{}, {}]}
    pair = run(s, fmu_dir=fmus3)
    for col in ("w_mid", "v_mid"):
        assert rel(pair[col], double[col]) < 1e-8, col
    for j in (1, 2):
        for col in ("u_v", "v_v", "u_t", "v_t"):
            assert rel(pair[f"v{j}.{col}"], double[col]) < 1e-8, (j, col)


@pytest.fixture(scope="module")
def step_road(tmp_path_factory):
    """A 3 cm step down at x = 20 m for a vehicle driving right to left."""
    path = tmp_path_factory.mktemp("road") / "step.csv"
    write_road_csv(path, np.array([-5.0, 20.0 - 1e-3, 20.0, 40.0]),
                   np.array([-0.03, -0.03, 0.0, 0.0]))
    return path


def _three(step_road, **coupling) -> dict:
    """NSST, NMST 25 and RNMST 250 in both directions; the NMST one drives right to
    left over its own lane's road and flies off a 3 cm step."""
    return {
        "road": {"type": "iso8608", "seed": 5},
        "simulation": {"stop_time": 0.5},
        "coupling": coupling,
        "vehicles": [
            {"speed": 10.0, "tire": {"model": "NSST"}},
            {"speed": 20.0, "direction": "right-to-left", "entry_time": 0.05,
             "tire": {"model": "NMST", "n_springs": 25},
             "road": {"type": "file", "file": str(step_road)}},
            {"speed": 5.0, "x_start": 4.0, "tire": {"model": "RNMST", "n_springs": 250}},
        ],
    }


@pytest.fixture(scope="module")
def three_monolithic(step_road):
    return run(_three(step_road, method="monolithic"))


def test_cosimulation_of_three_vehicles_equals_monolithic(fmus3, step_road, three_monolithic):
    mono = three_monolithic
    cosim = run(_three(step_road), fmu_dir=fmus3)
    airborne = mono["v2.n_active"] == 0
    assert airborne.sum() > 5  # the step is flown over
    assert np.all(cosim["v2.Fz"][airborne] == 0.0)
    worst, name = _worst(mono, cosim)
    assert worst < 1e-8, name
    for j in (1, 2, 3):
        np.testing.assert_array_equal(cosim[f"v{j}.n_active"], mono[f"v{j}.n_active"])


@pytest.mark.parametrize("scheme,order,acceleration", [
    ("jacobi", "bridge-first", "iqn-ils"),
    ("gauss-seidel", "vehicle-first", "aitken"),
    ("gauss-seidel", "bridge-first", "none"),
])
def test_every_scheme_on_the_stacked_interface(fmus3, step_road, three_monolithic, scheme,
                                               order, acceleration):
    cosim = run(_three(step_road, scheme=scheme, order=order, acceleration=acceleration,
                       max_iterations=200), fmu_dir=fmus3)
    worst, name = _worst(three_monolithic, cosim)
    assert worst < 1e-8, (name, worst)
