"""Continuous beams and modes from a file (MODEL.md section 13): closed forms, the FE
model's own Newmark response, the modes-file round trip, the FMU and the co-simulation."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fmpy import extract, simulate_fmu
from test_fmus import Instance, assert_refuses

from cbv_cosim import api
from cbv_cosim.bridge.beam import BridgeModes, ContactLoad, ModalBeam
from cbv_cosim.bridge.beams import make_beam
from cbv_cosim.bridge.continuous import (
    Deck,
    fe_beam,
    file_beam,
    read_modes_file,
    write_modes_file,
)
from cbv_cosim.common.errors import ModelError
from cbv_cosim.scenario import ScenarioError, scenario_from_dict

EI, MU = 27.5e9 * 0.12, 2400.0 * 2.0  # the paper's bridge (MODEL.md section 10)
P = 5.886e5  # the PT1 vehicle's weight, N


def moving_force_response(beam, x_sensor: float, v: float, dt: float, stop: float,
                          P: float = P, x0: float = 0.0) -> np.ndarray:
    """``w(x_sensor)`` under a constant force ``P`` crossing at ``v`` (step-end loads;
    at ``x0`` when the bridge initializes)."""
    modes = BridgeModes(beam)
    modes.initialize([ContactLoad(x0, v, P, 0.0)])
    out = [modes.sensor(x_sensor)[0]]
    for n in range(1, int(round(stop / dt)) + 1):
        modes.step(dt, [ContactLoad(v * n * dt, v, P, 0.0)])
        out.append(modes.sensor(x_sensor)[0])
    return np.array(out)


# -- FE modal analysis: closed forms -------------------------------------------------------
def test_one_span_by_fe_has_the_sine_frequencies_and_shapes():
    L = 25.0
    beam = fe_beam(Deck.uniform([L], EI, MU), 5)
    k = np.arange(1, 6)
    exact = (k * np.pi / L) ** 2 * np.sqrt(EI / MU)
    # Measured: 1.3e-9, 2.9e-10, 1.4e-9, 4.1e-9, 9.8e-9 (256 elements).
    assert np.max(np.abs(beam.omega / exact - 1.0)) < 1e-6
    x = np.linspace(0.0, L, 2001)
    phi = beam.shapes(x)[0] * np.sqrt(beam.modal_mass / (0.5 * MU * L))  # as the sines
    # Measured: at most 5.7e-8 (mode 5).
    assert np.max(np.abs(phi - np.sin(np.outer(x, k * np.pi / L)))) < 1e-5


def test_two_equal_spans_first_is_the_single_span_second_is_clamped_pinned():
    l = 25.0
    one = fe_beam(Deck.uniform([l], EI, MU), 2)
    two = fe_beam(Deck.uniform([l, l], EI, MU), 2)
    assert two.omega[0] / one.omega[0] == pytest.approx(1.0, rel=1e-4)
    # (3.9266/pi)^2 = 1.5622: the measured ratio differs from it by 1.8e-6, the
    # rounding of 3.9266 (the root of tan = tanh is 3.92660231).
    assert two.omega[1] / one.omega[0] == pytest.approx((3.9266 / np.pi) ** 2, rel=1e-4)


def test_static_load_on_two_spans_deflection_and_middle_reaction():
    """P at the middle of span 1 of two equal spans, run to rest with heavy damping, on
    a mesh of 8 elements per span with all of its 31 modes: the Hermite elements are
    exact for a point load at a node, so is the modal expansion with every mode."""
    l = 25.0
    beam = fe_beam(Deck.uniform([l, l], EI, MU), 31, zeta=0.7, elements_per_span=8)
    modes = BridgeModes(beam)
    load = [ContactLoad(0.5 * l, 0.0, P, 0.0)]
    modes.initialize(load)
    for _ in range(3000):  # 30 s, the first mode decays as exp(-0.7 * 12.8 * 30)
        modes.step(0.01, load)
    w = modes.sensor(0.5 * l)[0]
    assert -w == pytest.approx(23.0 * P * l**3 / (1536.0 * EI), rel=1e-4)
    fe = beam.fe
    u = fe.modes @ modes.q
    F = fe.load_vector(0.5 * l, P, 0.0)
    R = (fe.K @ u - F)[fe.support_dofs]  # up positive, at rest (no inertia)
    assert R[1] == pytest.approx(11.0 * P / 16.0, rel=1e-4)
    assert R.sum() == pytest.approx(P, rel=1e-9)
    # With 5 modes the deflection is 0.2 % off: the count matters for a static load.
    assert abs(modes.q @ beam.shapes(0.5 * l)[0]) > 0


def newmark_physical(fe, x_of_t, v: float, dt: float, n_steps: int, x_sensor: float
                     ) -> np.ndarray:
    """The FE model itself in nodal coordinates, Newmark average acceleration, under a
    force ``P`` at ``x_of_t(t)``, undamped; ``w(x_sensor)`` each step."""
    f = fe.free
    K, M = fe.K[np.ix_(f, f)], fe.M[np.ix_(f, f)]
    a0, a1 = 4.0 / dt**2, 4.0 / dt
    k_eff = K + a0 * M
    u = np.zeros(len(f))
    vel = np.zeros(len(f))
    acc = np.linalg.solve(M, fe.load_vector(x_of_t(0.0), P, 0.0)[f])
    full = np.zeros(2 * len(fe.nodes))
    i = np.searchsorted(fe.nodes, x_sensor, side="right") - 1
    h = fe.nodes[i + 1] - fe.nodes[i]
    s = (x_sensor - fe.nodes[i]) / h
    N = np.array([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3,
                  h * (-s**2 + s**3)])
    out = [0.0]
    for n in range(1, n_steps + 1):
        F = fe.load_vector(x_of_t(n * dt), P, 0.0)[f]
        u_new = np.linalg.solve(k_eff, F + M @ (a0 * u + a1 * vel + acc))
        acc_new = a0 * (u_new - u) - a1 * vel - acc
        vel = vel + 0.5 * dt * (acc + acc_new)
        u, acc = u_new, acc_new
        full[f] = u
        out.append(N @ full[2 * i:2 * i + 4])
    return np.array(out)


def test_moving_force_all_modes_equal_the_fe_model_in_nodal_coordinates():
    """A constant force crossing two continuous spans of 20 m at 20 m/s, undamped, on 4
    elements per span (15 modes). With every mode the modal response is the FE model's
    own Newmark response (to 1e-8 of the peak); with fewer it approaches it:

    | modes | max error / peak (measured) |
    |---|---|
    | 1 | 3.0e-1 |
    | 2 | 2.1e-2 |
    | 4 | 1.4e-2 |
    | 8 | 1.4e-3 |
    | 15 | 8.6e-13 |
    """
    l, v, dt = 20.0, 20.0, 1e-3
    deck = Deck.uniform([l, l], EI, MU)
    n_steps = int(round(2 * l / v / dt))
    reference = None
    errors = {}
    for m in (15, 8, 4, 2, 1):
        beam = fe_beam(deck, m, zeta=0.0, elements_per_span=4)
        w = moving_force_response(beam, 0.5 * l, v, dt, 2 * l / v)
        if reference is None:
            reference = newmark_physical(beam.fe, lambda t: v * t, v, dt, n_steps, 0.5 * l)
            peak = np.max(np.abs(reference))
        errors[m] = np.max(np.abs(w - reference)) / peak
    assert errors[15] < 1e-8
    assert errors[1] > errors[2] > errors[4] > errors[8] > errors[15]
    assert errors[8] < 2e-3


# -- modes from a file ----------------------------------------------------------------------
def test_modes_file_round_trip_gives_the_same_response(tmp_path):
    """The FE modes of three spans written as an FE program would export them (samples
    every 5 cm, mass-normalised, no modal mass row), read back and splined: the same
    moving-force response to 1e-6 of its peak (measured 4e-9)."""
    spans = (20.0, 30.0, 20.0)
    fe = fe_beam(Deck.uniform(spans, EI, MU), 5, zeta=0.02)
    x = np.linspace(0.0, 70.0, 1401)
    normalised = fe.shapes(x)[0] / np.sqrt(fe.modal_mass)  # Phi^T M Phi = 1
    path = tmp_path / "modes.csv"
    write_modes_file(path, x, normalised, fe.frequencies_hz)
    table = read_modes_file(path)
    spline = file_beam(table, 5, 70.0, zeta=0.02, spans=spans)
    np.testing.assert_allclose(spline.omega, fe.omega, rtol=1e-15)
    a = moving_force_response(fe, 35.0, 20.0, 1e-3, 3.5)
    b = moving_force_response(spline, 35.0, 20.0, 1e-3, 3.5)
    assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(a))
    # The same through the FMU's parameters, with a modal mass row (shapes as given).
    write_modes_file(path, x, 2.0 * normalised, fe.frequencies_hz, np.full(5, 4.0))
    beam, data = make_beam({"length": 70.0, "E": 27.5e9, "I": 0.12, "A": 2.0, "rho": 2400.0,
                            "n_modes": 5, "damping_ratio": 0.02, "spans": "20 30 20",
                            "modes_file": str(path)})
    assert set(data) >= {"modes_x", "modes_phi"}
    c = moving_force_response(beam, 35.0, 20.0, 1e-3, 3.5)
    assert np.max(np.abs(c - b)) < 1e-12 * np.max(np.abs(b))


@pytest.mark.parametrize("text, message", [
    ("x,phi_1\nfrequency_hz,2\n0,0\n1,1\n2,0\n", "3 rows of x and shapes, at least 4"),
    ("x,phi_1\nfrequency_hz,2\n0,0\n1,1\n2,nan\n3,0\n", "line 5: a value is not finite"),
    ("x,phi_1\n0,0\n1,1\n2,1\n3,0\n", "no 'frequency_hz' row"),
    ("x,phi_1\nfrequency_hz,-2\n0,0\n1,1\n2,1\n3,0\n", "line 2: every frequency_hz must be"),
    ("x,phi_1\nfrequency_hz,2\n0,0\n1,1\n1,1\n3,0\n", "line 5: x = 1 m must be greater"),
    ("x,phi_1\nfrequency_hz,2\n0,0\n1,1,3\n2,1\n3,0\n", "line 4 has 3 fields"),
    ("a,b\n", "header must be"),
])
def test_bad_modes_file_is_one_line_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / "modes.csv"
    path.write_text(text)
    with pytest.raises(ModelError, match="modes file") as info:
        read_modes_file(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_modes_file_must_span_the_deck_and_hold_the_modes(tmp_path):
    path = tmp_path / "modes.csv"
    write_modes_file(path, np.linspace(0, 20, 11), np.sin(np.linspace(0, np.pi, 11))[:, None],
                     [2.0])
    with pytest.raises(ModelError, match="the deck from 0 to 25"):
        file_beam(read_modes_file(path), 1, 25.0)
    with pytest.raises(ModelError, match="1 modes, n_modes = 2"):
        file_beam(read_modes_file(path), 2, 20.0)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"bridge": {"spans": [20.0], "modes_file": str(path), "modes": 3}})
    assert info.value.key == "bridge.modes_file"


# -- the sine path and the FE path agree -----------------------------------------------------
def test_one_span_through_the_fe_path_equals_the_exact_sines():
    p = {"length": 25.0, "E": 27.5e9, "I": 0.12, "A": 2.0, "rho": 2400.0, "n_modes": 5,
         "damping_ratio": 0.02, "spans": "25.0"}
    sine, _ = make_beam(p)
    fe, _ = make_beam({**p, "mode_shapes": "fe"})
    assert isinstance(sine, ModalBeam) and not isinstance(fe, ModalBeam)
    a = moving_force_response(sine, 12.5, 20.0, 1e-3, 1.25)
    b = moving_force_response(fe, 12.5, 20.0, 1e-3, 1.25)
    # Measured 2e-8 of the peak.
    assert np.max(np.abs(a - b)) < 1e-6 * np.max(np.abs(a))


def test_shapes_take_a_scalar_or_an_array_and_go_on_past_the_ends():
    beam = fe_beam(Deck.uniform([20.0, 30.0, 20.0], EI, MU), 5)
    x = np.array([-0.1, 0.0, 7.3, 20.0, 50.0, 70.0, 70.1])
    arrays = beam.shapes(x)
    for j, xj in enumerate(x):
        for a, s in zip(arrays, beam.shapes(float(xj)), strict=True):
            assert s.shape == (5,)
            np.testing.assert_allclose(a[j], s, rtol=1e-13, atol=1e-16)
    assert arrays[0].shape == (7, 5)
    np.testing.assert_allclose(arrays[0][[1, 3, 4, 5]], 0.0, atol=1e-12)  # the supports
    # Off the deck: the end element's cubic, first-order right at the support.
    phi, dphi, _ = beam.shapes(-0.1)
    np.testing.assert_allclose(phi, -0.1 * beam.shapes(0.0)[1], rtol=1e-3, atol=1e-12)


def test_eigen_analysis_of_three_spans_is_quick():
    deck = Deck.uniform([20.0, 30.0, 20.0], EI, MU)
    fe_beam(deck, 5)  # warm
    start = time.perf_counter()
    fe_beam(deck, 5)
    assert time.perf_counter() - start < 1.0  # the bench's target is 0.5 s


# -- varying sections and damping -------------------------------------------------------------
def test_segments_per_span_and_rayleigh_damping():
    p = {"length": 70.0, "E": 27.5e9, "I": 0.12, "A": 2.0, "rho": 2400.0, "n_modes": 4,
         "damping_ratio": 0.02, "spans": "20 30 20",
         "segments": f"20 {EI} {MU}; 50 {2 * EI} {1.2 * MU}; 70 {EI} {MU}",
         "rayleigh": "0.1 0.001"}
    beam, _ = make_beam(p)
    zeta = 0.1 / (2 * beam.omega) + 0.001 * beam.omega / 2
    np.testing.assert_allclose(beam.modal_damping, 2 * zeta * beam.omega * beam.modal_mass)
    stiffer, _ = make_beam({**p, "segments": ""})
    assert beam.omega[0] > stiffer.omega[0]  # a stiffer middle span
    ratios, _ = make_beam({**p, "rayleigh": "", "damping_ratios": "0.01 0.02 0.03 0.04"})
    np.testing.assert_allclose(ratios.modal_damping / (2 * ratios.omega * ratios.modal_mass),
                               [0.01, 0.02, 0.03, 0.04])


@pytest.mark.parametrize("bridge, key", [
    ({"spans": []}, "bridge.spans"),
    ({"spans": [20.0, 0.0]}, "bridge.spans[2]"),
    ({"spans": [20.0, 30.0], "length": 25.0}, "bridge.length"),
    ({"spans": [20.0, 30.0], "sensor_span": 3}, "bridge.sensor_span"),
    ({"spans": [20.0, 30.0], "segments": [[30.0, 1e9, 1e3]]}, "bridge.segments"),
    ({"damping_ratios": [0.02, 0.02]}, "bridge.damping_ratios"),
    ({"damping_ratios": [0.02] * 5, "rayleigh": [0.1, 0.0]}, "bridge.rayleigh"),
    ({"spans": [20.0, 30.0], "sensor_x": 60.0}, "bridge.sensor_x"),
])
def test_bad_bridge_keys_are_one_line_naming_the_key(bridge, key):
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"bridge": bridge})
    assert info.value.key == key and "\n" not in str(info.value)


def test_scenario_of_spans_has_the_deck_length_everywhere():
    s = scenario_from_dict({"bridge": {"spans": [20.0, 30.0, 20.0], "sensor_span": 2}})
    assert s.bridge.length == 70.0 and s.bridge.sensor == 35.0
    assert s.stop_time == 70.0 / s.vehicle.speed
    from cbv_cosim.system import coupled_system
    system = coupled_system(s)
    assert system.instance("vehicle").parameters["bridge_length"] == 70.0
    assert system.instance("bridge").parameters["spans"] == "20.0 30.0 20.0"


# -- the FMU and the co-simulation ----------------------------------------------------------
@pytest.fixture(scope="module")
def bridge_dir(fmu_dir, tmp_path_factory):
    return extract(str(fmu_dir / "Bridge.fmu"),
                   unzipdir=str(tmp_path_factory.mktemp("bridge") / "Bridge"))


@pytest.mark.parametrize("parameters, message", [
    ({"spans": "20 -3"}, "spans: span 2 = -3.0 m must be > 0"),
    ({"spans": "20 abc"}, "spans = '20 abc': not a list of numbers"),
    ({"spans": "20 30"}, "add up to 50 m but length = 25.0 m"),
    ({"modes_file": "/no/such/modes.csv"}, "modes file '/no/such/modes.csv': cannot be read"),
    ({"length": 50.0, "spans": "20 30", "sensor.x": 60.0}, "sensor.x = 60.0 m is not on"),
    ({"mode_shapes": "xyz"}, "mode_shapes = 'xyz' must be"),
])
def test_bad_bridge_parameter_is_an_fmu_error(bridge_dir, parameters, message):
    fmu = Instance(bridge_dir, "Bridge")
    assert_refuses(fmu, message, "exitInitializationMode", call=lambda: fmu.start(parameters))


def test_fmu_with_spans_and_a_modes_file_steps_as_the_physics(fmu_dir, tmp_path):
    spans = (20.0, 30.0, 20.0)
    fe = fe_beam(Deck.uniform(spans, EI, MU), 5, zeta=0.0)
    x = np.linspace(0.0, 70.0, 701)
    path = tmp_path / "modes.csv"
    write_modes_file(path, x, fe.shapes(x)[0], fe.frequencies_hz, fe.modal_mass)
    v, dt, stop = 20.0, 1e-3, 1.0
    t = dt * np.arange(int(round(stop / dt)) + 1)
    names = ("contact[1].x", "contact[1].v", "contact[1].Fz", "contact[1].My")
    signals = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in names])
    signals["time"], signals["contact[1].x"] = t, v * (t + dt)
    signals["contact[1].v"], signals["contact[1].Fz"] = v, P
    start = {"damping_ratio": 0.0, "length": 70.0, "spans": "20 30 20"}
    # At initialization the FMU has the input row of t = 0, the force at v dt.
    expected = moving_force_response(fe, 10.0, v, dt, stop, x0=v * dt)
    for extra, beam_tol in (({}, 1e-12), ({"modes_file": str(path)}, 1e-4)):
        result = simulate_fmu(str(fmu_dir / "Bridge.fmu"), stop_time=stop, output_interval=dt,
                              input=signals, start_values={**start, **extra},
                              output=["sensor.w"])
        peak = np.max(np.abs(expected))
        w = result["sensor.w"]
        assert np.max(np.abs(w - expected[:len(w)])) < beam_tol * peak


def test_cosimulation_on_three_spans_equals_monolithic(fmu_dir):
    scenario = {
        "bridge": {"spans": [20.0, 30.0, 20.0]},
        "vehicle": {"speed": 20.0, "x_start": 15.0},
        "tire": {"model": "RNMST", "n_springs": 25},
        "road": {"type": "iso8608", "class": "C"},
        "simulation": {"stop_time": 1.5},
    }
    mono = api.run({**scenario, "coupling": {"method": "monolithic"}})
    cosim = api.run(scenario, fmu_dir=fmu_dir)
    for name in ("w_mid", "u_v", "u_t", "Fz"):
        peak = np.max(np.abs(mono[name]))
        assert np.max(np.abs(cosim[name] - mono[name])) < 1e-8 * peak, name
