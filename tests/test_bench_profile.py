"""``cbv bench --profile``: where one PT1 step's time goes, per solver."""

from __future__ import annotations

import re

from cbv_cosim.bench.profile import profile


def test_the_profile_names_the_solvers_and_their_hot_functions(fmu_dir):
    lines: list[str] = []
    profile(lines.append, steps=20, top=5, fmu_dir=fmu_dir)
    heads = [line for line in lines if line.startswith("PT1, ")]
    assert [h.split(":")[0] for h in heads] == ["PT1, monolithic", "PT1, implicit"]
    assert all(re.search(r"\d+ us per step over 20 steps", h) for h in heads)
    rows = [line for line in lines if re.match(r"\s+\d+\.\d\s+\d+\.\d\s+\d+\.\d\d\s", line)]
    assert len(rows) == 10  # five per solver
    assert any("monolithic.py" in row for row in rows)
    assert any("vehicle_tire/" in row for row in rows)


def test_step_costs_are_corrected_for_the_machine(monkeypatch):
    """A step cost's ratio to its earlier figure divides both by the reference workload of
    their own run: a machine twice as slow doubles both and leaves the ratio."""
    from cbv_cosim.bench import sections, speed

    monkeypatch.setitem(speed.BEFORE, "reference", 10.0)
    monkeypatch.setitem(speed.BEFORE, "monolithic PT1", 500.0)
    rows = sections._speed_row("monolithic PT1", 400.0, 20.0)
    assert rows[0].value == 400.0 and rows[0].target == 70.0
    assert rows[1].value == (400.0 / 20.0) / (500.0 / 10.0)
    assert rows[1].target == round(70 / 190, 3)


def test_iqn_update_figure_times_the_update():
    from cbv_cosim.bench.speed import iqn_update_us, reference_us

    assert 0.0 < iqn_update_us(steps=30) < 1e4
    assert 0.0 < reference_us(repeats=1) < 1e4
