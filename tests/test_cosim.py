"""The co-simulation master against the monolithic solver and closed forms (MODEL.md
sections 8 and 11).

A converged implicit step solves the same discrete equations as the monolithic
Newmark/Newton step, so the two must agree to the coupling tolerance, not to a
discretization error.
"""

from dataclasses import replace

import numpy as np
import pytest

from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import CouplingConfig, RoadConfig, Scenario, SimulationConfig
from cbv_cosim.solvers.cosim.master import CouplingError, solve_cosim
from cbv_cosim.solvers.monolithic import solve_monolithic
from cbv_cosim.vehicle_tire.road import RoadProfile

COMPARED = ("u_v", "u_t", "w_mid", "a_v", "a_mid", "Fz")


def _scenario(model="RNMST", n=250, road="iso8608", speed=5.0, stop=1.0, dt=1e-3,
              road_class="A", **coupling):
    s = Scenario()
    return replace(
        s,
        vehicle=replace(s.vehicle, speed=speed),
        tire=replace(s.tire, model=model, n_springs=n),
        road=replace(s.road, type=road, road_class=road_class),
        simulation=replace(s.simulation, dt=dt, stop_time=stop),
        coupling=replace(s.coupling, **coupling),
    )


def _rel_error(a, b, name):
    return np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))


def _compare(s, fmu_dir, road=None):
    road = road_for_scenario(s) if road is None else road
    mono = solve_monolithic(s, road)
    cosim = solve_cosim(s, road, fmu_dir=fmu_dir)
    return mono, cosim


@pytest.mark.parametrize(
    "model,n,road,speed",
    [
        ("NSST", 1, "iso8608", 5.0),
        ("NMST", 25, "iso8608", 5.0),
        ("RNMST", 250, "iso8608", 5.0),
        ("NSST", 1, "filtered_noise", 20.0),
        ("NMST", 25, "filtered_noise", 20.0),
        ("RNMST", 250, "filtered_noise", 20.0),
    ],
)
def test_implicit_cosimulation_equals_monolithic(fmu_dir, model, n, road, speed):
    # Whole crossing at 20 m/s; the first 2 s (10 m, past midspan influence) at 5 m/s.
    s = _scenario(model, n, road, speed, stop=25.0 / speed if speed > 5 else 2.0)
    mono, cosim = _compare(s, fmu_dir)
    for name in COMPARED:
        assert _rel_error(cosim, mono, name) < 1e-8, name
    np.testing.assert_array_equal(cosim["n_active"], mono["n_active"])


def test_implicit_cosimulation_equals_monolithic_through_separation(fmu_dir):
    # A 3 cm step down at 2.5 m: the wheel flies, lands and bounces.
    s = _scenario("NMST", 25, "file", 20.0, stop=0.5)
    x = np.array([-2.0, 2.5, 2.5 + 1e-3, 30.0])
    road = RoadProfile(x, np.array([0.0, 0.0, -0.03, -0.03]))
    mono, cosim = _compare(s, fmu_dir, road)
    airborne = mono["n_active"] == 0
    assert airborne.sum() > 5
    assert np.all(cosim["Fz"][airborne] == 0.0)
    for name in COMPARED:
        assert _rel_error(cosim, mono, name) < 1e-8, name


@pytest.mark.parametrize("acceleration", ["none", "aitken", "iqn-ils"])
def test_each_acceleration_converges_to_the_same_solution(fmu_dir, acceleration):
    s = _scenario(stop=0.5, acceleration=acceleration)
    mono, cosim = _compare(s, fmu_dir)
    for name in COMPARED:
        assert _rel_error(cosim, mono, name) < 1e-8, name


@pytest.mark.parametrize("road,speed", [("iso8608", 5.0), ("filtered_noise", 20.0)])
def test_iqn_ils_needs_fewer_iterations_than_plain_fixed_point(fmu_dir, road, speed):
    counts = {}
    for acceleration in ("none", "iqn-ils"):
        s = _scenario(road=road, speed=speed, stop=1.0, acceleration=acceleration)
        counts[acceleration] = solve_cosim(s, road_for_scenario(s), fmu_dir=fmu_dir).coupling[
            "iterations_mean"
        ]
    assert counts["iqn-ils"] < counts["none"] - 0.5, counts


@pytest.mark.parametrize("model,n,dts", [("RNMST", 250, (2e-3, 1e-3, 5e-4)),
                                         ("NSST", 1, (5e-4, 2.5e-4, 1.25e-4))])
def test_explicit_coupling_error_decreases_at_first_order(fmu_dir, model, n, dts):
    # NSST puts the whole tire stiffness on one point: at dt >= 1 ms its explicit
    # coupling is not yet in the asymptotic range (errors of order 1 in Fz), so its
    # order is measured at smaller steps.
    errors = []
    for dt in dts:
        s = _scenario(model, n, "flat", 20.0, stop=1.0, dt=dt, method="explicit")
        mono, cosim = _compare(s, fmu_dir)
        errors.append(_rel_error(cosim, mono, "w_mid"))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # The held (one-step-lagged) interface value is a first-order splitting error.
    assert np.all(orders > 0.8) and np.all(orders < 1.3), (errors, orders)


def test_almost_constant_moving_force_lands_on_fryba(fmu_dir):
    # A nearly massless wheel under a very soft suspension carries the weight as an
    # almost constant force: the bridge (undamped) must follow the closed form.
    s = Scenario()
    P_mass = 4.8e4
    s = replace(
        s,
        vehicle=replace(s.vehicle, m_v=P_mass, m_t=1.0, k_s=1e3, c_s=0.0, speed=20.0),
        tire=replace(s.tire, model="NSST", n_springs=1),
        bridge=replace(s.bridge, damping_ratio=0.0),
        road=RoadConfig(type="flat"),
        simulation=SimulationConfig(dt=5e-4),
        coupling=CouplingConfig(),
    )
    res = solve_cosim(s, road_for_scenario(s), fmu_dir=fmu_dir)
    b = s.bridge
    P = (P_mass + 1.0) * s.vehicle.g
    mu, L, v = b.rho * b.A, b.length, s.vehicle.speed
    t = res["t"]
    w = np.zeros_like(t)
    for k in range(1, b.modes + 1):
        omega = (k * np.pi / L) ** 2 * np.sqrt(b.E * b.I / mu)
        Omega = k * np.pi * v / L
        S = Omega / omega
        qk = -(2 * P / (mu * L * omega**2)) * (np.sin(Omega * t) - S * np.sin(omega * t)) / (
            1 - S**2
        )
        w += np.sin(k * np.pi / 2) * qk
    err = np.max(np.abs(res["w_mid"] - w)) / np.max(np.abs(w))
    assert err < 5e-3, err


def test_non_convergence_names_the_time(fmu_dir):
    s = _scenario(stop=0.05, tolerance=1e-30, max_iterations=2)
    with pytest.raises(CouplingError, match=r"t = 0\.001"):
        solve_cosim(s, road_for_scenario(s), fmu_dir=fmu_dir)


def test_nan_reaching_an_fmu_is_an_error_naming_the_time(fmu_dir, monkeypatch):
    from cbv_cosim.solvers.cosim import coupled

    original = coupled.Coupled.step

    def poisoned(self, name, t, dt, y):
        if name == "vehicle" and t >= 0.01:
            y = np.full_like(y, np.nan)
        return original(self, name, t, dt, y)

    monkeypatch.setattr(coupled.Coupled, "step", poisoned)
    s = _scenario(stop=0.05)
    with pytest.raises(Exception, match=r"t = 0\.01") as info:
        solve_cosim(s, road_for_scenario(s), fmu_dir=fmu_dir)
    assert "contact.w" in str(info.value)


def test_nan_coming_out_of_an_fmu_is_an_error_naming_the_time(fmu_dir, monkeypatch):
    from cbv_cosim.solvers.cosim import fmu_runner

    # The bridge FMU starts answering NaN once it has stepped past t = 0.02 s.
    original_step, original_read = fmu_runner.FmuRunner.do_step, fmu_runner.FmuRunner.read

    def step(self, t, dt):
        self.time = t + dt
        return original_step(self, t, dt)

    def read(self, signals):
        values = original_read(self, signals)
        if self.instance_name == "bridge" and self.time > 0.0205:
            values[0] = np.nan
        return values

    monkeypatch.setattr(fmu_runner.FmuRunner, "do_step", step)
    monkeypatch.setattr(fmu_runner.FmuRunner, "read", read)
    s = _scenario(stop=0.05)
    with pytest.raises(CouplingError, match=r"bridge FMU at t = 0\.021 s: contact\[1\]\.w = nan"):
        solve_cosim(s, road_for_scenario(s), fmu_dir=fmu_dir)
