"""Results of runs with a half car (MODEL.md section 14): its prefixed columns (even
alone), the files, the summary's entries against independent computations (static
axle loads, the DAF's quasi-static reference with each axle a load at its own
position), the plots, and ``cbv run`` on a scenario file. Short monolithic runs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import cbv_cosim
from cbv_cosim.cli import summary_lines
from cbv_cosim.results import files, plots
from cbv_cosim.results.data import (
    BRIDGE_COLUMNS,
    HALF_CAR_COLUMNS,
    VEHICLE_COLUMNS,
    Results,
    static_axle_loads,
)
from cbv_cosim.scenario import scenario_from_dict
from tests.cli_helpers import cbv

L, E, I = 25.0, 27.5e9, 0.12  # the default bridge
EI = E * I
G_ACC = 9.81
DT = 1e-3
W_DEFAULT = (4.8e4 * 2.0 / 4.0 + 6.0e3) * G_ACC  # each axle of the default half car
# The lone half car straddles midspan symmetrically at t = 0.1 s: front 14.5, rear 10.5.
LONE = {"type": "half_car", "x_start": 14.0, "tire": {"model": "NSST"}}
# An asymmetric half car (NMST front, NSST rear) and a quarter car driving the other way.
CUSTOM = {"m_b": 4.0e4, "a_1": 1.5, "a_2": 2.5, "m_t1": 5.0e3, "m_t2": 7.0e3}
W1, W2 = (4.0e4 * 2.5 / 4.0 + 5.0e3) * G_ACC, (4.0e4 * 1.5 / 4.0 + 7.0e3) * G_ACC
MIXED = [
    {"type": "half_car", "x_start": 6.0, **CUSTOM,
     "tire": {"model": "NMST", "n_springs": 5}, "tire2": {"model": "NSST"}},
    {"direction": "right-to-left", "speed": 10.0, "tire": {"model": "NSST"}},
]
PNG = b"\x89PNG\r\n\x1a\n"


def scenario_dict(vehicles, stop_time: float) -> dict:
    return {"coupling": {"method": "monolithic"}, "road": {"type": "flat"},
            "simulation": {"dt": DT, "stop_time": stop_time}, "vehicles": vehicles}


def textbook_deflection(s: float, a: float, P: float = 1.0) -> float:
    """Deflection at ``s`` under ``P`` at ``a`` of the simply supported beam (b = L - a)."""
    if not 0.0 <= a <= L:
        return 0.0
    b = L - a
    if s <= a:
        return P * b * s * (L**2 - b**2 - s**2) / (6 * EI * L)
    return P * a * (L - s) * (L**2 - a**2 - (L - s) ** 2) / (6 * EI * L)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def lone(tmp_path_factory):
    results = cbv_cosim.run(scenario_dict([LONE], 0.3))
    out = tmp_path_factory.mktemp("lone") / "out"
    paths = files.write_results(results, out)
    return results, out, paths


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    results = cbv_cosim.run(scenario_dict(MIXED, 0.4))
    out = tmp_path_factory.mktemp("mixed") / "out"
    paths = files.write_results(results, out)
    return results, out, paths


# --- columns and their order ------------------------------------------------------------------

def test_a_lone_half_car_is_prefixed(lone):
    results, _, _ = lone
    assert results.vehicle_prefixes == ("v1",) and not results.one_quarter_car
    assert results.half_car_prefixes == ("v1",)
    assert [c.name for c in results.contacts] == ["v1 front", "v1 rear"]
    one = Results(scenario=scenario_from_dict({"vehicles": [{}]}), columns={})
    assert one.vehicle_prefixes == (None,) and one.one_quarter_car


def test_headers(lone, mixed):
    for (results, out, _), vehicles in ((lone, [HALF_CAR_COLUMNS]),
                                        (mixed, [HALF_CAR_COLUMNS, VEHICLE_COLUMNS])):
        expected = ["t", *BRIDGE_COLUMNS]
        for j, names in enumerate(vehicles, start=1):
            expected += [f"v{j}.{c}" for c in names]
        header = read_csv(out / "timeseries.csv")[0]
        assert header == [*expected, "newton_iterations"]
        assert files.contract_columns(results) == expected
        assert "x" not in header and "u_v" not in header and "Fz" not in header


def test_integer_columns_and_full_precision(mixed):
    results, out, _ = mixed
    rows = read_csv(out / "timeseries.csv")
    header = rows[0]
    assert len(rows) == results.scenario.n_steps + 2
    for name in ("v1.n_active1", "v1.n_active2", "v2.n_active", "newton_iterations"):
        assert files.is_integer_column(name)
        texts = [row[header.index(name)] for row in rows[1:]]
        assert all(text.isdigit() for text in texts), name
    assert rows[1][header.index("v1.n_active1")] == "5"  # NMST, 5 springs, static start
    assert rows[1][header.index("v1.n_active2")] == "1"  # NSST
    data = np.array(rows[1:], dtype=float)
    for k, name in enumerate(header):
        np.testing.assert_array_equal(data[:, k], results[name], err_msg=name)


def test_column_order_needs_the_half_car_columns(mixed):
    results, _, _ = mixed
    columns = dict(results.columns)
    del columns["v1.theta_acc"]
    with pytest.raises(ValueError, match="v1.theta_acc"):
        files.column_order(Results(scenario=results.scenario, columns=columns))


# --- static loads, positions, the DAF's reference ------------------------------------------------

def test_static_axle_loads_by_hand(mixed):
    spec = mixed[0].scenario.fleet[0]
    assert static_axle_loads(spec) == pytest.approx((W1, W2), rel=1e-15)
    assert sum(static_axle_loads(spec)) == pytest.approx((4.0e4 + 1.2e4) * G_ACC, rel=1e-15)
    quarter = mixed[0].scenario.fleet[1]
    assert static_axle_loads(quarter) == ((4.8e4 + 1.2e4) * G_ACC,)
    # the static start: each tire carries its axle load on the rigid road
    assert mixed[0]["v1.Fz1"][0] == pytest.approx(W1, rel=1e-6)
    assert mixed[0]["v1.Fz2"][0] == pytest.approx(W2, rel=1e-6)


def test_contact_positions(mixed):
    results, _, _ = mixed
    t = results["t"]
    x = results.contact_positions()
    np.testing.assert_allclose(x[0], 6.0 + 5.0 * t, rtol=1e-14)
    np.testing.assert_allclose(x[1], 6.0 - 4.0 + 5.0 * t, rtol=1e-14)  # the rear, behind
    np.testing.assert_allclose(x[2], 25.0 - 10.0 * t, rtol=1e-14)
    np.testing.assert_allclose(x[:2], np.vstack([results["v1.x1"], results["v1.x2"]]),
                               atol=1e-12)


def test_quasi_static_reference_of_a_lone_half_car_by_hand(lone):
    """Two equal axle loads W, 4 m apart, straddling midspan at t = 0.1 s: each
    a = 10.5 m from its support, w = 2 W a (3 L^2 - 4 a^2) / (48 EI)."""
    results, _, _ = lone
    a = 10.5
    expected = 2.0 * W_DEFAULT * a * (3.0 * L**2 - 4.0 * a**2) / (48.0 * EI)
    assert results.static_reference == pytest.approx(expected, rel=1e-12)
    assert int(np.argmax(results.quasi_static_deflection())) == 100
    assert results.static_reference < results.static_midspan_deflection  # not all at L/2
    peak = float(np.max(np.abs(results["w_mid"])))
    assert results.daf == pytest.approx(peak / expected, rel=1e-12)


def test_quasi_static_reference_of_a_half_car_and_a_quarter_car(mixed):
    results, _, _ = mixed
    W3 = (4.8e4 + 1.2e4) * G_ACC
    expected = [textbook_deflection(L / 2, 6.0 + 5.0 * t, W1)
                + textbook_deflection(L / 2, 2.0 + 5.0 * t, W2)
                + textbook_deflection(L / 2, 25.0 - 10.0 * t, W3) for t in results["t"]]
    np.testing.assert_allclose(results.quasi_static_deflection(), expected, rtol=1e-12)
    assert results.static_reference == pytest.approx(max(expected), rel=1e-12)


def _synthetic(vehicles, stop_time: float) -> Results:
    s = scenario_from_dict({"road": {"type": "flat"}, "vehicles": vehicles,
                            "simulation": {"dt": 0.01, "stop_time": stop_time}})
    return Results(scenario=s, columns={"t": np.arange(s.n_steps + 1) * 0.01})


def test_span_times_of_the_axles():
    r = _synthetic([{"type": "half_car", "x_start": 2.0},
                    {"type": "half_car", "direction": "right-to-left", "x_start": 24.0}], 6.0)
    # v1: front from 2 (on at 0), rear from -2 (on at 0.4 s); v2: rear from 28 (on at 0.6 s)
    front1, rear1, front2, rear2 = r.contact_span_times()
    assert front1 == pytest.approx((0.0, 4.6)) and rear1 == pytest.approx((0.4, 5.4))
    assert front2 == pytest.approx((0.0, 4.8)) and rear2 == pytest.approx((0.6, 5.6))
    first, second = r.span_times()
    assert first == pytest.approx((0.0, 5.4)) and second == pytest.approx((0.0, 5.6))
    assert _synthetic([{"type": "half_car", "x_start": -30.0}], 1.0).span_times() == (None,)


def test_flat_road_covers_the_rear_axle(lone):
    results, _, _ = lone
    x, z = Results(scenario=results.scenario, columns=results.columns).road_profile()
    margin = 0.5 * 0.25 + 1.0  # half the footprint, then 1 m
    np.testing.assert_allclose(x, [10.0 - margin, 14.0 + 5.0 * 0.3 + margin])
    assert not z.any()
    road_x, _ = results.road_profile()  # the solver's road
    assert road_x[0] <= 10.0 and road_x[-1] >= 15.5


# --- summary.json -------------------------------------------------------------------------------

def _extrema(column):
    return {"min": float(np.min(column)), "max": float(np.max(column))}


def test_summary_of_a_lone_half_car(lone):
    results, out, _ = lone
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["extrema", "daf", "coupling", "wall_time_s", "static_reference",
                             "vehicles", "scenario"]
    assert summary["static_reference"] == pytest.approx(results.static_reference, rel=1e-15)
    assert summary["daf"] == pytest.approx(results.daf, rel=1e-15)
    (v,) = summary["vehicles"]
    assert v["name"] == "v1" and v["kind"] == "half_car"
    assert v["weight"] == pytest.approx(2.0 * W_DEFAULT, rel=1e-15)
    assert v["static_axle_loads"] == pytest.approx([W_DEFAULT, W_DEFAULT], rel=1e-15)
    assert v["wheelbase"] == 4.0 and v["on_span"] == pytest.approx([0.0, 0.3])
    for name in ("a_b", "theta", "theta_acc"):
        assert v[name] == _extrema(results[f"v1.{name}"]) == v["extrema"][name]
    assert set(v["extrema"]) == set(HALF_CAR_COLUMNS)
    front, rear = v["axles"]
    assert (front["axle"], rear["axle"]) == ("front", "rear")
    assert (front["x_start"], rear["x_start"]) == (14.0, 10.0)
    for k, axle in enumerate((front, rear), start=1):
        fz = results[f"v1.Fz{k}"]
        assert axle["max_Fz"] == float(fz.max())
        assert axle["airborne_samples"] == int(np.count_nonzero(fz == 0.0))
        assert axle["static_load"] == pytest.approx(W_DEFAULT, rel=1e-15)
        assert axle["tire_model"] == "NSST"
    assert v["max_Fz"] == max(front["max_Fz"], rear["max_Fz"])
    assert summary["scenario"]["vehicles"][0]["type"] == "half_car"


def test_summary_of_a_half_car_and_a_quarter_car(mixed):
    results, out, _ = mixed
    summary = json.loads((out / "summary.json").read_text())
    half, quarter = summary["vehicles"]
    assert (half["kind"], quarter["kind"]) == ("half_car", "quarter_car")
    assert half["static_axle_loads"] == pytest.approx([W1, W2], rel=1e-15)
    assert half["weight"] == pytest.approx(W1 + W2, rel=1e-15)
    assert [a["tire_model"] for a in half["axles"]] == ["NMST", "NSST"]
    assert [a["n_springs"] for a in half["axles"]] == [5, 5]  # the rear inherits the front's
    assert [a["x_start"] for a in half["axles"]] == [6.0, 2.0]
    assert half["axles"][1]["on_span"] == pytest.approx([0.0, 0.4])
    either = (results["v1.Fz1"] == 0.0) | (results["v1.Fz2"] == 0.0)
    assert half["airborne_samples"] == int(np.count_nonzero(either))
    assert "axles" not in quarter and "theta" not in quarter
    assert quarter["weight"] == pytest.approx((4.8e4 + 1.2e4) * G_ACC, rel=1e-15)
    assert quarter["max_Fz"] == float(results["v2.Fz"].max())
    assert set(quarter["extrema"]) == set(VEHICLE_COLUMNS)
    assert summary["static_reference"] == pytest.approx(results.static_reference, rel=1e-15)


# --- plots ---------------------------------------------------------------------------------------

def test_plots(lone, mixed):
    for results, out, paths in (lone, mixed):
        expected = {*plots.TRAFFIC_PLOT_FILES, *plots.HALF_CAR_PLOT_FILES}
        assert set(plots.plot_files(results)) == expected
        names = {p.name for p in out.iterdir()}
        assert names == {"timeseries.csv", "summary.json", "road.csv", *expected}
        assert {p.name for p in paths} == names
        for name in expected:
            assert (out / name).read_bytes()[:8] == PNG, name
            assert (out / name).stat().st_size > 10_000, name
    results = mixed[0]
    labels = [plots.contact_label(results, c) for c in results.contacts]
    assert labels == ["v1 front (\u2192, 5 m/s, NMST)", "v1 rear (\u2192, 5 m/s, NSST)",
                      "v2 (\u2190, 10 m/s, NSST)"]
    assert plots.vehicle_label(results, 1) == "v1 (\u2192, 5 m/s, half car, NMST/NSST)"
    assert "half_car.png" in plots.ALL_PLOT_FILES


def test_quarter_cars_write_no_half_car_plot(tmp_path, mixed):
    results = cbv_cosim.run(scenario_dict([{"tire": {"model": "NSST"}},
                                           {"speed": 8.0, "tire": {"model": "NSST"}}], 0.05))
    assert plots.plot_files(results) == plots.TRAFFIC_PLOT_FILES
    out = tmp_path / "out"
    files.write_results(mixed[0], out, plots=False)
    (out / "half_car.png").write_bytes(b"earlier run")
    files.write_results(results, out, plots=False)
    assert not (out / "half_car.png").exists()  # owned by the runs: not carried over


# --- the run summary and the command -----------------------------------------------------------

def test_summary_lines_of_a_half_car(lone, tmp_path):
    results, out, paths = lone
    columns = dict(results.columns)
    columns["v1.n_active2"] = np.where(np.arange(columns["t"].size) < 7, 0.0, 1.0)
    gapped = Results(scenario=results.scenario, columns=columns, coupling=results.coupling)
    lines = summary_lines(gapped, out, paths)
    text = "\n".join(lines)
    assert lines[0].startswith("1 vehicle, flat, dt = 0.001 s, 300 steps, monolithic")
    assert "largest quasi-static deflection" in lines[1]
    assert "v1 (->, 5 m/s, half car, NSST front, NSST rear)" in text
    for label in ("v1.u_b (mm)", "v1.a_b (m/s^2)", "v1.theta (mrad)",
                  "v1.theta_acc (rad/s^2)", "v1.Fz1 (kN)", "v1.Fz2 (kN)", "w_mid (mm)"):
        assert any(line.strip().startswith(label) for line in lines), label
    theta = next(line for line in lines if line.strip().startswith("v1.theta (mrad)"))
    assert float(theta.split()[-1]) == pytest.approx(1e3 * results["v1.theta"].max(),
                                                     rel=1e-3)
    assert "v1 rear axle separation: 7 of 301 time points with no contact" in lines
    assert not any("front axle separation" in line for line in lines)


def test_cbv_run_on_a_half_car_scenario(tmp_path, capsys):
    scenario = tmp_path / "half.toml"
    scenario.write_text(
        '[road]\ntype = "flat"\n[simulation]\nstop_time = 0.3\n'
        '[coupling]\nmethod = "monolithic"\n'
        '[vehicle_types.truck]\ntype = "half_car"\nm_b = 4.0e4\na_1 = 1.5\na_2 = 2.5\n'
        'm_t1 = 5.0e3\nm_t2 = 7.0e3\n'
        '[[vehicles]]\ntype = "truck"\nx_start = 6.0\ntire = { model = "NMST", n_springs = 5 }\n'
        'tire2 = { model = "NSST" }\n'
        '[[vehicles]]\ndirection = "right-to-left"\nspeed = 10.0\ntire = { model = "NSST" }\n')
    out = tmp_path / "out"
    status, stdout, err = cbv(capsys, "run", str(scenario), "--out", str(out))
    assert status == 0, err
    names = {p.name for p in out.iterdir()}
    assert names == {"timeseries.csv", "summary.json", "road.csv", *plots.TRAFFIC_PLOT_FILES,
                     *plots.HALF_CAR_PLOT_FILES}
    assert "v1.theta_acc (rad/s^2)" in stdout and "v2.Fz (kN)" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["vehicles"][0]["static_axle_loads"] == pytest.approx([W1, W2], rel=1e-15)
    header = read_csv(out / "timeseries.csv")[0]
    assert header[:5] == ["t", "w_mid", "v_mid", "a_mid", "v1.u_b"]
