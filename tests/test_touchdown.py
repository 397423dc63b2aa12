"""Touchdown on a rising road: where the spring law jumps (MODEL.md section 4), a step
is solved on the law's closed graph (docs/MODEL.md, "Choices beyond the model").

A spring that touches with ``delta' > 0`` jumps from 0 to ``(c_t/n) delta'``. If a
step's root falls into that jump the equations have no exact root; plain Newton
cycles. With the closed graph (a spring at ``delta = 0`` carries any force in
``[0, (c_t/n) delta']``) the root exists and is unique: the wheel sits where the
spring touches, and the touching springs carry the share of their jump that
balances the step.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.fmu_state import decode_state, encode_state
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers import monolithic
from cbv_cosim.solvers.cosim.master import solve_cosim
from cbv_cosim.solvers.monolithic import solve_monolithic
from cbv_cosim.vehicle_tire.contact import make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.road import RoadProfile
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleTire

K_T = 1.08e9
C_T = 2.9e3
CAR = QuarterCar()
DT = 1e-3
RISE = 1.0  # m/s: the road under the wheel rises (bridge kinematics w_rate)
# Equations of motion at the step end, relative to the weight: rounding of a = a0 du
# (a0 = 4e6 /s^2) is ~1e-12; the smallest jump here (RNMST's centre spring) is 2e-4.
RESIDUAL = 1e-10
COMPARED = ("u_v", "u_t", "w_mid", "a_v", "a_mid", "Fz")
CASES = [(model, n, p) for model, n in (("NSST", 1), ("NMST", 25), ("RNMST", 25))
         for p in (1.0, 1.5)]


def airborne_vehicle(model, n, exponent):
    """At rest in the air over the bridge (flat road, bridge kinematics far below)."""
    k_t = K_T if exponent == 1.0 else K_T / np.sqrt(1e-3)  # Hertz: same force at 1 mm
    contact = make_contact(model, k_t, C_T, n, 0.25, exponent, 0.2)
    road = RoadProfile(np.array([-5.0, 50.0]), np.zeros(2))
    veh = VehicleTire(CAR, Footprint(contact, road, 40.0), 20.0, 5.0)
    veh.initialize("unloaded", BridgeKinematics(w=-1.0))
    return veh


def touchdown_step(model, n, exponent, fraction=0.3):
    """A vehicle and the bridge kinematics of a step whose root lies in a touchdown jump.

    The road under the wheel rises at ``RISE`` and ends the step just above where the
    wheel would be in free flight, by ``fraction`` of the window ``J/S`` (``J`` the
    jump of the springs touching first, ``S`` the wheel's dynamic stiffness): for
    ``0 < fraction < 1`` the wheel cannot stay clear (it would be below the road) nor
    compress the springs (their dampers alone would push it back above the touch
    height); the balance takes ``fraction`` of their jump.
    """
    veh = airborne_vehicle(model, n, exponent)
    start = veh.get_state()
    veh.step(DT, BridgeKinematics(w=-1.0))
    u_free, v_free = veh.u[1], veh.v[1]
    veh.set_state(start)
    # NSST, NMST: every spring touches at the top of the flat road; RNMST (odd n):
    # the centre spring first.
    touching = 1 if model == "RNMST" else n
    # Wheel at the touch height u_free + eps: the balance needs S eps, the jump there
    # is J = touching (c_t/n) (RISE - v_free - c0 eps); S eps = fraction J.
    cn, c0, S = touching * veh.contact.cn, Newmark(DT).c0, veh.wheel_stiffness(DT)
    eps = fraction * cn * (RISE - v_free) / (S + fraction * cn * c0)
    return veh, BridgeKinematics(w=u_free + eps, w_rate=RISE), touching


def plain_newton(veh, bridge, iterations=60):
    """The step as plain Newton on the 2-DOF equations (no safeguard): its corrections."""
    nm = Newmark(DT)
    A = nm.a0 * CAR.mass + nm.c0 * CAR.damping + CAR.stiffness
    hv, ha = nm.history(veh.u, veh.v, veh.a)
    b = CAR.gravity - CAR.mass @ ha - CAR.damping @ hv
    x_c = veh.x_start + veh.speed * (veh.t + DT)
    h, h_rate, _ = veh.footprint.heights(x_c, veh.speed, bridge)
    u = veh.u.copy()
    corrections = []
    for _ in range(iterations):
        forces = veh.contact.evaluate(u[1], nm.c0 * u[1] + hv[1], h, h_rate)
        R = A @ u - b
        R[1] -= forces.Fz
        J = A.copy()
        J[1, 1] += forces.stiffness + nm.c0 * forces.damping
        du = np.linalg.solve(J, -R)
        corrections.append(du[1])
        if np.max(np.abs(du)) <= 1e-13:
            break
        u = u + du
    return np.array(corrections)


def wheel_residuals(veh, out):
    """Equations of motion (MODEL.md section 3) at the step end, relative to the weight."""
    (u_v, u_t), (v_v, v_t), (a_v, a_t) = veh.u, veh.v, veh.a
    spring = CAR.k_s * (u_v - u_t) + CAR.c_s * (v_v - v_t)
    r_body = CAR.m_v * a_v - (-spring - CAR.m_v * CAR.g)
    r_wheel = CAR.m_t * a_t - (spring - CAR.m_t * CAR.g + out.Fz)
    return r_body / CAR.weight, r_wheel / CAR.weight


@pytest.mark.parametrize("model,n,exponent", CASES)
def test_plain_newton_cycles_on_the_constructed_step(model, n, exponent):
    veh, bridge, _ = touchdown_step(model, n, exponent)
    corrections = plain_newton(veh, bridge)
    assert corrections.size == 60  # never converged
    last, before = corrections[-1], corrections[-2]
    assert abs(last) > 1e-10  # far above the 1e-13 m tolerance
    assert abs(last + before) <= 1e-6 * abs(last)  # back and forth: a two-cycle


@pytest.mark.parametrize("model,n,exponent", CASES)
def test_touchdown_step_sits_on_the_closed_graph(model, n, exponent):
    veh, bridge, touching = touchdown_step(model, n, exponent)
    contact = veh.contact
    out = veh.step(DT, bridge)
    # R = 0: both equations of motion hold with the reported force.
    r_body, r_wheel = wheel_residuals(veh, out)
    assert abs(r_body) < RESIDUAL and abs(r_wheel) < RESIDUAL
    # The wheel sits exactly where the first springs touch (delta = 0).
    assert veh.u[1] == bridge.w
    f = out.spring_forces
    springs = np.flatnonzero(f > 0.0)
    assert springs.size == touching
    if model == "RNMST":
        assert springs.tolist() == [n // 2]  # the centre spring
    # Their forces lie inside the closed graph [0, (c_t/n) delta'], strictly here.
    delta_rate = (bridge.w_rate - veh.v[1]) * contact.inv_cos[springs]
    jump = contact.cn * delta_rate
    assert np.all(f[springs] > 0.0) and np.all(f[springs] < jump)
    theta = f[springs] / jump
    np.testing.assert_allclose(theta, theta[0], rtol=1e-12)  # one share for all of them
    # Outputs consistent with these forces.
    Fz_i = f * contact.cos_theta
    assert out.Fz == pytest.approx(Fz_i.sum(), rel=1e-14)
    assert out.Fz_bridge == pytest.approx(out.Fz, rel=1e-14)  # all on the bridge
    assert out.My == pytest.approx(Fz_i @ contact.xi, rel=1e-12, abs=1e-9 * out.Fz)
    assert out.n_active == touching
    k_delta = contact.kn if exponent == 1.0 else 0.0  # at delta = 0, compressed side
    assert out.stiffness == pytest.approx(touching * k_delta, rel=1e-14)


@pytest.mark.parametrize("model,n,exponent", [("NSST", 1, 1.0), ("RNMST", 25, 1.5)])
@pytest.mark.parametrize("fraction", [1e-6, 0.999999])
def test_touchdown_share_follows_the_balance_to_both_ends(model, n, exponent, fraction):
    veh, bridge, _ = touchdown_step(model, n, exponent, fraction)
    out = veh.step(DT, bridge)
    assert veh.u[1] == bridge.w
    springs = np.flatnonzero(out.spring_forces > 0.0)
    jump = veh.contact.cn * (bridge.w_rate - veh.v[1]) * veh.contact.inv_cos[springs]
    theta = out.spring_forces[springs] / jump
    # theta = fraction: the deeper below the road free flight would end, the more of
    # the jump it takes to hold the wheel at the touch height.
    np.testing.assert_allclose(theta, fraction, rtol=1e-6)
    assert max(abs(r) for r in wheel_residuals(veh, out)) < RESIDUAL


def test_outside_the_window_the_step_is_ordinary():
    """Free flight ending above the road, or far enough below it: no spring at delta = 0."""
    for fraction, expect_contact in ((-0.5, False), (3.0, True)):
        veh, bridge, _ = touchdown_step("NSST", 1, 1.0, fraction)
        out = veh.step(DT, bridge)
        assert (out.n_active == 1) == expect_contact
        assert veh.u[1] != bridge.w
        if expect_contact:
            assert out.spring_forces[0] > veh.contact.cn * (bridge.w_rate - veh.v[1])
        assert max(abs(r) for r in wheel_residuals(veh, out)) < RESIDUAL


def test_touchdown_state_round_trips_through_serialization():
    """At a touchdown the forces are not a function of the state alone: a serialized
    state carries the outputs, and stepping on from it repeats the run bit for bit."""
    veh, bridge, _ = touchdown_step("NMST", 25, 1.0)
    out = veh.step(DT, bridge)
    state = decode_state(encode_state(veh.get_state()))
    fresh = airborne_vehicle("NMST", 25, 1.0)
    fresh.set_state(state)
    assert fresh.outputs.Fz == out.Fz and fresh.outputs.n_active == out.n_active
    np.testing.assert_array_equal(fresh.outputs.spring_forces, out.spring_forces)
    np.testing.assert_array_equal(fresh.u, veh.u)
    later = BridgeKinematics(w=bridge.w + DT * RISE, w_rate=RISE)
    a, b = veh.step(DT, later), fresh.step(DT, later)
    assert a.Fz == b.Fz
    np.testing.assert_array_equal(veh.u, fresh.u)


# -- the two failures that showed it, now running ----------------------------------------
def pt2(model, seed, dt, **coupling):
    """The paper's PT2 case: filtered noise class A, 20 m/s, 250 springs, static start."""
    s = Scenario()
    return replace(
        s,
        vehicle=replace(s.vehicle, speed=20.0, initial_state="static"),
        tire=replace(s.tire, model=model, n_springs=250),
        road=replace(s.road, type="filtered_noise", road_class="A", seed=seed),
        simulation=replace(s.simulation, dt=dt),
        coupling=replace(s.coupling, method="implicit", **coupling),
    )


def _rel_error(a, b, name):
    return np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))


@pytest.mark.parametrize("order", ["vehicle-first", "bridge-first"])
def test_paper_pt2_nmst_cosimulation_equals_monolithic(fmu_dir, order):
    # Vehicle first, the VehicleTire FMU used to fail at t = 1.021 s: an iterate of
    # the bridge kinematics put that step's root into a touchdown jump.
    # Vehicle first iterates on the bridge kinematics, and the stiff tire turns their
    # error into a force error k_t |w| / Fz ~ 100 times larger (relative): the 1e-8
    # bound on Fz needs the interface converged to 1e-11 in that order. Bridge first
    # iterates on the load itself and keeps the default 1e-10.
    tolerance = 1e-11 if order == "vehicle-first" else 1e-10
    s = pt2("NMST", 0, 1e-3, order=order, tolerance=tolerance)
    road = road_for_scenario(s)
    mono = solve_monolithic(s, road)
    cosim = solve_cosim(s, road, fmu_dir=fmu_dir)
    assert cosim["t"][-1] == pytest.approx(25.0 / 20.0)
    for name in COMPARED:
        assert _rel_error(cosim, mono, name) < 1e-8, name
    np.testing.assert_array_equal(cosim["n_active"], mono["n_active"])


def test_monolithic_falls_back_on_the_touchdown_step():
    # RNMST, road seed 1, dt = 4 ms: Newton used to cycle at t = 0.056 s.
    s = pt2("RNMST", 1, 4e-3)
    res = solve_monolithic(s, road_for_scenario(s))
    assert res["t"].size == s.n_steps + 1  # the whole crossing
    assert res.coupling["fallback_steps"] > 0
    fallback = res["newton_iterations"] > monolithic.NEWTON_MAX_ITER
    assert np.count_nonzero(fallback) == res.coupling["fallback_steps"]
    assert res["t"][fallback][0] == pytest.approx(0.056)
    assert np.all(res["Fz"] >= 0.0) and np.all(res.spring_forces >= 0.0)


def test_cosimulation_equals_monolithic_through_the_fallback(fmu_dir):
    # The fallback's closed-graph solution is the co-simulation's, step for step.
    s = pt2("RNMST", 1, 4e-3)
    road = road_for_scenario(s)
    mono = solve_monolithic(s, road)
    assert mono.coupling["fallback_steps"] > 0
    cosim = solve_cosim(s, road, fmu_dir=fmu_dir)
    for name in COMPARED:
        assert _rel_error(cosim, mono, name) < 1e-8, name
    np.testing.assert_array_equal(cosim["n_active"], mono["n_active"])


def test_exact_patch_has_no_fallback():
    s = pt2("RNMST", 1, 4e-3)
    s = replace(s, simulation=replace(s.simulation, patch="exact", stop_time=0.1))
    with pytest.raises(ConvergenceError, match=r"t = 0\.056 s") as info:
        solve_monolithic(s, road_for_scenario(s))
    assert info.value.time == pytest.approx(0.056)


def test_newton_that_merely_runs_out_of_iterations_is_still_an_error(monkeypatch):
    # The fallback is for the two-cycle across a jump only, not for a Newton cut short.
    monkeypatch.setattr(monolithic, "NEWTON_MAX_ITER", 2)
    s = pt2("RNMST", 1, 4e-3)
    s = replace(s, simulation=replace(s.simulation, stop_time=0.02))
    with pytest.raises(ConvergenceError, match="monolithic Newton iteration did not converge"):
        solve_monolithic(s, road_for_scenario(s))
