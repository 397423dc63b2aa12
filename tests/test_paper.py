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

from cbv_cosim.paper.analysis import bands, peak, settle_time
from cbv_cosim.paper.claims import evaluate_claims
from cbv_cosim.paper.command import paper_command
from cbv_cosim.paper.data import MODELS, QUANTITIES, SCENARIOS, STATS, TABLE_I
from cbv_cosim.paper.outputs import FIGURES, REPORT_HTML, REPORT_MD, TABLE_CSV, TABLE_MD
from cbv_cosim.paper.runs import INITIAL_STATES, Case, paper_scenario, run_cases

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
