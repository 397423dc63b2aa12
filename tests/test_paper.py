"""``cbv paper``: the files it writes (on the shortened ``--quick`` variant), and the
physics behind the report's verdicts on full-length runs.

The report decides the seed paper's qualitative claims from our numbers. The
verdicts asserted here are the ones the report currently gives for road seed 0;
a change in the physics that flips one of them fails a test instead of quietly
rewriting the report. If such a change is intended, update EXPECTED_VERDICTS and
say why in the change.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.image import imread

from cbv_cosim import api
from cbv_cosim.paper import beyond, half_car
from cbv_cosim.paper.analysis import bands, peak, settle_time
from cbv_cosim.paper.claims import evaluate_claims
from cbv_cosim.paper.command import paper_command
from cbv_cosim.paper.data import MODELS, QUANTITIES, SCENARIOS, STATS, TABLE_I
from cbv_cosim.paper.half_car import HALF_CAR_MODELS
from cbv_cosim.paper.outputs import FIGURES, REPORT_HTML, REPORT_MD, TABLE_CSV, TABLE_MD
from cbv_cosim.paper.runs import INITIAL_STATES, Case, paper_scenario, run_cases
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario, VehicleSpec

CELLS = len(SCENARIOS) * len(MODELS) * len(QUANTITIES) * len(STATS)  # 2 x 3 x 9 x 2

EXPECTED_VERDICTS = {
    "rnmst_nmst_similar": "partly confirmed",
    "nsst_far_above": "partly confirmed",
    "rnmst_smallest": "partly confirmed",
    "rnmst_cuts_high_frequencies": "partly confirmed",
    "rnmst_nmst_same_high_frequencies": "partly confirmed",
    "bridge_deflection_order": "not confirmed",
    "separation": "confirmed",
    "body_lowest_after_midspan": "confirmed",
    "start_transient_short": "not confirmed",
    "pt2_smoother": "partly confirmed",
}


# ----------------------------------------------------------------- the command, --quick


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper") / "report"
    result = CliRunner().invoke(
        paper_command,
        ["--out", str(out), "--quick", "--method", "monolithic", "--jobs", "2", "--quiet"],
    )
    assert result.exit_code == 0, result.output + repr(result.exception)
    return out


def test_every_file_is_written(quick_out):
    for name in [TABLE_MD, TABLE_CSV, REPORT_MD, REPORT_HTML, "claims.json",
                 "fig12_spring_forces_pt1.csv", "fig12_spring_forces_pt2.csv",
                 *FIGURES.values()]:
        path = quick_out / name
        assert path.is_file() and path.stat().st_size > 0, name
    # The paper's runs in the layout of `cbv run`: 2 pavements x 3 models x 2 starts.
    for sc, model, state in itertools.product(SCENARIOS, MODELS, INITIAL_STATES):
        run = quick_out / "runs" / f"{sc.lower()}_{model.lower()}_{state}"
        for name in ("timeseries.csv", "summary.json", "road.csv"):
            assert (run / name).is_file(), run / name


def test_table_csv_has_every_cell_beside_the_paper(quick_out):
    with open(quick_out / TABLE_CSV, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == CELLS
    keys = {(r["scenario"], r["model"], r["column"], r["stat"]) for r in rows}
    assert keys == set(itertools.product(SCENARIOS, MODELS, [q.column for q in QUANTITIES],
                                         STATS))
    for r in rows:
        assert np.isfinite(float(r["ours_static"])) and np.isfinite(float(r["ours_unloaded"]))
        if r["paper"] == "":
            # Only the garbled cell ("34465x10^-1") is left blank, and it says so.
            assert (r["scenario"], r["model"], r["column"], r["stat"]) == \
                ("PT1", "NSST", "w_mid", "max")
            assert r["paper_uncertain"] == "True" and r["note"]
        else:
            low, high = TABLE_I[r["scenario"]][r["model"]][r["column"]]
            assert float(r["paper"]) == (low if r["stat"] == "min" else high)


def _md_tables(text: str) -> list[list[list[str]]]:
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("| quantity |"):
            current = []
            tables.append(current)
        elif current is not None and line.startswith("|") and not line.startswith("|---"):
            current.append([c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]])
        elif not line.startswith("|"):
            current = None
    return tables


@pytest.mark.parametrize("name", [TABLE_MD, REPORT_MD])
def test_markdown_table1_layout(quick_out, name):
    tables = _md_tables((quick_out / name).read_text())
    # Static and unloaded start, each for both pavements: the paper's layout.
    assert len(tables) == 2 * len(SCENARIOS)
    cell = re.compile(r"^\S+ \((-?[0-9.e+-]+|0|n/a)\*?\)$")
    for table in tables:
        assert [row[0] for row in table] == [q.label for q in QUANTITIES]
        for row in table:
            assert len(row) == 2 + len(MODELS) * len(STATS)
            assert all(cell.match(c) for c in row[2:]), row
    assert sum(len(row) - 2 for t in tables[:2] for row in t) == CELLS


def test_figures_open_and_are_not_blank(quick_out):
    for name in FIGURES.values():
        image = imread(quick_out / name)
        assert image.ndim == 3 and image.shape[0] > 400 and image.shape[1] > 600, name
        grey = image[..., :3].mean(axis=2)
        assert grey.var() > 2e-3, f"{name}: nearly uniform"
        assert (grey < 0.9).mean() > 0.02, f"{name}: nearly empty"


def test_html_report_is_self_contained(quick_out):
    html = (quick_out / REPORT_HTML).read_text()
    md = (quick_out / REPORT_MD).read_text()
    embedded = html.count('src="data:image/png;base64,')
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", md)
    assert embedded == len(linked) == len(FIGURES)
    assert set(linked) == set(FIGURES.values())
    assert not re.search(r'src="(?!data:)', html)
    assert html.count("<table") >= 2 * len(SCENARIOS) + 2
    assert "Shortened variant" in md  # the quick variant says so


def test_report_lists_the_claims_it_decided(quick_out):
    claims = json.loads((quick_out / "claims.json").read_text())["claims"]
    md = (quick_out / REPORT_MD).read_text()
    assert {c["key"] for c in claims} == set(EXPECTED_VERDICTS)
    for c in claims:
        assert c["verdict"] in ("confirmed", "partly confirmed", "not confirmed")
        assert f"**{c['verdict']}**: {c['paper']}" in md


def test_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "cbv_cosim.paper", "--help"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    for option in ("--out", "--method", "--jobs", "--quick"):
        assert option in done.stdout


# ----------------------------------------------------------------- full-length physics


@pytest.fixture(scope="module")
def full_runs():
    """The paper's twelve runs at full length, monolithic (about 1 s each)."""
    cases = [Case(sc, model, state, "monolithic", purpose="main" if state == "static"
                  else "start")
             for sc in SCENARIOS for model in MODELS for state in INITIAL_STATES]
    scenarios = {c: paper_scenario(c) for c in cases}
    results = run_cases(cases, scenarios, None, jobs=2, progress=False)
    main = {(c.scenario, c.model): r for c, r in results.items() if c.purpose == "main"}
    start = {(c.scenario, c.model): r for c, r in results.items() if c.purpose == "start"}
    return main, start


def test_bridge_deflection_is_near_the_static_one_on_every_run(full_runs):
    # Sanity. At these speeds the speed parameter alpha = v / (2 f1 L) is small (0.048
    # at 5 m/s, 0.19 at 20 m/s with f1 = 2.084 Hz, L = 25 m), so the moving-load DAF
    # is close to 1 (Fryba: about 1 + alpha); roughness and the start add a little.
    # (m_v + m_t) g L^3 / (48 EI) = 5.806e-2 m is the full-series static value.
    main, start = full_runs
    for key, r in [*main.items(), *start.items()]:
        s = r.scenario
        static = (s.vehicle.m_v + s.vehicle.m_t) * s.vehicle.g * s.bridge.length**3 / (
            48.0 * s.bridge.E * s.bridge.I)
        ratio = peak(r, "w_mid") / static
        assert 0.95 <= ratio <= 1.3, (key, s.vehicle.initial_state, ratio)


def test_verdicts_of_the_report(full_runs):
    main, start = full_runs
    verdicts = {c.key: c.verdict for c in evaluate_claims(main, start)}
    assert verdicts == EXPECTED_VERDICTS


def test_nsst_far_above_in_wheel_and_bridge_acceleration(full_runs):
    # Confirmed part of the paper's claim: the single point contact drives far
    # larger wheel and bridge accelerations (PT1: NSST/RNMST 4.0 and 7.2).
    main, _ = full_runs
    for sc in SCENARIOS:
        nsst, rnmst, nmst = (main[(sc, m)] for m in ("NSST", "RNMST", "NMST"))
        assert peak(nsst, "a_t") / peak(rnmst, "a_t") > 2.5, sc
        assert peak(nsst, "a_mid") / peak(rnmst, "a_mid") > 3.0, sc
        assert peak(nsst, "a_mid") / peak(nmst, "a_mid") > 2.0, sc
    # Not confirmed: the body acceleration of NSST is within a factor 2 of RNMST's.
    for sc in SCENARIOS:
        assert peak(main[(sc, "NSST")], "a_v") / peak(main[(sc, "RNMST")], "a_v") < 2.0


def test_rnmst_cuts_the_high_frequencies_of_wheel_and_bridge(full_runs):
    main, _ = full_runs
    for sc in SCENARIOS:
        for col in ("a_t", "a_mid"):
            low_r, high_r = bands(main[(sc, "RNMST")], col)
            low_s, high_s = bands(main[(sc, "NSST")], col)
            assert high_r < 0.4 * high_s, (sc, col)
            assert 0.5 < low_r / low_s < 2.0, (sc, col)


def test_rnmst_is_not_below_nmst_on_pt1(full_runs):
    # Not confirmed, and why: the RNMST patch (a few tens of springs) averages the
    # roughness over a shorter length than NMST's full 0.25 m footprint.
    main, _ = full_runs
    for col in ("v_v", "v_t", "v_mid", "a_v", "a_t", "a_mid"):
        assert peak(main[("PT1", "RNMST")], col) > 1.1 * peak(main[("PT1", "NMST")], col), col
    active = np.asarray(main[("PT1", "RNMST")]["n_active"])
    assert 30 < np.median(active) < 0.5 * main[("PT1", "RNMST")].scenario.tire.n_springs


def test_separation_zeroes_force_and_stiffness(full_runs):
    main, _ = full_runs
    r = main[("PT2", "NSST")]
    sep = np.asarray(r["n_active"]) == 0
    assert sep.sum() * r.scenario.simulation.dt > 0.1  # NSST leaves the road often
    assert np.all(np.asarray(r["Fz"])[sep] == 0.0)
    assert np.all(np.asarray(r["contact_stiffness"])[sep] == 0.0)


def test_start_transient_outlasts_the_papers_tenth_of_a_second(full_runs):
    # The drop of the unloaded start excites the body mode (6.7 Hz, damping ratio
    # 0.125, time constant 0.18 s) and the coupled vehicle-bridge modes (bridge
    # damping 2 %): the difference from the static start lasts about a second.
    main, start = full_runs
    for model in MODELS:
        assert settle_time(main[("PT1", model)], start[("PT1", model)]) > 0.5, model


# ----------------------------------------------------------------- beyond the paper: half car


HALF_CAR_RUNS = [f"{sc.lower()}_{m.lower()}_static_half_car_monolithic"
                 for sc in SCENARIOS for m in HALF_CAR_MODELS]


def _beyond_table(md: str) -> list[list[str]]:
    lines = md[md.index("| pavement | model | vehicle |"):].splitlines()
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            for line in lines[2:] if line.startswith("|")]


def test_beyond_the_paper_section_comes_last_and_says_so(quick_out):
    md = (quick_out / REPORT_MD).read_text()
    html = (quick_out / REPORT_HTML).read_text()
    heading = "## Beyond the paper: the two pavements with a half car"
    assert md.count(heading) == 1
    # After every section of the paper's own, marked as not part of the paper.
    headings = re.findall(r"^## (.+)$", md, flags=re.M)
    assert headings[-1] == heading[3:]
    section = md[md.index(heading):]
    assert section.startswith(heading + "\n\n> **Beyond the paper.**")
    assert "Beyond the paper" not in md[:md.index(heading)]  # nor the paper's sections
    assert '<p class="banner"><strong>Beyond the paper.</strong>' in html
    for name in (FIGURES["half_car_pitch"], FIGURES["half_car_axles"]):
        assert f"]({name})" in section
    assert "dynamic index `I_b/(m_b a_1 a_2)` = 0.8" in section
    assert "250 springs for RNMST" in section


def test_beyond_table_has_a_half_and_a_quarter_car_row_per_case(quick_out):
    rows = _beyond_table((quick_out / REPORT_MD).read_text())
    expected = [[sc, m, v] for sc in SCENARIOS for m in HALF_CAR_MODELS
                for v in ("half car", "quarter car")]
    assert [r[:3] for r in rows] == expected
    number = re.compile(r"^-?[0-9.]+(e[+-]?\d+)? / -?[0-9.]+(e[+-]?\d+)?$")
    for r in rows:
        assert len(r) == 10, r
        half = r[2] == "half car"
        # theta'' and the rear axle only for the half car
        for cell in (r[3], r[6]):
            assert number.match(cell) if half else cell == "–", r
        assert number.match(r[4]) and number.match(r[5]), r
        assert r[7] == ("294.3 / 294.3" if half else "588.6"), r
        assert 0.8 < float(r[9]) < 1.3, r  # DAF


def test_beyond_findings_are_the_computed_ones(quick_out):
    md = (quick_out / REPORT_MD).read_text()
    section = md[md.index("### What the numbers say"):]
    items = section[:section.index("\n\n###")].splitlines()[2:]
    assert len(items) == 6 and all(i.startswith("- ") for i in items)
    # Which sentence is chosen follows the numbers: NSST's pitch below RNMST's flips it.
    rows = [{"scenario": "PT1", "model": m, "vehicle": "half car", "theta_acc": (-p, p),
             "a_body": (-1.0, 1.0), "Fz": [(0.0, 2.0), (0.0, 2.0)], "W": [1.0, 1.0],
             "load_factor": [f, f], "daf": 1.0}
            for m, p, f in (("NSST", 1.0, 0.5), ("RNMST", 2.0, 1.0))]
    text = beyond.findings(rows)
    assert text[0].startswith("Pitch: NSST's peak pitch acceleration is below RNMST's")
    assert "(NSST/RNMST) being 0.50 (PT1)." in text[0]
    assert "here RNMST's footprint loads the axles harder (0.50)" in text[2]


def test_half_car_runs_are_saved_and_start_at_their_static_axle_loads(quick_out):
    for key in HALF_CAR_RUNS:
        run = quick_out / "runs" / key
        assert (run / "summary.json").is_file(), run
        data = np.load(run / "timeseries.npz")
        sc = key[:3].upper()
        s = paper_scenario(Case(sc, "RNMST", "static", "monolithic", purpose="half_car",
                                vehicle="half_car"))
        h = s.fleet[0].half_car
        w = (0.5 * h.m_b + h.m_t1) * s.fleet[0].vehicle.g
        assert half_car.axle_loads(s) == pytest.approx((w, w), rel=1e-15)
        for axle in (1, 2):
            # On the rough road the tire damper sees V r' at t = 0 (c_t/2 V r', up to
            # 500 N at 20 m/s); exact on a flat road (below).
            assert data[f"v1.Fz{axle}"][0] == pytest.approx(w, rel=5e-3), (key, axle)


def _paper_half_car(sc: str, model: str, dynamic_index: float = half_car.DYNAMIC_INDEX,
                    **sim) -> Scenario:
    quarter = paper_scenario(Case(sc, model, "static", "monolithic"))
    quarter = dataclasses.replace(
        quarter, simulation=dataclasses.replace(quarter.simulation, **sim))
    return half_car.half_car_scenario(quarter, dynamic_index)


def test_half_car_is_the_papers_quarter_car_split_over_two_axles():
    s = _paper_half_car("PT1", "RNMST")
    q = half_car.quarter_of(s)
    h, tire = s.fleet[0].half_car, s.fleet[0].tire
    v = q.vehicle
    assert (h.m_b, h.m_t1, h.m_t2) == (v.m_v, v.m_t / 2, v.m_t / 2)
    assert (h.k_s1, h.c_s1) == (h.k_s2, h.c_s2) == (v.k_s / 2, v.c_s / 2)
    assert (tire.k_t, tire.c_t, tire.n_springs) == (q.tire.k_t / 2, q.tire.c_t / 2, 250)
    assert s.fleet[0].tires == (tire, tire)
    assert h.I_b / (h.m_b * h.a_1 * h.a_2) == pytest.approx(0.8)
    # The run lasts until the rear axle leaves the span, a wheelbase longer.
    assert s.stop_time == pytest.approx(q.stop_time + h.wheelbase / v.speed)


@pytest.mark.parametrize("sc", list(SCENARIOS))
def test_half_car_reads_the_quarter_cars_road(sc):
    s = _paper_half_car(sc, "RNMST")
    road, quarter = half_car.half_car_road(s), road_for_scenario(half_car.quarter_of(s))
    i = int(np.argmin(np.abs(road.x - quarter.x[0])))
    assert road.x[0] < quarter.x[0] - 3.9 and road.x[-1] > quarter.x[-1] + 3.9
    np.testing.assert_allclose(road.x[i:i + quarter.x.size], quarter.x, rtol=0, atol=1e-12)
    # PT2 exactly; PT1's harmonics on another grid to rounding (1e-14 m).
    np.testing.assert_allclose(road.z[i:i + quarter.x.size], quarter.z, rtol=0, atol=1e-13)
    # The continuation joins on without a step: its steps are the road's own.
    step = np.max(np.abs(np.diff(quarter.z)))
    j = i + quarter.x.size
    assert np.max(np.abs(np.diff(road.z[i - 2:i + 2]))) <= 2.0 * step
    assert np.max(np.abs(np.diff(road.z[j - 2:j + 2]))) <= 2.0 * step
    assert np.max(np.abs(np.diff(road.z))) <= 2.0 * step


def test_half_car_static_axle_loads_on_a_flat_road():
    s = _paper_half_car("PT2", "RNMST", stop_time=0.01)
    s = dataclasses.replace(s, road=dataclasses.replace(s.road, type="flat"))
    r = half_car.run(s)
    h, g = s.fleet[0].half_car, s.fleet[0].vehicle.g
    for axle in (1, 2):
        assert half_car.column(r, f"Fz{axle}")[0] == pytest.approx(
            (h.m_b / 2 + h.m_t1) * g, rel=1e-12)


def test_decoupled_half_car_is_two_quarter_cars():
    # Dynamic index 1 (MODEL.md section 14): the half car is two quarter cars with half
    # the body each, the rear one a wheelbase behind, on the same bridge and road.
    s = _paper_half_car("PT2", "RNMST", dynamic_index=1.0, stop_time=0.4)
    spec = s.fleet[0]
    h = spec.half_car
    v = dataclasses.replace(spec.vehicle, m_v=h.m_b / 2, m_t=h.m_t1, k_s=h.k_s1, c_s=h.c_s1)
    pair = dataclasses.replace(s, vehicles=(
        VehicleSpec(vehicle=v, tire=spec.tire),
        VehicleSpec(vehicle=dataclasses.replace(v, x_start=v.x_start - h.wheelbase),
                    tire=spec.tire)))
    one, two = api.run(s), api.run(pair)
    np.testing.assert_allclose(one["w_mid"], two["w_mid"], rtol=0, atol=1e-12)
    for axle in (1, 2):
        np.testing.assert_allclose(one[f"v1.Fz{axle}"], two[f"v{axle}.Fz"], rtol=1e-9,
                                   atol=1e-3)
        np.testing.assert_allclose(one[f"v1.u_t{axle}"], two[f"v{axle}.u_t"], rtol=0,
                                   atol=1e-12)
    z1 = np.asarray(one["v1.u_b"]) + h.a_1 * np.asarray(one["v1.theta"])
    np.testing.assert_allclose(z1, two["v1.u_v"], rtol=0, atol=1e-12)
