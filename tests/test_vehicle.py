"""The quarter car on its footprint, stepped on its own (MODEL.md sections 3, 4, 7)."""

from __future__ import annotations

import numpy as np
import pytest

from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.vehicle_tire import wheel as wheel_module
from cbv_cosim.vehicle_tire.contact import make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.road import RoadProfile
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleTire

K_T = 1.08e9
C_T = 2.9e3
CAR = QuarterCar()  # Table II
ALL_MODELS = [("NSST", 1), ("NMST", 25), ("RNMST", 25)]


def harmonic_road(amplitude, wavelength, x0, x1, dx=1e-3):
    x = np.arange(x0, x1 + dx, dx)
    return RoadProfile(x, amplitude * np.sin(2 * np.pi * x / wavelength))


def flat_road(x0=-5.0, x1=50.0):
    return RoadProfile(np.array([x0, x1]), np.zeros(2))


def make_vehicle(model, n, road, speed=20.0, x_start=0.0, exponent=1.0, Lc=0.25,
                 bridge_length=25.0, c_t=C_T):
    k_t = K_T if exponent == 1.0 else K_T / np.sqrt(1e-3)  # Hertz: same force at 1 mm
    contact = make_contact(model, k_t, c_t, n, Lc, exponent, 0.2)
    return VehicleTire(CAR, Footprint(contact, road, bridge_length), speed, x_start)


def frequency_response(frequency_hz, amplitude):
    """Complex amplitudes ``[U_v, U_t]`` of the linear quarter car on a road ``a sin(Omega t)``.

    About the static state, ``M u'' + C u' + K u = [0, k_t r + c_t r']`` with the tire
    spring and damper in ``K`` and ``C`` (base excitation through ``k_t`` and ``c_t`` on
    the wheel); with ``r = Im(a e^{i Omega t})``, ``u = Im(U e^{i Omega t})`` and
    ``(K - Omega^2 M + i Omega C) U = [0, (k_t + i Omega c_t) a]``.
    """
    W = 2 * np.pi * frequency_hz
    K = CAR.stiffness + np.diag([0.0, K_T])
    C = CAR.damping + np.diag([0.0, C_T])
    Z = K - W**2 * CAR.mass + 1j * W * C
    return np.linalg.solve(Z, np.array([0.0, (K_T + 1j * W * C_T) * amplitude]))


def fitted_amplitude(t, y, frequency_hz):
    """Least squares of ``c + A cos + B sin`` at the known frequency: ``B + i A``.

    ``Im(U e^{i Omega t}) = Im(U) cos + Re(U) sin``, so the fit returns ``U``.
    """
    W = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.ones_like(t), np.cos(W * t), np.sin(W * t)])
    (_, A, B), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return B + 1j * A


def run_on_rigid_road(vehicle, dt, n_steps):
    vehicle.initialize("static")
    out = np.zeros((n_steps + 1, 3))
    out[0] = vehicle.t, vehicle.u[0], vehicle.u[1]
    rigid = BridgeKinematics()
    fz_min = np.inf
    n_active_min = vehicle.contact.n
    for i in range(1, n_steps + 1):
        res = vehicle.step(dt, rigid)
        assert res.Fz_bridge == 0.0  # never on the bridge
        fz_min = min(fz_min, res.Fz)
        n_active_min = min(n_active_min, res.n_active)
        out[i] = vehicle.t, vehicle.u[0], vehicle.u[1]
    return out, fz_min, n_active_min


@pytest.mark.parametrize(
    "model,n,Lc,wavelength,speed",
    [
        ("NSST", 1, 0.0, 5.0, 20.0),  # 4 Hz, between the body (7 Hz) and wheel (50 Hz) modes
        # Five springs over 1 m on a 2 m wave: |(1/5) sum cos(2 pi xi_i / lambda)| = 0.647.
        ("NMST", 5, 1.0, 2.0, 10.0),
    ],
)
def test_harmonic_road_frequency_response(model, n, Lc, wavelength, speed):
    amplitude = 1e-4  # against a static tire compression of 5.4e-4 m: no separation
    x_start = 10 * wavelength  # r(x_start) = 0, far from the bridge, which ends at 1 m
    f = speed / wavelength
    dt, n_periods_fit = 1e-3, 12
    t_settle = 2.0  # slowest mode decays as exp(-5.4 t): 2e-5 of the transient is left
    stop = t_settle + n_periods_fit / f
    n_steps = int(round(stop / dt))
    road = harmonic_road(amplitude, wavelength, x_start - 1.0, x_start + speed * stop + 1.0)
    veh = make_vehicle(model, n, road, speed, x_start, Lc=Lc, bridge_length=1.0)
    out, fz_min, n_active_min = run_on_rigid_road(veh, dt, n_steps)
    assert fz_min > 0.0 and n_active_min == n  # linear throughout
    keep = out[:, 0] >= stop - n_periods_fit / f - 1e-9  # whole periods after the transient
    t = out[keep, 0]

    factor = np.mean(np.cos(2 * np.pi * veh.contact.xi / wavelength))
    if model == "NMST":
        assert 0.5 < abs(factor) < 0.8
    else:
        assert factor == 1.0
    expected = frequency_response(f, amplitude * factor)
    for j, name in ((1, "u_v"), (2, "u_t")):
        U = fitted_amplitude(t, out[keep, j], f)
        assert abs(abs(U) - abs(expected[j - 1])) / abs(expected[j - 1]) < 0.01, name
        # The phase as well: the complex amplitude agrees within the same 1 %.
        assert abs(U - expected[j - 1]) / abs(expected[j - 1]) < 0.01, name


@pytest.mark.parametrize("exponent", [1.0, 1.5])
@pytest.mark.parametrize("model,n", ALL_MODELS)
def test_static_state_carries_the_weight(model, n, exponent):
    """The static solve balances the springs against the weight on an uneven road.

    The tire dampers are off here: a vehicle moving over a slope sees ``c_t v r'`` at
    ``t = 0``, which the static state (springs only, MODEL.md section 7) leaves out.
    """
    road = harmonic_road(2e-3, 0.7, -2.0, 2.0)  # uneven under the footprint
    veh = make_vehicle(model, n, road, exponent=exponent, bridge_length=1.0, x_start=0.3,
                       c_t=0.0)
    veh.initialize("static")
    # Newton stops at 1e-13 m on u_t: with k_t ~ 1e9 N/m that leaves ~1e-4 N.
    assert veh.outputs.Fz == pytest.approx(CAR.weight, abs=1e-3)
    assert CAR.k_s * (veh.u[0] - veh.u[1]) == pytest.approx(-CAR.m_v * CAR.g, rel=1e-12)
    np.testing.assert_allclose(veh.a, 0.0, atol=1e-3 / CAR.m_t)
    # The RNMST and Hertz solve is nonlinear: more than one spring carries the load.
    if model != "NSST":
        assert veh.outputs.n_active > 1


@pytest.mark.parametrize("model,n", ALL_MODELS)
def test_unloaded_state_drops(model, n):
    veh = make_vehicle(model, n, flat_road())
    veh.initialize("unloaded")
    np.testing.assert_array_equal(veh.u, 0.0)
    assert veh.outputs.Fz == 0.0
    # Paper (23): everything zero at t = 0 with gravity on, so both masses fall at g.
    np.testing.assert_allclose(veh.a, [-CAR.g, -CAR.g], rtol=1e-15)
    for _ in range(20):
        veh.step(1e-3, BridgeKinematics())
    assert veh.u[1] < 0.0 and veh.outputs.Fz > 0.0


def test_moment_and_load_of_the_springs_on_the_bridge():
    """``My = sum Fz_i xi_i`` and ``Fz_bridge = sum Fz_i`` over the springs on the bridge."""
    # The RNMST patch is ~3 cm long under the weight: centred 5 mm before the left support,
    # part of it is on the bridge.
    veh = make_vehicle("RNMST", 25, flat_road(), x_start=-0.005)
    bridge = BridgeKinematics(w=-1e-3, slope=-2e-3, w_rate=0.0, slope_rate=0.0)
    veh.initialize("static", bridge)
    out = veh.outputs
    on = veh.footprint.on_bridge(veh.x_c)
    assert 0 < on.sum() < veh.contact.n
    Fz_i = out.spring_forces * veh.contact.cos_theta
    assert out.Fz == pytest.approx(Fz_i.sum(), rel=1e-12)
    assert out.Fz_bridge == pytest.approx(Fz_i[on].sum(), rel=1e-12)
    assert out.My == pytest.approx(Fz_i[on] @ veh.contact.xi[on], rel=1e-12)
    assert 0.0 < out.Fz_bridge < out.Fz
    # Entirely on the bridge, every spring counts.
    veh = make_vehicle("RNMST", 25, flat_road(), x_start=3.0)
    veh.initialize("static", bridge)
    Fz_i = veh.outputs.spring_forces * veh.contact.cos_theta
    assert veh.outputs.Fz_bridge == pytest.approx(veh.outputs.Fz, rel=1e-12)
    assert veh.outputs.My == pytest.approx(Fz_i @ veh.contact.xi, rel=1e-12)


def test_convergence_error_names_the_time(monkeypatch):
    monkeypatch.setattr(wheel_module, "NEWTON_MAX_ITER", 1)
    veh = make_vehicle("RNMST", 25, harmonic_road(1e-3, 3.0, -2.0, 5.0))
    veh.initialize("static")
    dt = 1e-3
    with pytest.raises(ConvergenceError) as info:
        veh.step(dt, BridgeKinematics())
    assert info.value.time == pytest.approx(dt)
    assert "t = 0.001 s" in str(info.value)


@pytest.mark.parametrize("dt", [1e-3, 1e-6])
def test_linear_nsst_step_is_the_linear_newmark_step(dt):
    """On a rigid road the linear NSST car is a linear 2-DOF system: each step must be the
    Newmark step of ``M u'' + C u' + K u = F_g + [0, k_t r + c_t r']`` (tire in ``K``, ``C``),
    also when the step's whole increment is below the Newton tolerance (tiny ``dt``)."""
    speed, x_start = 20.0, 0.3
    road = harmonic_road(1e-3, 5.0, -1.0, 2.0)
    veh = make_vehicle("NSST", 1, road, speed, x_start, bridge_length=0.1)
    veh.initialize("static")  # not at rest on the slope: the tire damper sees v r'
    M, Fg = CAR.mass, CAR.gravity
    K = CAR.stiffness + np.diag([0.0, K_T])
    C = CAR.damping + np.diag([0.0, C_T])
    nm = Newmark(dt)
    u, v, a = veh.u.copy(), veh.v.copy(), veh.a.copy()
    A = nm.a0 * M + nm.c0 * C + K
    for i in range(1, 51):
        r, slope = road.sample(np.array([x_start + speed * i * dt]))
        F = Fg + np.array([0.0, K_T * r[0] + C_T * speed * slope[0]])
        hv, ha = nm.history(u, v, a)
        u_new = np.linalg.solve(A, F - M @ ha - C @ hv)
        v, a = nm.rates(u_new, u, v, a)
        u = u_new
        veh.step(dt, BridgeKinematics())
    assert np.max(np.abs(a)) > 1e-3  # it moves
    np.testing.assert_allclose(veh.u, u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(veh.a, a, rtol=1e-6, atol=1e-9)
