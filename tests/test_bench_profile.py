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
