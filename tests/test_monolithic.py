"""The monolithic Newmark/Newton solver: separation, convergence order, energy balance,
the interface patch and its errors (MODEL.md sections 2-8)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cbv_cosim.bridge.beam import BridgeModes, ContactLoad, ModalBeam
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.scenario import (
    BridgeConfig,
    Scenario,
    SimulationConfig,
    TireConfig,
    VehicleConfig,
)
from cbv_cosim.solvers import monolithic
from cbv_cosim.solvers.monolithic import solve_monolithic
from cbv_cosim.vehicle_tire.road import RoadProfile

SPEED = 20.0


def scenario(model="NSST", n=1, dt=1e-3, stop_time=None, patch="linear", speed=SPEED,
             conservative=False, **vehicle):
    """The paper's vehicle and bridge with a chosen tire; ``conservative``: no damping at all."""
    tire = TireConfig(model=model, n_springs=n)
    veh = VehicleConfig(speed=speed, **vehicle)
    bridge = BridgeConfig()
    if conservative:
        tire = dataclasses.replace(tire, c_t=0.0)
        veh = dataclasses.replace(veh, c_s=0.0)
        bridge = dataclasses.replace(bridge, damping_ratio=0.0)
    return Scenario(vehicle=veh, tire=tire, bridge=bridge,
                    simulation=SimulationConfig(dt=dt, stop_time=stop_time, patch=patch))


def flat_road():
    return RoadProfile(np.array([-1.0, 40.0]), np.zeros(2))


def harmonic_road(amplitude=1e-3, wavelength=5.0):
    x = np.arange(-1.0, 40.0, 1e-3)
    return RoadProfile(x, amplitude * np.sin(2 * np.pi * x / wavelength))


def step_road(x_step=6.0, drop=0.03, ramp=1e-3):
    """Flat, then down by ``drop`` over ``ramp`` metres at ``x_step``."""
    return RoadProfile(np.array([-1.0, x_step, x_step + ramp, 40.0]),
                       np.array([0.0, 0.0, -drop, -drop]))


def replay_bridge(results, patch="linear"):
    """Modal history of the run recomputed from its recorded contact load.

    Given the contact load, the modal rows of the monolithic system are
    ``M_k q'' + C_k q' + K_k q = Q_k`` at each step end, which ``BridgeModes`` steps
    independently: with the linear patch the load is ``(Fz_bridge, My)`` at ``x_c``
    (MODEL.md section 2), with the exact patch each spring's ``Fz_i`` at ``x_c + xi_i``.
    """
    sc = results.scenario
    b = sc.bridge
    beam = ModalBeam(b.length, b.E, b.I, b.A, b.rho, b.modes, b.damping_ratio)
    xi = results.spring_offsets
    cos = np.sqrt(sc.tire.radius**2 - xi**2) / sc.tire.radius if sc.tire.model == "RNMST" else 1
    x = results["x"]

    def loads(i):
        if patch == "linear":
            return [ContactLoad(x[i], sc.vehicle.speed, results["Fz_bridge"][i], results["My"][i])]
        Fz_i = results.spring_forces[i] * cos
        xs = x[i] + xi
        return [ContactLoad(p, sc.vehicle.speed, f, 0.0)
                for p, f in zip(xs, Fz_i, strict=True) if 0.0 <= p <= b.length]

    modes = BridgeModes(beam)
    modes.initialize(loads(0))
    n = x.size
    q, q_rate, q_acc = (np.zeros((n, beam.n_modes)) for _ in range(3))
    q_acc[0] = modes.q_acc
    for i in range(1, n):
        modes.step(sc.simulation.dt, loads(i))
        q[i], q_rate[i], q_acc[i] = modes.q, modes.q_rate, modes.q_acc
    return beam, q, q_rate, q_acc


# -- separation -----------------------------------------------------------------------------
@pytest.mark.parametrize("model,n", [("NSST", 1), ("NMST", 25), ("RNMST", 250)])
def test_separation_on_a_step_down(model, n):
    sc = scenario(model, n, stop_time=0.6)  # over the 3 cm step at x = 6 m, then landed
    res = solve_monolithic(sc, step_road())
    Fz = res["Fz"]
    airborne = Fz == 0.0
    assert airborne.sum() >= 10
    assert np.all(res["contact_stiffness"][airborne] == 0.0)
    assert np.all(res["n_active"][airborne] == 0)
    np.testing.assert_array_equal(res.spring_forces[airborne], 0.0)
    assert np.all(Fz >= 0.0) and np.all(res.spring_forces >= 0.0)
    # No spring in contact means no force, and conversely.
    np.testing.assert_array_equal(res["n_active"] == 0, airborne)
    # Airborne after the step, landed again at the end.
    x_air = res["x"][airborne]
    assert x_air.min() > 6.0 - 0.5 * sc.tire.footprint_length
    assert Fz[-1] > 0.0


# -- Newmark order -------------------------------------------------------------------------
def test_newmark_second_order():
    """Linear NSST on a flat road crossing the bridge: error against dt/64 drops 4x per halving."""
    base = 1e-3
    dts = [base, base / 2, base / 4]
    stop = 0.25
    road = flat_road()
    ref = solve_monolithic(scenario(dt=base / 64, stop_time=stop), road)
    assert np.all(ref["n_active"] == 1)  # linear throughout: no separation
    for col in ("u_t", "w_mid"):
        errors = []
        for dt in dts:
            run = solve_monolithic(scenario(dt=dt, stop_time=stop), road)
            k = int(round(base / dt))  # compare at the common times, those of the coarsest
            errors.append(np.max(np.abs(run[col][::k] - ref[col][::64])))
        errors = np.array(errors)
        # Far above round-off and the Newton tolerance (1e-13 m).
        assert errors[-1] > 1e-10, col
        order = np.log2(errors[:-1] / errors[1:])
        assert np.all((order >= 1.8) & (order <= 2.2)), (col, errors, order)


def test_bridge_rows_are_the_bridge_modes_even_for_tiny_steps():
    """Replaying the recorded contact load through ``BridgeModes`` gives the solver's bridge.

    The linear NSST system is solved exactly by Newton's first correction; at a small
    step the whole first increments are below the Newton tolerance and still have to be
    taken, or the bridge stays frozen at rest (zero acceleration under a growing load).
    """
    res = solve_monolithic(scenario(dt=1e-5, stop_time=2e-3), flat_road())
    beam, q, q_rate, q_acc = replay_bridge(res)
    phi = beam.shapes(res.scenario.bridge.sensor)[0]
    for col, replay in (("w_mid", q @ phi), ("v_mid", q_rate @ phi), ("a_mid", q_acc @ phi)):
        scale = np.max(np.abs(replay))
        assert scale > 0.0
        assert np.max(np.abs(res[col] - replay)) < 1e-6 * scale, col


# -- energy balance ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "model,n,patch", [("NSST", 1, "linear"), ("NMST", 5, "linear"), ("NMST", 5, "exact")]
)
def test_energy_balance_of_the_conservative_crossing(model, n, patch):
    """No damping anywhere, flat road, static start: energy changes only by the contact's work.

    The tire springs' energy ``sum 0.5 (k_t/n) delta_i^2`` with ``delta_i = h_i - u_t`` and
    ``h_i = p_i(x_c(t)) . q`` depends on time explicitly through the moving contact. With
    ``Fz_i = (k_t/n) delta_i`` on the wheel and ``Q = -sum Fz_i p_i`` on the modes
    (MODEL.md section 2), the power of all internal and gravity forces cancels against the
    rates of their energies, except the explicit one:
    ``dE/dt = sum_i Fz_i (dp_i/dt) . q = sum_i Fz_i v w'(x_c + xi_i)`` (exact patch;
    ``v (w' + xi_i w'')`` at ``x_c`` for the linear one). Positive work on a rising slope:
    ``E(t) - E(0) = int_0^t Fz v w' dt``.

    Newmark's average acceleration turns ``M (v_1 - v_0)`` times ``(v_1 + v_0)/2`` into the
    displacement increment times the mean force, so its discrete energy changes by exactly
    ``0.5 sum_i [Fz_i(t1) dp_i . q(t0) + Fz_i(t0) dp_i . q(t1)]`` per step (``dp_i`` the change
    of ``p_i`` over the step): that rule must hold to round-off, and the trapezoidal
    integral of ``Fz v w'`` within 0.1 % of the peak bridge strain energy.
    """
    sc = scenario(model, n, patch=patch, conservative=True)
    res = solve_monolithic(sc, flat_road())
    beam, q, q_rate, _ = replay_bridge(res, patch)
    phi_mid = beam.shapes(sc.bridge.sensor)[0]
    np.testing.assert_allclose(q @ phi_mid, res["w_mid"], rtol=0, atol=1e-12)

    veh, v, xi = sc.vehicle, sc.vehicle.speed, res.spring_offsets
    x = res["x"]
    X = x[:, None] + xi[None, :]
    on = (X >= 0.0) & (X <= sc.bridge.length)
    if patch == "linear":
        phi, dphi, ddphi = beam.shapes(x)  # (steps, modes)
        p = phi[:, None, :] + xi[None, :, None] * dphi[:, None, :]
        p_rate = v * (dphi[:, None, :] + xi[None, :, None] * ddphi[:, None, :])
    else:
        phi, dphi, _ = beam.shapes(X)  # (steps, springs, modes)
        p, p_rate = phi, v * dphi
    p = p * on[:, :, None]
    p_rate = p_rate * on[:, :, None]
    h = np.einsum("nim,nm->ni", p, q)
    delta = h - res["u_t"][:, None]
    assert np.all(delta > 0.0)  # no contact loss
    Fz_i = res.spring_forces
    np.testing.assert_allclose(Fz_i, sc.tire.k_t / n * delta, rtol=1e-9)

    strain = 0.5 * np.sum(beam.modal_stiffness * q**2, axis=1)
    energy = (
        0.5 * veh.m_v * res["v_v"] ** 2
        + 0.5 * veh.m_t * res["v_t"] ** 2
        + 0.5 * veh.k_s * (res["u_v"] - res["u_t"]) ** 2
        + 0.5 * (sc.tire.k_t / n) * np.sum(delta**2, axis=1)
        + veh.g * (veh.m_v * res["u_v"] + veh.m_t * res["u_t"])
        + 0.5 * np.sum(beam.modal_mass * q_rate**2, axis=1)
        + strain
    )
    change = energy - energy[0]
    peak = strain.max()

    dp = p[1:] - p[:-1]
    per_step = 0.5 * (np.einsum("ni,nim,nm->n", Fz_i[1:], dp, q[:-1])
                      + np.einsum("ni,nim,nm->n", Fz_i[:-1], dp, q[1:]))
    discrete = np.concatenate([[0.0], np.cumsum(per_step)])
    assert np.max(np.abs(change - discrete)) < 1e-9 * peak

    power = np.einsum("ni,nim,nm->n", Fz_i, p_rate, q)
    work = np.concatenate([[0.0], np.cumsum(0.5 * sc.simulation.dt * (power[1:] + power[:-1]))])
    assert np.max(np.abs(work)) > 0.1 * peak  # the moving contact's work is not negligible
    assert np.max(np.abs(change - work)) < 1e-3 * peak


# -- the interface patch -------------------------------------------------------------------
def test_exact_patch_is_the_linear_patch_for_nsst():
    road = harmonic_road()
    lin = solve_monolithic(scenario(stop_time=0.3), road)
    exact = solve_monolithic(scenario(stop_time=0.3, patch="exact"), road)
    # The same equations, assembled two ways (the linear patch by its rank-2 form): the
    # same discrete quantities, and the solutions apart by no more than Newton's
    # tolerance on the displacements, times what turns a displacement into each other
    # column (Newmark's c0 and a0, the tire's k_t).
    dt = lin.scenario.simulation.dt
    tol = monolithic.NEWTON_TOL
    bounds = {"u_v": tol, "u_t": tol, "w_mid": tol, "w_contact": tol,
              "v_v": 2 / dt * tol, "v_t": 2 / dt * tol, "v_mid": 2 / dt * tol,
              "a_v": 4 / dt**2 * tol, "a_t": 4 / dt**2 * tol, "a_mid": 4 / dt**2 * tol,
              "Fz": lin.scenario.tire.k_t * tol, "Fz_bridge": lin.scenario.tire.k_t * tol}
    for name, col in lin.columns.items():
        if name in bounds:
            np.testing.assert_allclose(exact[name], col, rtol=0, atol=bounds[name],
                                       err_msg=name)
        else:  # t, x, Fx, My, the stiffness, the springs in contact, Newton's iterations
            np.testing.assert_array_equal(exact[name], col, err_msg=name)


def test_linear_patch_close_to_exact_patch():
    """NMST, 25 springs over 0.25 m, crossing the whole bridge at 20 m/s.

    The patch ``w + xi w'`` misses ``xi^2/2 w''`` under each spring; with
    ``|w''| <= sum (k pi/L)^2 |q_k|`` and ``|xi| <= Lc/2`` that is at most
    ``(Lc/2)^2/2 (pi/L)^2`` = 1.2e-4 of the deflection if mode 1 dominates (it does):
    the runs must agree within 1e-3 of the peak midspan deflection and wheel displacement.
    """
    road = flat_road()
    lin = solve_monolithic(scenario("NMST", 25), road)
    exact = solve_monolithic(scenario("NMST", 25, patch="exact"), road)
    for col in ("w_mid", "u_t", "u_v"):
        diff = np.max(np.abs(lin[col] - exact[col]))
        assert 0.0 < diff < 1e-3 * np.max(np.abs(exact[col])), col
    assert np.max(np.abs(lin["Fz"] - exact["Fz"])) < 1e-3 * np.max(exact["Fz"])


# -- initial states and errors ---------------------------------------------------------------
@pytest.mark.parametrize("model,n", [("NSST", 1), ("NMST", 25), ("RNMST", 250)])
def test_unloaded_start_is_the_drop_transient(model, n):
    sc = scenario(model, n, stop_time=0.05, initial_state="unloaded")
    res = solve_monolithic(sc, flat_road())
    g = sc.vehicle.g
    assert res["a_v"][0] == pytest.approx(-g, rel=1e-15)
    assert res["a_t"][0] == pytest.approx(-g, rel=1e-15)
    assert res["Fz"][0] == 0.0 and res["a_mid"][0] == 0.0
    assert res["u_t"][1] < 0.0 and np.max(res["Fz"]) > 0.0  # falls, then lands


@pytest.mark.parametrize("model,n", [("NSST", 1), ("RNMST", 250)])
def test_static_start_carries_the_weight(model, n):
    sc = scenario(model, n, stop_time=0.01, c_s=5.24e5)
    res = solve_monolithic(sc, flat_road())
    weight = (sc.vehicle.m_v + sc.vehicle.m_t) * sc.vehicle.g
    assert res["Fz"][0] == pytest.approx(weight, abs=1e-3)  # Newton: 1e-13 m at ~1e9 N/m
    assert abs(res["a_v"][0]) < 1e-6 and abs(res["a_t"][0]) < 1e-6


def test_convergence_error_names_the_time(monkeypatch):
    monkeypatch.setattr(monolithic, "NEWTON_MAX_ITER", 1)
    sc = scenario("RNMST", 250, stop_time=0.01)
    with pytest.raises(ConvergenceError) as info:
        solve_monolithic(sc, harmonic_road())
    assert info.value.time == pytest.approx(sc.simulation.dt)
    assert "t = 0.001 s" in str(info.value)


# -- the linear patch as data (solvers/patch.py) -------------------------------------------
@pytest.mark.parametrize("x_start", [-0.2, 24.95])  # entering and leaving the span
def test_point_track_is_the_footprint_step_by_step(x_start):
    """The per-step data computed a block ahead are the footprint's and the beam's of
    that one step, exactly: centre, roughness and its rate, the springs on the span and
    the shapes, across a block boundary and while the footprint straddles a support."""
    from cbv_cosim.solvers.patch import BLOCK_STEPS, PointTrack

    s = scenario(model="RNMST", n=25, speed=5.0, x_start=x_start, stop_time=0.2)
    stepper = monolithic.MonolithicStepper(s, harmonic_road())
    point = stepper.points[0]
    track = PointTrack(point, stepper.beam, s.simulation.dt)
    straddling = 0
    for i in (*range(1, 60), BLOCK_STEPS - 1, BLOCK_STEPS, BLOCK_STEPS + 1, 3 * BLOCK_STEPS):
        t = i * s.simulation.dt
        d = track.at(i)
        x_c = point.x_c(t)
        assert d.x_c == x_c
        r, r_rate = point.footprint.roughness(x_c, point.velocity)
        on = point.footprint.on_bridge(x_c)
        road = point.contact.patch_road(r, r_rate)
        np.testing.assert_array_equal(d.road.touch, road.touch)
        np.testing.assert_array_equal(d.road.g, road.g)
        if isinstance(d.on, np.ndarray):
            mask = d.on
        else:
            mask = np.full(on.size, d.on)
        np.testing.assert_array_equal(mask, on.astype(float))
        straddling += isinstance(d.on, np.ndarray)
        np.testing.assert_array_equal(d.B, np.array(stepper.beam.shapes(x_c)))
        np.testing.assert_array_equal(d.X[1:], np.vstack((mask, mask * point.contact.xi,
                                                          mask * point.contact.xi ** 2)))
    assert straddling > 10
