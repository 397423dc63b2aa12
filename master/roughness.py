"""Road profiles for a run: ISO 8608 harmonic superposition (PT1), filtered white
noise (PT2), a measured file, or a flat road (MODEL.md section 5).

Generators are pure functions of ``(x0, n_points, dx, parameters, seed)`` returning
heights on the uniform grid ``x_j = x0 + j dx``; ``road_for_scenario`` turns a
scenario into the :class:`RoadProfile` the vehicle FMU and the monolithic solver read.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import fft, signal

from cbv_cosim.common.errors import ModelError
from cbv_cosim.scenario import ROAD_TYPES, RoadConfig, Scenario, VehicleSpec
from cbv_cosim.vehicle_tire.road import RoadProfile, read_road_csv

N0 = 0.1  # reference spatial frequency of ISO 8608, cycle/m

# G(n0) of the ISO 8608 classes in m^3 (MODEL.md section 5).
ISO_CLASSES: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}

# Beyond the footprint's own path, so that approach and exit always have road.
ROAD_MARGIN = 1.0  # m


def iso_g0(road_class: str) -> float:
    """``G(n0)`` of an ISO 8608 class letter (MODEL.md section 5)."""
    try:
        return ISO_CLASSES[road_class]
    except KeyError:
        raise ModelError(
            f"road class must be one of {', '.join(ISO_CLASSES)}, got {road_class!r}"
        ) from None


def _rng(seed: int) -> np.random.Generator:
    # PCG64 streams are specified bit for bit, so a seed names the same road everywhere.
    if int(seed) != seed or seed < 0:
        raise ModelError(f"road seed must be an integer >= 0, got {seed!r}")
    return np.random.default_rng(int(seed))


def _check_grid(n_points: int, dx: float) -> None:
    if int(n_points) != n_points or n_points < 1:
        raise ModelError(f"n_points must be an integer >= 1, got {n_points!r}")
    if not (math.isfinite(dx) and dx > 0):
        raise ModelError(f"road dx must be > 0, got {dx!r}")


def _check_g0(G0: float) -> None:
    if not (math.isfinite(G0) and G0 >= 0):
        raise ModelError(f"G(n0) must be >= 0, got {G0!r}")


def _check_n_c(n_c: float) -> None:
    if not (math.isfinite(n_c) and n_c > 0):
        raise ModelError(f"cut-off frequency n_c must be > 0, got {n_c!r}")


def harmonic_frequencies(n_min: float, n_max: float, n_harmonics: int) -> np.ndarray:
    """Midpoints ``n_i = n_min + (i - 1/2) dn`` of PT1's ``N`` bands (MODEL.md section 5)."""
    if not (math.isfinite(n_min) and math.isfinite(n_max) and 0 < n_min < n_max):
        raise ModelError(f"need 0 < n_min < n_max, got n_min={n_min!r}, n_max={n_max!r}")
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ModelError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
    dn = (n_max - n_min) / n_harmonics
    return n_min + (np.arange(n_harmonics) + 0.5) * dn


def chirp_sum(c: np.ndarray, m: int, beta: float) -> np.ndarray:
    """``S_j = sum_k c_k exp(2 pi i beta j k)`` for ``j = 0..m-1`` in O((n+m) log(n+m)).

    Bluestein's identity ``jk = (j^2 + k^2 - (j-k)^2)/2`` turns the sum into one
    convolution. The chirp ``exp(i pi beta q^2)`` is built from ``beta q^2`` reduced
    modulo 2 rather than as ``w**(q^2/2)`` (as ``scipy.signal.czt`` does): a rounded
    ``w`` raised to ``q^2/2 ~ 1e9`` would put a phase error of ~1e-7 into the result.
    """
    c = np.asarray(c, dtype=complex)
    n = c.size
    q = np.arange(max(n, m), dtype=float)  # q^2 < 2^53: exact in double
    chirp = np.exp(1j * np.pi * np.fmod(beta * (q * q), 2.0))
    size = fft.next_fast_len(n + m - 1)
    kernel = np.zeros(size, dtype=complex)
    kernel[:m] = np.conj(chirp[:m])  # lags j - k = 0..m-1
    kernel[size - n + 1 :] = np.conj(chirp[1:n])[::-1]  # lags -(n-1)..-1, wrapped
    conv = fft.ifft(fft.fft(c * chirp[:n], size) * fft.fft(kernel))
    return chirp[:m] * conv[:m]


def iso8608_heights(
    x0: float,
    n_points: int,
    dx: float,
    G0: float,
    n_min: float = 0.01,
    n_max: float = 20.0,
    n_harmonics: int = 12500,
    seed: int = 0,
) -> np.ndarray:
    """PT1: ``r(x_j) = sum_i sqrt(2 G(n_i) dn) cos(2 pi n_i x_j + phi_i)`` on
    ``x_j = x0 + j dx`` (MODEL.md section 5, paper (35)-(37)).

    ``G(n) = G0 (n/n0)^-2``; phases ``phi_i`` uniform on ``[0, 2 pi)``, drawn in
    harmonic order from ``default_rng(seed)``. The phases do not depend on the grid,
    so two grids over the same ``x`` see the same road. With ``n_i = n_1 + k dn``
    the sum over ``i`` is a chirp-z transform along the grid, O((N + M) log(N + M)).
    """
    _check_grid(n_points, dx)
    _check_g0(G0)
    n = harmonic_frequencies(n_min, n_max, n_harmonics)
    dn = (n_max - n_min) / n_harmonics
    phi = _rng(seed).uniform(0.0, 2.0 * np.pi, n.size)
    amplitude = np.sqrt(2.0 * G0 * (n / N0) ** -2 * dn)
    # Split 2 pi n_i x_j = 2 pi n_i x0 + 2 pi n_1 j dx + 2 pi (k dn)(j dx).
    c = amplitude * np.exp(1j * (phi + 2.0 * np.pi * np.fmod(n * x0, 1.0)))
    j = np.arange(n_points)
    carrier = np.exp(2j * np.pi * np.fmod(n[0] * dx * j, 1.0))
    return np.real(carrier * chirp_sum(c, n_points, dn * dx))


def filtered_noise_heights(
    x0: float,
    n_points: int,
    dx: float,
    G0: float,
    n_c: float = 0.011,
    seed: int = 0,
) -> np.ndarray:
    """PT2: the spatial Ornstein-Uhlenbeck road of MODEL.md section 5 (paper (38)).

    One-sided PSD ``G(n) = G0 n0^2 / (n^2 + n_c^2)``, variance
    ``var = G0 n0^2 pi / (2 n_c)``. Exact discretization, so any ``dx`` is right:
    ``r_{j+1} = a r_j + sqrt(var (1 - a^2)) eps_j`` with ``a = exp(-2 pi n_c dx)``,
    ``r_0 ~ N(0, var)`` (stationary from the first point). ``x0`` only labels the
    grid: the process is stationary, its draws are ``eps`` from ``default_rng(seed)``.
    ``n_c = 0.011`` cycle/m is the usual choice (MODEL.md section 5).
    """
    _check_grid(n_points, dx)
    _check_g0(G0)
    _check_n_c(n_c)
    var = target_variance("filtered_noise", G0, n_c=n_c)
    a = math.exp(-2.0 * math.pi * n_c * dx)
    # expm1: 1 - a^2 ~ 1e-4 at dx = 1 mm, where 1 - a*a would lose four digits.
    step_std = math.sqrt(var * -math.expm1(-4.0 * math.pi * n_c * dx))
    eps = _rng(seed).standard_normal(n_points)
    r0 = math.sqrt(var) * eps[0]
    rest, _ = signal.lfilter([1.0], [1.0, -a], step_std * eps[1:], zi=[a * r0])
    return np.concatenate([[r0], rest])


def target_psd(
    road_type: str,
    G0: float,
    n: np.ndarray,
    n_c: float = 0.011,
    *,
    n_min: float = 0.01,
    n_max: float = 20.0,
) -> np.ndarray:
    """One-sided target PSD ``G(n)`` in m^3 of a generated road (MODEL.md section 5).

    PT1 (``iso8608``) is ``G0 (n/n0)^-2`` on ``[n_min, n_max]`` and zero outside, the
    band its harmonics cover; PT2 (``filtered_noise``) is ``G0 n0^2 / (n^2 + n_c^2)``.
    """
    n = np.asarray(n, dtype=float)
    if road_type == "iso8608":
        inside = (n >= n_min) & (n <= n_max)
        return np.where(inside, G0 * (np.where(inside, n, N0) / N0) ** -2, 0.0)
    if road_type == "filtered_noise":
        return G0 * N0**2 / (n * n + n_c * n_c)
    if road_type == "flat":
        return np.zeros_like(n)
    raise ModelError(f"no target PSD for road type {road_type!r}")


def target_variance(
    road_type: str,
    G0: float,
    n_c: float = 0.011,
    *,
    n_min: float = 0.01,
    n_max: float = 20.0,
) -> float:
    """Closed-form variance in m^2, the integral of :func:`target_psd` (MODEL.md section 5)."""
    if road_type == "iso8608":
        return G0 * N0**2 * (1.0 / n_min - 1.0 / n_max)
    if road_type == "filtered_noise":
        return G0 * N0**2 * math.pi / (2.0 * n_c)
    if road_type == "flat":
        return 0.0
    raise ModelError(f"no target variance for road type {road_type!r}")


def footprint_extent(scenario: Scenario, margin: float = ROAD_MARGIN,
                     spec: VehicleSpec | None = None) -> tuple[float, float]:
    """``x`` range the road must cover over the run, ``margin`` included (MODEL.md section 5).

    The contact centre travels from ``x_start`` to ``x_start + V * stop_time``; the
    footprint reaches ``Lc/2`` either side (0 for NSST, a single point), and
    ``ROAD_MARGIN`` more keeps road under the tire on approach and exit. ``spec``:
    the vehicle (default: the scenario's first).
    """
    spec = scenario.fleet[0] if spec is None else spec
    vehicle = spec.vehicle
    half = max(0.0 if t.model == "NSST" else 0.5 * t.footprint_length for t in spec.tires)
    x_end = vehicle.x_start + vehicle.velocity * scenario.stop_time
    # A half car's rear contact follows its front one a wheelbase behind.
    behind = -vehicle.sign * spec.wheelbase
    ends = (vehicle.x_start, x_end, vehicle.x_start + behind, x_end + behind)
    lo, hi = min(ends), max(ends)
    return lo - half - margin, hi + half + margin


def road_grid(x_min: float, x_max: float, dx: float) -> np.ndarray:
    """``x_j = x_min + j dx``, the fewest points with ``x_last >= x_max``."""
    _check_grid(1, dx)
    n_points = int(math.ceil((x_max - x_min) / dx)) + 1
    return x_min + dx * np.arange(n_points)


def road_profile(road: RoadConfig, extent: tuple[float, float],
                 path: tuple[float, float], bridge_length: float) -> RoadProfile:
    """The profile of ``road`` over ``extent``; a measured file must cover ``path``
    (the footprint's own path, no margin)."""
    x_min, x_max = extent
    if road.type == "file":
        if not road.file:
            raise ModelError("road type 'file' needs road.file, the path of an x,z CSV")
        profile = read_road_csv(road.file)
        profile.require_covers(*path)
        return profile
    if road.type == "flat":
        return RoadProfile([x_min, x_max], [0.0, 0.0], name="flat road")
    x = road_grid(x_min, x_max, road.dx)
    if road.type == "iso8608":
        G0 = iso_g0(road.road_class)
        # The paper's N = L / (2 dx): 12500 harmonics for 25 m at 1 mm.
        n_harmonics = road.n_harmonics
        if n_harmonics is None:
            n_harmonics = max(1, round(bridge_length / (2.0 * road.dx)))
        z = iso8608_heights(
            x_min, x.size, road.dx, G0, road.n_min, road.n_max, n_harmonics, road.seed
        )
        name = f"ISO 8608 class {road.road_class} road (seed {road.seed})"
    elif road.type == "filtered_noise":
        G0 = iso_g0(road.road_class)
        z = filtered_noise_heights(x_min, x.size, road.dx, G0, road.n_c, road.seed)
        name = f"filtered-noise class {road.road_class} road (seed {road.seed})"
    else:
        raise ModelError(f"road type must be one of {', '.join(ROAD_TYPES)}, got {road.type!r}")
    return RoadProfile(x, z, name=name)


def road_for_scenario(scenario: Scenario) -> RoadProfile:
    """The road profile a run uses (its first vehicle's lane), checked to cover
    :func:`footprint_extent`."""
    return vehicle_roads(scenario)[0]


def vehicle_roads(scenario: Scenario) -> tuple[RoadProfile, ...]:
    """The road each vehicle reads (MODEL.md section 12): one profile per lane (per
    distinct road keys), shared by its vehicles and covering all of their paths."""
    fleet = scenario.fleet
    lanes: dict[RoadConfig, list[VehicleSpec]] = {}
    for spec in fleet:
        lanes.setdefault(scenario.road_of(spec), []).append(spec)
    profiles = {}
    for road, specs in lanes.items():
        extents = [footprint_extent(scenario, spec=v) for v in specs]
        paths = [footprint_extent(scenario, margin=0.0, spec=v) for v in specs]
        extent = (min(e[0] for e in extents), max(e[1] for e in extents))
        path = (min(p[0] for p in paths), max(p[1] for p in paths))
        profiles[road] = road_profile(road, extent, path, scenario.bridge.length)
    return tuple(profiles[scenario.road_of(spec)] for spec in fleet)


def per_vehicle(scenario: Scenario, roads) -> list:
    """The road of each vehicle: ``roads`` as given per vehicle (a list or tuple), or
    one profile (or None) for a single vehicle; else each vehicle's lane
    (:func:`vehicle_roads`)."""
    if isinstance(roads, list | tuple):
        if len(roads) != len(scenario.fleet):
            raise ValueError(f"{len(roads)} roads for {len(scenario.fleet)} vehicles")
        return list(roads)
    if len(scenario.fleet) == 1:
        return [roads]
    return list(vehicle_roads(scenario))
