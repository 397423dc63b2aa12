"""The run budget of traffic (cbv_cosim.budget): every vehicle counts, and a
co-simulation of more contact points than a Bridge FMU is built with is refused
before anything is built or run."""

from __future__ import annotations

import pytest

from cbv_cosim import budget
from cbv_cosim.errors import InputError
from cbv_cosim.scenario import scenario_from_dict


def _traffic(n: int, method: str = "implicit") -> dict:
    return {"coupling": {"method": method}, "tire": {"model": "NSST"},
            "vehicles": [{"entry_time": 0.5 * j} for j in range(n)]}


def test_the_estimate_grows_with_the_vehicles():
    one, ten = (budget.estimate(scenario_from_dict(_traffic(n))) for n in (1, 10))
    assert ten.memory_bytes > one.memory_bytes
    assert ten.seconds > 5 * one.seconds
    assert ten.springs == 10 * one.springs


def test_a_half_car_counts_two_contact_points():
    s = scenario_from_dict({"vehicles": [{"type": "half_car"}, {}]})
    assert s.contact_points == 3
    assert budget.estimate(s).springs == 3 * 250


def test_too_many_vehicles_for_a_cosimulation_is_one_line():
    n = budget.MAX_FMU_CONTACTS + 1
    with pytest.raises(InputError) as info:
        budget.check(scenario_from_dict(_traffic(n)))
    assert info.value.key == "vehicles"
    assert f"{n} contact points" in str(info.value) and "monolithic" in str(info.value)
    budget.check(scenario_from_dict(_traffic(n, "monolithic")))  # the monolithic solver takes it
