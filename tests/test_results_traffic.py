"""Results of runs with several vehicles (MODEL.md section 12): the columns, the DAF's
quasi-static reference, the files and the plots, on synthetic Results (no solver runs);
and the files of one vehicle, unchanged."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cbv_cosim.results import files, plots
from cbv_cosim.results.data import (
    BRIDGE_COLUMNS,
    TIMESERIES_COLUMNS,
    VEHICLE_COLUMNS,
    Results,
    influence_deflection,
    vehicle_column,
)
from cbv_cosim.scenario import scenario_from_dict

L, E, I = 25.0, 27.5e9, 0.12
EI = E * I
DT = 0.01
VEHICLES = [
    {},  # v1: left to right at 5 m/s from x = 0, RNMST
    {"direction": "right-to-left", "speed": 10.0, "m_v": 2.0e4, "tire": {"model": "NSST"}},
    {"speed": 8.0, "entry_time": 1.0, "tire": {"model": "NMST", "n_springs": 50}},
]
EXTRAS = ("newton_iterations",)


def traffic_scenario(vehicles=VEHICLES, **simulation):
    return scenario_from_dict({"vehicles": vehicles, "road": {"type": "flat"},
                               "simulation": {"dt": DT, **simulation}})


def traffic_results(scenario=None) -> Results:
    """Closed-form signals of the right shapes; vehicle 2 airborne for 0.1 s."""
    s = traffic_scenario() if scenario is None else scenario
    t = np.arange(s.n_steps + 1) * s.simulation.dt
    col = {"t": t, "w_mid": -0.07 * np.sin(np.pi * t / s.stop_time) + 1e-15 * np.arange(t.size),
           "v_mid": 1e-2 * np.cos(3.0 * t), "a_mid": 0.1 * np.sin(9.0 * t)}
    for j, spec in enumerate(s.fleet, start=1):
        v = spec.vehicle
        weight = (v.m_v + v.m_t) * v.g
        x = v.x_start + v.velocity * t
        p = f"v{j}"
        col[f"{p}.x"] = x
        for k, name in enumerate(("u_v", "v_v", "a_v", "u_t", "v_t", "a_t")):
            col[f"{p}.{name}"] = 1e-3 * j * np.cos(5.0 * t + k)
        fz = weight * (1.0 + 0.1 * np.sin(20.0 * t + j))
        n_active = np.full(t.size, 40.0 + j)
        if j == 2:
            gap = (t > 0.5) & (t < 0.6)
            fz[gap], n_active[gap] = 0.0, 0.0
        col[f"{p}.Fz"] = fz
        col[f"{p}.Fx"] = 1e-3 * fz
        col[f"{p}.My"] = 1e-2 * fz
        col[f"{p}.contact_stiffness"] = np.where(n_active > 0, 3e8, 0.0)
        col[f"{p}.n_active"] = n_active
        col[f"{p}.Fz_bridge"] = np.where((x >= 0) & (x <= s.bridge.length), fz, 0.0)
        col[f"{p}.w_contact"] = -1e-3 * np.sin(np.pi * np.clip(x, 0, s.bridge.length) / L)
    col["newton_iterations"] = np.full(t.size, 2.0)
    return Results(scenario=s, columns=col, spring_forces=None,
                   coupling={"method": "monolithic", "iterations_mean": 2.0,
                             "iterations_max": 3},
                   wall_time_s=0.5)


def single_results() -> Results:
    s = scenario_from_dict({"road": {"type": "flat"}, "simulation": {"dt": DT}})
    t = np.arange(s.n_steps + 1) * DT
    col = {name: 1e-3 * np.cos(7.0 * t + k) for k, name in enumerate(TIMESERIES_COLUMNS)}
    col.update(t=t, x=5.0 * t, w_mid=-0.06 * np.sin(np.pi * t / 5.0),
               n_active=np.full(t.size, 70.0), Fz=np.full(t.size, 5.9e5))
    col.update(Fz_bridge=col["Fz"], iterations=np.full(t.size, 3.0))
    return Results(scenario=s, columns=col, spring_offsets=np.zeros(250),
                   coupling={"method": "implicit", "iterations_mean": 3.0,
                             "iterations_max": 4}, wall_time_s=0.1)


def textbook_deflection(s: float, a: float, P: float = 1.0) -> float:
    """Deflection at ``s`` under ``P`` at ``a`` (b = L - a), the handbook's two cases."""
    b = L - a
    if s <= a:
        return P * b * s * (L**2 - b**2 - s**2) / (6 * EI * L)
    return P * a * (L - s) * (L**2 - a**2 - (L - s) ** 2) / (6 * EI * L)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("traffic") / "out"
    results = traffic_results()
    paths = files.write_results(results, out)
    return results, out, paths


# --- the influence line -------------------------------------------------------------------

def test_influence_line_at_midspan_is_the_closed_form():
    P = 6.0e4 * 9.81
    assert P * influence_deflection(L / 2, L / 2, L, EI) == pytest.approx(
        P * L**3 / (48 * EI), rel=1e-14)


def test_influence_line_is_symmetric_and_zero_at_the_supports():
    grid = np.linspace(0.0, L, 41)
    S, X = np.meshgrid(grid, grid, indexing="ij")
    G = np.vectorize(lambda s, x: float(influence_deflection(s, x, L, EI)))
    scale = L**3 / (48 * EI)
    np.testing.assert_allclose(G(S, X), G(X, S), rtol=0, atol=1e-13 * scale)  # Maxwell-Betti
    np.testing.assert_allclose(influence_deflection(7.3, np.array([0.0, L]), L, EI), 0.0,
                               atol=1e-15 * scale)
    for s in (0.0, L):
        np.testing.assert_allclose(influence_deflection(s, grid, L, EI), 0.0, atol=1e-15 * scale)
    assert np.all(G(S, X)[1:-1, 1:-1] > 0)  # a load pushes every interior point down


def test_influence_line_matches_the_handbook_and_the_modal_series():
    k = np.arange(1, 4001)
    for s in (3.0, L / 2, 20.0):
        for a in (1.0, 3.0, 11.0, 18.5, 24.0):
            g = float(influence_deflection(s, a, L, EI))
            assert g == pytest.approx(textbook_deflection(s, a), rel=1e-12)
            series = np.sum(2 * L**3 / (EI * np.pi**4 * k**4)
                            * np.sin(k * np.pi * a / L) * np.sin(k * np.pi * s / L))
            assert g == pytest.approx(series, rel=1e-9)


# --- Results of several vehicles ------------------------------------------------------------

def test_prefixes_and_columns():
    r = traffic_results()
    assert r.vehicle_prefixes == ("v1", "v2", "v3") and r.n_vehicles == 3
    assert r.column("v2", "Fz") is r.columns["v2.Fz"]
    assert vehicle_column("v2", "Fz") == "v2.Fz" and vehicle_column(None, "Fz") == "Fz"
    one = single_results()
    assert one.vehicle_prefixes == (None,) and one.n_vehicles == 1
    assert one.column(None, "u_v") is one.columns["u_v"]


def test_span_times_and_positions():
    r = traffic_results()
    assert r.scenario.stop_time == pytest.approx(5.0)
    spans = r.span_times()
    assert spans[0] == pytest.approx((0.0, 5.0))
    assert spans[1] == pytest.approx((0.0, 2.5))  # right to left from x = 25 at 10 m/s
    assert spans[2] == pytest.approx((1.0, 1.0 + 25.0 / 8.0))  # entry_time 1 s
    x = r.vehicle_positions()
    for j in (1, 2, 3):
        np.testing.assert_allclose(x[j - 1], r.column(f"v{j}", "x"))


def test_daf_over_the_quasi_static_reference():
    r = traffic_results()
    s = r.scenario
    t = r["t"]
    reference = np.zeros(t.size)
    for spec in s.fleet:
        v = spec.vehicle
        weight = (v.m_v + v.m_t) * v.g
        for i, ti in enumerate(t):
            x = v.x_start + v.velocity * ti
            if 0.0 <= x <= L:
                reference[i] += textbook_deflection(L / 2, x, weight)
    np.testing.assert_allclose(r.quasi_static_deflection(), reference, rtol=1e-12, atol=1e-18)
    assert r.static_reference == pytest.approx(reference.max(), rel=1e-12)
    # Two heavy vehicles on the span at once: more than one vehicle's midspan value.
    single = (6.0e4 * 9.81) * L**3 / (48 * EI)
    assert r.static_reference > single
    assert r.daf == pytest.approx(np.max(np.abs(r["w_mid"])) / reference.max(), rel=1e-12)


def test_reference_of_one_vehicle_on_the_span_is_the_midspan_deflection():
    """Vehicle 2 never reaches the span: the reference is vehicle 1's PL^3/48EI."""
    r = traffic_results(traffic_scenario([{}, {"x_start": -200.0}], stop_time=5.0))
    assert r.span_times()[1] is None
    assert r.static_reference == pytest.approx(r.static_midspan_deflection, rel=1e-12)


def test_reference_at_the_sensor():
    r = traffic_results(scenario_from_dict({
        "vehicles": [{}, {"speed": 10.0}], "bridge": {"sensor_x": 8.0},
        "road": {"type": "flat"}, "simulation": {"dt": DT}}))
    expected = max(sum(textbook_deflection(8.0, x, 6.0e4 * 9.81) for x in (5.0 * ti, 10.0 * ti)
                       if 0.0 <= x <= L) for ti in r["t"])
    assert r.static_reference == pytest.approx(expected, rel=1e-12)


def test_daf_without_any_vehicle_on_the_span_is_nan():
    r = traffic_results(traffic_scenario([{"x_start": -100.0}, {"x_start": -200.0}],
                                         stop_time=1.0))
    assert r.static_reference == 0.0
    assert np.isnan(r.daf)
    assert files.summary(r)["daf"] is None


def test_one_vehicle_daf_and_reference_unchanged():
    r = single_results()
    v, b = r.scenario.vehicle, r.scenario.bridge
    w_static = (v.m_v + v.m_t) * v.g * b.length**3 / (48.0 * b.E * b.I)
    assert r.static_midspan_deflection == w_static
    assert r.static_reference == w_static
    assert r.daf == float(np.max(np.abs(r["w_mid"])) / w_static)


def test_flat_road_covers_every_path():
    x, z = traffic_results().road_profile()
    # v2 ends at 25 - 10 * 5 = -25 m, v3 at -8 + 8 * 5 = 32 m (5 s: the run's length).
    margin = 0.5 * 0.25 + 1.0
    np.testing.assert_allclose(x, [-25.0 - margin, 32.0 + margin])
    assert not z.any()


def test_column_order_needs_the_prefixed_columns_only():
    r = traffic_results()
    order = files.column_order(r)
    assert "u_v" not in order and "x" not in order
    del r.columns["v2.Fz"]
    with pytest.raises(ValueError, match="v2.Fz"):
        files.column_order(r)


# --- the files of several vehicles ----------------------------------------------------------

def test_timeseries_header_and_integers(written):
    results, out, _ = written
    rows = read_csv(out / "timeseries.csv")
    header = rows[0]
    expected = ["t", *BRIDGE_COLUMNS]
    for j in (1, 2, 3):
        expected += [f"v{j}.{c}" for c in VEHICLE_COLUMNS]
    assert header == [*expected, *EXTRAS]
    assert len(rows) == results.scenario.n_steps + 2
    for name in ("v1.n_active", "v2.n_active", "v3.n_active", "newton_iterations"):
        column = [row[header.index(name)] for row in rows[1:]]
        assert all(text.lstrip("-").isdigit() for text in column), name
    assert rows[1][header.index("v3.n_active")] == "43"
    data = np.array(rows[1:], dtype=float)
    for k, name in enumerate(header):
        np.testing.assert_array_equal(data[:, k], results[name], err_msg=name)  # bit for bit


def test_summary_of_several_vehicles(written):
    results, out, _ = written
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["extrema", "daf", "coupling", "wall_time_s", "static_reference",
                             "vehicles", "scenario"]
    assert set(summary["extrema"]) == set(results.columns) - {"t"}
    assert summary["daf"] == pytest.approx(results.daf, rel=1e-15)
    assert summary["static_reference"] == pytest.approx(results.static_reference, rel=1e-15)
    assert summary["coupling"] == {"method": "monolithic", "iterations_mean": 2.0,
                                   "iterations_max": 3}
    vehicles = summary["vehicles"]
    assert [v["name"] for v in vehicles] == ["v1", "v2", "v3"]
    assert [v["direction"] for v in vehicles] == ["left-to-right", "right-to-left",
                                                   "left-to-right"]
    assert [v["speed"] for v in vehicles] == [5.0, 10.0, 8.0]
    assert [v["x_start"] for v in vehicles] == [0.0, 25.0, -8.0]
    assert [v["tire_model"] for v in vehicles] == ["RNMST", "NSST", "NMST"]
    assert [v["n_springs"] for v in vehicles] == [250, 250, 50]
    assert vehicles[1]["weight"] == pytest.approx((2.0e4 + 1.2e4) * 9.81)
    assert vehicles[2]["on_span"] == pytest.approx([1.0, 4.125])
    assert [v["airborne_samples"] for v in vehicles] == [
        0, int(np.count_nonzero(results["v2.Fz"] == 0)), 0]
    assert vehicles[1]["airborne_samples"] > 0
    for j, v in enumerate(vehicles, start=1):
        assert set(v["extrema"]) == set(VEHICLE_COLUMNS)
        fz = results[f"v{j}.Fz"]
        assert v["extrema"]["Fz"] == {"min": float(fz.min()), "max": float(fz.max())}
        assert v["max_Fz"] == float(fz.max())
    assert len(summary["scenario"]["vehicles"]) == 3


def test_plots_of_several_vehicles(written):
    _, out, paths = written
    names = {p.name for p in out.iterdir()}
    assert names == {"timeseries.csv", "summary.json", "road.csv", *plots.TRAFFIC_PLOT_FILES}
    assert {p.name for p in paths} == names
    for name in plots.TRAFFIC_PLOT_FILES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / name).stat().st_size > 10_000, name
    assert plots.vehicle_label(traffic_results(), 2) == "v2 (\u2190, 10 m/s, NSST)"


def test_a_single_vehicle_run_replaces_the_traffic_plots(tmp_path):
    out = tmp_path / "out"
    files.write_results(traffic_results(), out, plots=False)
    (out / "vehicles.png").write_bytes(b"earlier run")
    (out / "notes.txt").write_text("mine")
    files.write_results(single_results(), out, plots=False)
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "summary.json", "road.csv",
                                               "notes.txt"}


# --- one vehicle: the files as before ---------------------------------------------------------

def test_one_vehicle_files_unchanged(tmp_path):
    results = single_results()
    out = tmp_path / "out"
    files.write_results(results, out)
    header = read_csv(out / "timeseries.csv")[0]
    assert header == [*TIMESERIES_COLUMNS, "Fz_bridge", "iterations"]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["extrema", "daf", "coupling", "wall_time_s",
                             "static_midspan_deflection", "scenario"]
    assert summary["daf"] == results.daf
    assert summary["static_midspan_deflection"] == results.static_midspan_deflection
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "summary.json", "road.csv",
                                               *plots.PLOT_FILES}
    assert plots.plot_files(results) == plots.PLOT_FILES
