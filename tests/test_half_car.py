"""The half car's physics on its own, without FMI (MODEL.md section 14): closed forms
only, each checked against an exact statement of the model, nothing fitted.

- with ``I_b = m_b a_1 a_2`` it is two independent quarter cars;
- the static start carries the axle loads, with zero accelerations;
- undamped on a rigid flat road it rings at the eigenfrequencies of ``M``, ``K``;
- damped, Newmark's discrete energy identity holds step by step;
- on a rough road each axle starts at the quarter car's static wheel.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cbv_cosim.half_car.half_car import HalfCar
from cbv_cosim.half_car.vehicle import HalfCarTire
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import HalfCarConfig, Scenario, VehicleSpec
from cbv_cosim.vehicle_tire.contact import make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleTire
from cbv_cosim.vehicle_tire.wheel import NEWTON_TOL, WheelSolver

K_T, C_T = 1.08e9, 2.9e3  # the paper's tire (MODEL.md section 10)
L_BRIDGE = 25.0

# Unequal axles: nothing cancels by symmetry.
UNEQUAL = dict(m_b=4.8e4, a_1=1.6, a_2=2.4, k_s1=4.57e7, c_s1=2.62e5, m_t1=5.0e3,
               k_s2=5.5e7, c_s2=3.1e5, m_t2=7.0e3)


def tire(model: str, c_t: float = C_T, n: int = 50):
    if model == "NSST":
        return make_contact("NSST", K_T, c_t, 1, 0.0)
    return make_contact(model, K_T, c_t, n, 0.25, 1.0, 0.2)


def half_car_tire(car: HalfCar, model: str = "NSST", road=None, x_start: float = 0.0,
                  c_t: float = C_T, n: int = 50) -> HalfCarTire:
    footprints = tuple(Footprint(tire(model, c_t, n), road, L_BRIDGE) for _ in range(2))
    return HalfCarTire(car, footprints, 5.0, x_start)


def quarter_cars(car: HalfCar, model: str, road, x_start: float, n: int = 50):
    """The two quarter cars the half car falls apart into when ``I_b = m_b a_1 a_2``:
    sprung masses ``m_b a_2/l`` (front) and ``m_b a_1/l`` (rear), the rear ``l`` behind."""
    front, rear = car.shares
    cars = (QuarterCar(m_v=front, m_t=car.m_t1, k_s=car.k_s1, c_s=car.c_s1, g=car.g),
            QuarterCar(m_v=rear, m_t=car.m_t2, k_s=car.k_s2, c_s=car.c_s2, g=car.g))
    starts = (x_start, x_start - car.wheelbase)
    return tuple(VehicleTire(qc, Footprint(tire(model, n=n), road, L_BRIDGE), 5.0, x0)
                 for qc, x0 in zip(cars, starts, strict=True))


def bridge_motion(t: float, i: int) -> BridgeKinematics:
    """A bridge that sags and sways under contact ``i`` (smooth, nothing special)."""
    s, c = np.sin(3.0 * t + i), np.cos(3.0 * t + i)
    return BridgeKinematics(w=-2e-3 * s, slope=2e-4 * c, w_rate=-6e-3 * c, slope_rate=-6e-4 * s)


def rough_road(x_front: float, a_1: float, a_2: float, stop_time: float):
    """ISO 8608 class A road covering both axles' paths (the scenario's own road)."""
    s = Scenario()
    vehicle = replace(s.vehicle, x_start=x_front)
    spec = VehicleSpec(vehicle=vehicle, tire=s.tire,
                       half_car=HalfCarConfig(a_1=a_1, a_2=a_2))
    s = replace(s, simulation=replace(s.simulation, stop_time=stop_time), vehicles=(spec,))
    return road_for_scenario(s)


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# -- decoupling ------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["RNMST", "NSST"])
def test_decoupled_half_car_is_two_quarter_cars(model):
    car = HalfCar(**UNEQUAL, I_b=UNEQUAL["m_b"] * UNEQUAL["a_1"] * UNEQUAL["a_2"])
    x_start, dt, n_steps = -2.0, 1e-3, 3000
    road = rough_road(x_start, car.a_1, car.a_2, n_steps * dt)
    hc = half_car_tire(car, model, road, x_start)
    qcs = quarter_cars(car, model, road, x_start)
    bridge0 = tuple(bridge_motion(0.0, i) for i in range(2))
    hc.initialize("static", bridge0)
    for qc, b in zip(qcs, bridge0, strict=True):
        qc.initialize("static", b)
    rows_hc, rows_qc = [], []

    def record():
        u, v = hc.u, hc.v
        z = (u[0] + car.a_1 * u[1], u[0] - car.a_2 * u[1])
        zr = (v[0] + car.a_1 * v[1], v[0] - car.a_2 * v[1])
        rows_hc.append([z[0], z[1], zr[0], zr[1], u[2], u[3], v[2], v[3],
                        hc.outputs[0].Fz, hc.outputs[1].Fz,
                        hc.outputs[0].Fz_bridge, hc.outputs[1].Fz_bridge])
        a, b = qcs
        rows_qc.append([a.u[0], b.u[0], a.v[0], b.v[0], a.u[1], b.u[1], a.v[1], b.v[1],
                        a.outputs.Fz, b.outputs.Fz, a.outputs.Fz_bridge, b.outputs.Fz_bridge])

    record()
    for k in range(1, n_steps + 1):
        bridge = tuple(bridge_motion(k * dt, i) for i in range(2))
        hc.step(dt, bridge)
        for qc, b in zip(qcs, bridge, strict=True):
            qc.step(dt, b)
        record()
    rows_hc, rows_qc = np.array(rows_hc), np.array(rows_qc)
    # Each column to 1e-10 of its own largest magnitude (measured: ~1e-13).
    errors = [rel(rows_hc[:, j], rows_qc[:, j]) for j in range(rows_qc.shape[1])]
    assert max(errors) < 1e-10, errors
    # The road did move things: the check is not of a resting car.
    assert np.ptp(rows_qc[:, 8]) > 0.05 * car.axle_loads[0]
    assert np.ptp(rows_qc[:, 11]) > 0.5 * car.axle_loads[1]  # the rear reaches the bridge


# -- static start ----------------------------------------------------------------------
def load_tolerance(model: str, load: float) -> float:
    """Relative tolerance of a static tire load: 1e-12, but for NSST and NMST the
    displacement tolerance of the static solve, ``k_t NEWTON_TOL / W`` (~4e-10): their
    force is linear in ``u_t`` while every spring touches, Newton lands on the root,
    and :meth:`WheelSolver.static` leaves it by bisection (see
    ``test_static_nsst_load_is_exact``)."""
    return 1e-12 if model == "RNMST" else K_T * NEWTON_TOL / load


STATIC_CASES = [{}, UNEQUAL, dict(UNEQUAL, I_b=2.9e5, g=9.80665)]
STATIC_IDS = ["default", "unequal", "unequal-other-I_b"]


@pytest.mark.parametrize("params", STATIC_CASES, ids=STATIC_IDS)
@pytest.mark.parametrize("model", ["NSST", "RNMST"])
def test_static_start_carries_the_axle_loads(params, model):
    car = HalfCar(**params)
    hc = half_car_tire(car, model, None)
    hc.initialize("static")
    l = car.a_1 + car.a_2
    W = ((car.m_b * car.a_2 / l + car.m_t1) * car.g, (car.m_b * car.a_1 / l + car.m_t2) * car.g)
    for i in range(2):
        assert hc.outputs[i].Fz == pytest.approx(W[i], rel=load_tolerance(model, W[i]))
    assert car.axle_loads == pytest.approx(W, rel=1e-15)
    # Accelerations zero to rounding: the force balance of each row, to the load's
    # tolerance, over the forces' scale (the axle loads).
    force = np.abs(hc.a) * np.array([car.m_b, car.I_b / l, car.m_t1, car.m_t2])
    assert np.all(force < load_tolerance(model, max(W)) * max(W)), hc.a
    # Every suspension carries its share of the body: z_i - u_ti = -share_i g / k_si.
    u = hc.u
    z = (u[0] + car.a_1 * u[1], u[0] - car.a_2 * u[1])
    shares = car.shares
    assert z[0] - u[2] == pytest.approx(-shares[0] * car.g / car.k_s1, rel=1e-12)
    assert z[1] - u[3] == pytest.approx(-shares[1] * car.g / car.k_s2, rel=1e-12)
    # And it stays at rest.
    start = hc.u.copy()
    for _ in range(200):
        hc.step(1e-3, (BridgeKinematics(), BridgeKinematics()))
    slack = 0.0 if model == "RNMST" else 10 * NEWTON_TOL  # the static solve's tolerance
    np.testing.assert_allclose(hc.u, start, rtol=0,
                               atol=1e-11 * np.max(np.abs(start)) + slack)


@pytest.mark.parametrize("params", STATIC_CASES, ids=STATIC_IDS)
def test_static_nsst_load_is_exact(params):
    car = HalfCar(**params)
    hc = half_car_tire(car, "NSST", None)
    hc.initialize("static")
    for i in range(2):
        assert hc.outputs[i].Fz == pytest.approx(car.axle_loads[i], rel=1e-12)


def test_static_start_on_a_rough_road_is_the_quarter_car_static_wheel_per_axle():
    car = HalfCar(**UNEQUAL, I_b=2.9e5)
    x_start = 3.3
    road = rough_road(x_start, car.a_1, car.a_2, 1.0)
    for model in ("RNMST", "NMST", "NSST"):
        hc = half_car_tire(car, model, road, x_start)
        bridge = tuple(bridge_motion(0.0, i) for i in range(2))
        hc.initialize("static", bridge)
        shares = car.shares
        qcs = (QuarterCar(m_v=shares[0], m_t=car.m_t1, k_s=car.k_s1, c_s=car.c_s1),
               QuarterCar(m_v=shares[1], m_t=car.m_t2, k_s=car.k_s2, c_s=car.c_s2))
        z = (hc.u[0] + car.a_1 * hc.u[1], hc.u[0] - car.a_2 * hc.u[1])
        for i, (qc, x0) in enumerate(zip(qcs, (x_start, x_start - car.wheelbase),
                                         strict=True)):
            vt = VehicleTire(qc, Footprint(tire(model), road, L_BRIDGE), 5.0, x0)
            vt.initialize("static", bridge[i])
            # The same wheel on the same road under the same load; the body point where
            # the quarter car's body would be.
            assert hc.u[2 + i] == pytest.approx(vt.u[1], rel=1e-13, abs=1e-15), (model, i)
            assert z[i] == pytest.approx(vt.u[0], rel=1e-13, abs=1e-15), (model, i)
            # The springs carry the axle load (the tire dampers, seeing V r', are
            # left out of the static balance: MODEL.md, "Choices beyond the model").
            h, _, _ = vt.footprint.heights(x0, 5.0, bridge[i])
            springs = vt.contact.evaluate(hc.u[2 + i], 0.0, h, np.zeros_like(h)).Fz
            W = car.axle_loads[i]
            assert springs == pytest.approx(W, rel=load_tolerance(model, W)), (model, i)
            assert hc.u[2 + i] == WheelSolver(vt.contact).static(h, W)
        assert hc.u[2] != hc.u[3]  # the road differs under the two axles


# -- free vibration --------------------------------------------------------------------
def spectrum(signal: np.ndarray, pad: int) -> np.ndarray:
    """|FFT| of ``signal`` under a 4-term Blackman-Harris window (side lobes below
    -92 dB: a weak mode is not hidden by a strong one's leakage), zero-padded ``pad``
    times, normalized to its largest value."""
    x = signal - signal.mean()
    n = x.size
    w = 2.0 * np.pi * np.arange(n) / (n - 1)
    window = 0.35875 - 0.48829 * np.cos(w) + 0.14128 * np.cos(2 * w) - 0.01168 * np.cos(3 * w)
    s = np.abs(np.fft.rfft(x * window, pad * n))
    return s / s.max()


def spectral_peaks(spectrum: np.ndarray, df: float, n_peaks: int) -> np.ndarray:
    """The ``n_peaks`` largest local maxima of ``spectrum`` (bins ``df`` apart), each
    refined by a parabola through the log magnitudes of its three bins (Hz)."""
    log = np.log(spectrum + 1e-300)
    inner = np.flatnonzero((log[1:-1] > log[:-2]) & (log[1:-1] >= log[2:])) + 1
    best = inner[np.argsort(spectrum[inner])[::-1][:n_peaks]]
    a, b, c = log[best - 1], log[best], log[best + 1]
    offset = 0.5 * (a - c) / (a - 2.0 * b + c)
    return np.sort((best + offset) * df)


def test_free_vibration_rings_at_the_eigenfrequencies():
    """Undamped (c_s = c_t = 0), NSST on a rigid flat road: linear while in contact.

    ``dt = 2e-4``: Newmark's period elongation ``(omega dt)^2/12`` is 7.5e-4 at the
    highest mode (75.5 Hz) and below 1e-5 at the body modes, well under the 0.2 %
    checked; the discrete frequencies ``(2/dt) atan(omega dt/2)`` are checked tighter.
    """
    car = HalfCar(**dict(UNEQUAL, c_s1=0.0, c_s2=0.0), I_b=2.9e5)
    dt, duration = 2e-4, 16.0
    hc = half_car_tire(car, "NSST", None, c_t=0.0)
    hc.initialize("static")
    static_deflection = min(-hc.u[2], -hc.u[3])  # of the tires, from u_t = 0
    # Perturb every coordinate, by less than the tire's static deflection.
    offset = np.array([8e-4, -3e-4, 3e-5, -3e-5])
    assert np.max(np.abs(offset[2:])) < 0.3 * static_deflection
    state = hc.get_state()
    state["u"] = hc.u + offset
    state["outputs"] = None  # re-evaluated from u
    hc.set_state(state)
    hc.a = hc._accelerations((hc.outputs[0].Fz, hc.outputs[1].Fz))
    n_steps = int(round(duration / dt))
    history = np.empty((n_steps, 4))
    zero = (BridgeKinematics(), BridgeKinematics())
    least_load = np.inf
    for k in range(n_steps):
        out = hc.step(dt, zero)
        history[k] = hc.u
        least_load = min(least_load, out[0].Fz, out[1].Fz)
    assert least_load > 0.1 * min(car.axle_loads)  # never separates: linear throughout
    # The spectra of u_b, theta, u_t1, u_t2, each normalized, summed: every mode
    # peaks in the coordinates it moves, at its frequency; the four strongest peaks.
    pad = 16
    total = sum(spectrum(history[:, j], pad) for j in range(4))
    found = spectral_peaks(total, 1.0 / (pad * n_steps * dt), 4)
    expected = car.natural_frequencies(K_T, K_T)
    errors = np.abs(found / expected - 1.0)
    assert np.all(errors < 2e-3), (found, expected, errors)
    omega = 2.0 * np.pi * expected
    discrete = 2.0 / dt * np.arctan(0.5 * omega * dt) / (2.0 * np.pi)
    assert np.all(np.abs(found / discrete - 1.0) < 1e-6), (found, discrete)


# -- energy ----------------------------------------------------------------------------
def test_newmark_discrete_energy_identity_with_damping():
    """For ``M u'' + C u' + K u = F`` (constant ``F``) the trapezoidal rule of average
    acceleration gives exactly ``E_{n+1} - E_n = -dt vbar . C vbar``, ``vbar`` the
    mean velocity of the step, with ``E = v.Mv/2 + u.Ku/2 - F.u``.

    Proof: ``u_{n+1} - u_n = dt vbar`` and ``v_{n+1} - v_n = dt abar``, so
    ``dE = dt vbar.(M abar + K ubar - F) = -dt vbar . C vbar`` by the mean of the
    equations of motion at both ends. NSST on a flat rigid road, while in contact, is
    ``Fz = -k_t u_t - c_t v_t`` (zero at ``u_t = 0``): ``K`` and ``C`` take the tire on the
    wheel diagonal; the work of gravity is the ``-F.u`` term.
    """
    car = HalfCar(**UNEQUAL, I_b=2.9e5)
    c_t = 4e4  # more tire damping than the paper's, so that it matters
    dt = 1e-3
    hc = half_car_tire(car, "NSST", None, c_t=c_t)
    hc.initialize("static")
    state = hc.get_state()
    state["u"] = hc.u + np.array([3e-3, 1e-3, 5e-5, -4e-5])
    state["v"] = np.array([0.05, -0.02, 0.01, 0.012])
    state["outputs"] = None
    hc.set_state(state)
    hc.a = hc._accelerations((hc.outputs[0].Fz, hc.outputs[1].Fz))
    M = car.mass
    K = car.stiffness + np.diag([0.0, 0.0, K_T, K_T])
    C = car.damping + np.diag([0.0, 0.0, c_t, c_t])
    F = car.gravity

    def energy(u, v):
        return 0.5 * v @ M @ v + 0.5 * u @ K @ u - F @ u

    # The energy scale: what the perturbation put in above the static minimum.
    u_static = np.linalg.solve(K, F)
    scale = energy(hc.u, hc.v) - energy(u_static, np.zeros(4))
    assert scale > 0
    zero = (BridgeKinematics(), BridgeKinematics())
    worst, dissipated = 0.0, 0.0
    for _ in range(3000):
        u0, v0 = hc.u.copy(), hc.v.copy()
        out = hc.step(dt, zero)
        assert out[0].n_active == 1 and out[1].n_active == 1
        # The tire force is the linear spring-damper to ground (in contact).
        for i in range(2):
            linear = -K_T * hc.u[2 + i] - c_t * hc.v[2 + i]
            assert out[i].Fz == pytest.approx(linear, rel=1e-12)
        vbar = 0.5 * (v0 + hc.v)
        loss = dt * vbar @ C @ vbar
        residual = energy(hc.u, hc.v) - energy(u0, v0) + loss
        worst = max(worst, abs(residual) / scale)
        dissipated += loss
    assert worst < 1e-9, worst
    assert dissipated > 0.5 * scale  # the dampers did take most of it
