"""Per-span results and support reactions of a continuous deck (MODEL.md section 13):
the replay of the deck under the recorded loads, reactions and static references
against the closed forms of two equal continuous spans."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cbv_cosim.api import run, save
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.results.spans import deck_beam, reactions, replay, span_summary

L_SPAN = 20.0
EI = 27.5e9 * 0.12
MONO = {"method": "monolithic"}


@pytest.fixture(scope="module")
def standing():
    """A quarter car standing (1e-4 m/s) at the middle of span 1 of two equal spans,
    the heavily damped deck run to rest."""
    return run({"coupling": MONO, "bridge": {"spans": [L_SPAN, L_SPAN], "damping_ratio": 0.5},
                "tire": {"model": "NSST"}, "vehicle": {"speed": 1e-4, "x_start": L_SPAN / 2,
                                                       "c_s": 5e6},
                "simulation": {"stop_time": 3.0, "dt": 2e-3}})


def test_reactions_of_a_standing_load_on_two_spans(standing):
    x, R = reactions(standing)
    P = standing["Fz_bridge"][-1]
    np.testing.assert_allclose(x, [0.0, L_SPAN, 2 * L_SPAN])
    # Middle support 11 P/16; the loaded span's end 13 P/32, the other -3 P/32.
    np.testing.assert_allclose(R[-1] / P, [13 / 32, 11 / 16, -3 / 32], atol=1e-4)
    # The load, all carried; what is left is the deck's inertia 3 s after the start
    # (2e-7 of the load).
    assert R[-1].sum() == pytest.approx(P, rel=1e-6)


def test_static_reference_is_the_continuous_influence_line(standing):
    # The quasi-static deflection under the load: 23 P l^3 / (1536 EI), by the FE static
    # solve (the 5 modes of the dynamic response give 0.99 of it).
    P = standing.contacts[0].static_load
    expected = 23 * P * L_SPAN**3 / (1536 * EI)
    assert standing.quasi_static_deflection()[-1] == pytest.approx(expected, rel=1e-4)
    spans = span_summary(standing)["spans"]
    assert spans[0]["static_reference"] == pytest.approx(expected, rel=1e-4)
    assert standing.static_reference == pytest.approx(expected, rel=1e-4)


@pytest.fixture(scope="module")
def three_spans():
    return {"bridge": {"spans": [20.0, 30.0, 20.0]}, "vehicle": {"speed": 20.0},
            "tire": {"model": "RNMST", "n_springs": 50}, "road": {"type": "iso8608", "seed": 1}}


def test_replay_gives_back_the_sensor_column(three_spans, fmu_dir):
    mono = run({**three_spans, "coupling": MONO})
    cosim = run({**three_spans, "simulation": {"stop_time": 1.0}},
                fmu_dir=ensure_fmus(fmu_dir))
    for r in (mono, cosim):
        beam = deck_beam(r.scenario)
        q, *_ = replay(r, beam)
        w = q @ beam.shapes(r.scenario.bridge.sensor)[0]
        assert np.max(np.abs(w - r["w_mid"])) <= 1e-9 * np.max(np.abs(r["w_mid"]))


def test_summary_of_a_continuous_deck(three_spans, tmp_path):
    r = run({**three_spans, "coupling": MONO})
    save(r, tmp_path / "out", plots=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [s["span"] for s in summary["spans"]] == [1, 2, 3]
    assert [s["midspan"] for s in summary["spans"]] == [10.0, 35.0, 60.0]
    first = summary["spans"][0]
    # The sensor is span 1's midspan by default: its DAF is the run's.
    assert first["daf"] == pytest.approx(summary["daf"], rel=1e-12)
    assert first["w"]["min"] == pytest.approx(min(r["w_mid"]), rel=1e-9)
    assert [s["x"] for s in summary["reactions"]] == [0.0, 20.0, 50.0, 70.0]
    weight = r.contacts[0].static_load
    for s in summary["reactions"]:
        assert s["max"] < 2.5 * weight and s["min"] > -weight
    assert "static_midspan_deflection" not in summary


def test_a_single_span_reports_no_spans():
    r = run({"coupling": MONO, "simulation": {"stop_time": 0.2}, "tire": {"model": "NSST"}})
    assert span_summary(r) is None
    r = run({"coupling": MONO, "simulation": {"stop_time": 0.2}, "tire": {"model": "NSST"},
             "bridge": {"spans": [25.0]}})
    assert span_summary(r) is None
