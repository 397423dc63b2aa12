"""Beyond the paper: its crossings with a half car (MODEL.md section 14) built from its
quarter car, each axle carrying half of it.

The half car has the quarter car's body (``m_b = m_v``) on two axles ``a_1 = a_2``
from the centre of gravity, each with half the quarter car's wheel, suspension and
tire (``m_t/2``, ``k_s/2``, ``c_s/2``, ``k_t/2``, ``c_t/2``); its pitch inertia is set
by the dynamic index ``I_b/(m_b a_1 a_2)``: 1.0 decouples the axles into two quarter
cars with half the body each, a lower index couples them through the pitch.

The half car reads the quarter car's road: over the quarter car's extent exactly
the profile of the paper's run, and on the longer path of the two axles (the rear
starts a wheelbase behind, the front leaves a wheelbase beyond the span) the same
road where the generator does not depend on the extent (ISO 8608 harmonics: the
phases do not depend on the grid), or the filtered-noise process continued from
the quarter car's profile both ways (the process is Markov and reversible, so the
continuation has its statistics). The runs are monolithic.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cbv_cosim import api
from cbv_cosim.results import Results
from cbv_cosim.roughness import iso_g0, road_for_scenario, target_variance
from cbv_cosim.scenario import HalfCarConfig, Scenario, TireConfig, VehicleSpec, validate
from cbv_cosim.vehicle_tire.road import RoadProfile

A_1 = 2.0  # m, front axle ahead of the centre of gravity
A_2 = 2.0  # m, rear axle behind it
DYNAMIC_INDEX = 0.8  # I_b / (m_b a_1 a_2); 1.0: two independent quarter cars
HALF_CAR_MODELS = ("NSST", "RNMST")
PREFIX = "v1"  # the result columns of the run's only vehicle
AXLES = (1, 2)  # front, rear


def half_tire(tire: TireConfig) -> TireConfig:
    """Half of the quarter car's tire: ``k_t/2``, ``c_t/2``, the same springs."""
    return dataclasses.replace(tire, k_t=0.5 * tire.k_t, c_t=0.5 * tire.c_t)


def half_car_config(quarter: Scenario, dynamic_index: float = DYNAMIC_INDEX,
                    a_1: float = A_1, a_2: float = A_2) -> HalfCarConfig:
    """The quarter car of ``quarter`` split over two axles."""
    v = quarter.vehicle
    return HalfCarConfig(m_b=v.m_v, I_b=dynamic_index * v.m_v * a_1 * a_2, a_1=a_1, a_2=a_2,
                         k_s1=0.5 * v.k_s, c_s1=0.5 * v.c_s, m_t1=0.5 * v.m_t,
                         k_s2=0.5 * v.k_s, c_s2=0.5 * v.c_s, m_t2=0.5 * v.m_t)


def half_car_scenario(quarter: Scenario, dynamic_index: float = DYNAMIC_INDEX) -> Scenario:
    """The scenario of ``quarter`` (a single quarter car) with the half car instead.

    The front contact starts where the quarter car's does; without a stop time the run
    lasts until the rear contact leaves the span (a wheelbase longer)."""
    half = half_car_config(quarter, dynamic_index)
    tire = half_tire(quarter.tire)
    spec = VehicleSpec(vehicle=quarter.vehicle, tire=tire, half_car=half, tire2=tire)
    return validate(dataclasses.replace(quarter, vehicles=(spec,)))


def quarter_of(scenario: Scenario) -> Scenario:
    """The quarter car scenario a half car scenario was built from (same run length)."""
    return dataclasses.replace(scenario, vehicles=())


def _continue_noise(z0: float, n: int, a: float, step_std: float,
                    rng: np.random.Generator) -> np.ndarray:
    """``n`` further points of the AR(1) process ``r' = a r + step_std eps`` from ``z0``."""
    out = np.empty(n)
    z = z0
    eps = rng.standard_normal(n)
    for j in range(n):
        z = a * z + step_std * eps[j]
        out[j] = z
    return out


def half_car_road(scenario: Scenario) -> RoadProfile:
    """The half car's road: the quarter car's profile where it has one (module doc)."""
    own = road_for_scenario(scenario)
    road = scenario.road
    if road.type != "filtered_noise":
        return own
    quarter = road_for_scenario(quarter_of(scenario))
    k = int(round((quarter.x[0] - own.x[0]) / road.dx))
    m = quarter.x.size
    if k < 0 or k + m > own.x.size:
        raise ValueError("the half car's road does not cover the quarter car's")
    # The exact discretisation of filtered_noise_heights, forward and backward.
    var = target_variance("filtered_noise", iso_g0(road.road_class), n_c=road.n_c)
    a = math.exp(-2.0 * math.pi * road.n_c * road.dx)
    step_std = math.sqrt(var * -math.expm1(-4.0 * math.pi * road.n_c * road.dx))
    rng = np.random.default_rng([road.seed, 14])
    before = _continue_noise(float(quarter.z[0]), k, a, step_std, rng)[::-1]
    after = _continue_noise(float(quarter.z[-1]), own.x.size - k - m, a, step_std, rng)
    z = np.concatenate([before, quarter.z, after])
    return RoadProfile(own.x, z, name=f"{quarter.name}, continued for the half car")


def run(scenario: Scenario) -> Results:
    """One half car run, monolithic, on :func:`half_car_road`."""
    solve, uses_fmus = api.solver_for("monolithic")
    assert not uses_fmus
    road = half_car_road(scenario)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        results = solve(scenario, road)
    if results.road_x is None:
        results.road_x, results.road_z = road.x, road.z
    results.coupling.setdefault("method", "monolithic")
    return results


def column(results: Results, name: str) -> np.ndarray:
    """Column ``name`` (``theta_acc``, ``Fz1``, ...) of the half car."""
    return np.asarray(results[f"{PREFIX}.{name}"])


def axle_loads(scenario: Scenario) -> tuple[float, float]:
    """Static axle loads ``W_1``, ``W_2`` (N), MODEL.md section 14."""
    spec = scenario.fleet[0]
    h, g = spec.half_car, spec.vehicle.g
    base = h.a_1 + h.a_2
    return ((h.m_b * h.a_2 / base + h.m_t1) * g, (h.m_b * h.a_1 / base + h.m_t2) * g)
