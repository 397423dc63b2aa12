"""The scenario's typed sections: one frozen dataclass per TOML table, every default
MODEL.md section 10 (an empty scenario is the paper's PT1 case with RNMST and 250
springs), and the whole :class:`Scenario` with what follows from its keys (the fleet,
the run length). Reading and checking them is :mod:`cbv_cosim.scenario`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class VehicleConfig:
    m_v: float = 4.8e4
    m_t: float = 1.2e4
    k_s: float = 9.14e7
    c_s: float = 5.24e5
    speed: float = 5.0
    x_start: float = 0.0
    initial_state: str = "static"
    g: float = 9.81
    direction: str = "left-to-right"  # or "right-to-left" (MODEL.md section 12)

    @property
    def sign(self) -> int:
        """``d``: +1 left to right, -1 right to left."""
        return 1 if self.direction == "left-to-right" else -1

    @property
    def velocity(self) -> float:
        """``V = d v``, the contact centre's signed velocity."""
        return self.sign * self.speed


@dataclass(frozen=True)
class TireConfig:
    model: str = "RNMST"
    n_springs: int = 250
    k_t: float = 1.08e9
    c_t: float = 2.9e3
    footprint_length: float = 0.25
    radius: float = 0.2
    exponent: float = 1.0


@dataclass(frozen=True)
class BridgeConfig:
    length: float = 25.0
    E: float = 27.5e9
    I: float = 0.12
    A: float = 2.0
    rho: float = 2400.0
    modes: int = 5
    damping_ratio: float = 0.02
    sensor_x: float | None = None  # None: midspan (of span sensor_span)
    # Continuous decks and other modes (MODEL.md section 13). None: one span of
    # `length`, E I and rho A everywhere, damping_ratio for every mode.
    spans: tuple[float, ...] | None = None  # `length` is then their sum
    segments: tuple[tuple[float, float, float], ...] | None = None  # (x_end, EI, mu)
    modes_file: str | None = None
    mode_shapes: str = "auto"  # "auto": exact sines for one uniform span; "fe": FE always
    damping_ratios: tuple[float, ...] | None = None  # one per mode
    rayleigh: tuple[float, float] | None = None  # (alpha, beta): C = alpha M + beta K
    sensor_span: int = 1

    @property
    def span_lengths(self) -> tuple[float, ...]:
        return self.spans if self.spans is not None else (self.length,)

    @property
    def supports(self) -> tuple[float, ...]:
        """The supports' positions, 0 to the deck length."""
        out = [0.0]
        for s in self.span_lengths:
            out.append(out[-1] + s)
        return tuple(out)

    @property
    def sensor(self) -> float:
        if self.sensor_x is not None:
            return self.sensor_x
        if self.spans is None or len(self.spans) == 1:
            return 0.5 * self.length
        a, b = self.supports[self.sensor_span - 1:self.sensor_span + 1]
        return 0.5 * (a + b)

    @property
    def is_exact_sine(self) -> bool:
        """One uniform span with its exact sine modes (MODEL.md section 2)."""
        return (len(self.span_lengths) == 1 and self.segments is None
                and self.modes_file is None and self.mode_shapes == "auto")

    # The Bridge FMU's String parameters (FMI 2.0 has no arrays): numbers as the
    # shortest text that reads back to the same double.
    @property
    def fmu_spans(self) -> str:
        return "" if self.spans is None else " ".join(repr(s) for s in self.spans)

    @property
    def fmu_segments(self) -> str:
        return "" if self.segments is None else "; ".join(
            " ".join(repr(v) for v in segment) for segment in self.segments)

    @property
    def fmu_modes_file(self) -> str:
        return "" if self.modes_file is None else str(Path(self.modes_file).resolve())

    @property
    def fmu_damping_ratios(self) -> str:
        return "" if self.damping_ratios is None else " ".join(map(repr, self.damping_ratios))

    @property
    def fmu_rayleigh(self) -> str:
        return "" if self.rayleigh is None else " ".join(map(repr, self.rayleigh))


@dataclass(frozen=True)
class RoadConfig:
    type: str = "iso8608"
    road_class: str = "A"  # TOML key "class"
    seed: int = 0
    n_min: float = 0.01
    n_max: float = 20.0
    n_harmonics: int | None = None  # None: the paper's L / (2 dx)
    dx: float = 1e-3
    n_c: float = 0.011
    file: str | None = None


@dataclass(frozen=True)
class SimulationConfig:
    dt: float = 1e-3
    stop_time: float | None = None  # None: (L - x_start) / v
    patch: str = "linear"  # monolithic only: "linear" (as the FMUs) or "exact"


@dataclass(frozen=True)
class CouplingConfig:
    method: str = "implicit"
    scheme: str = "gauss-seidel"
    # Which FMU a Gauss-Seidel step advances first. Bridge first iterates on the contact
    # load and needs fewer iterations on rough roads (3.2 vs 3.6 per step on PT1).
    order: str = "bridge-first"
    acceleration: str = "iqn-ils"
    tolerance: float = 1e-10
    max_iterations: int = 50
    accept_unconverged: bool = False


@dataclass(frozen=True)
class HalfCarConfig:
    """A half car's body and axles (MODEL.md section 14); defaults: the paper's quarter
    car split over two axles 4 m apart, dynamic index 0.8."""

    m_b: float = 4.8e4
    I_b: float = 1.536e5
    a_1: float = 2.0
    a_2: float = 2.0
    k_s1: float = 4.57e7
    c_s1: float = 2.62e5
    m_t1: float = 6.0e3
    k_s2: float = 4.57e7
    c_s2: float = 2.62e5
    m_t2: float = 6.0e3

    @property
    def wheelbase(self) -> float:
        return self.a_1 + self.a_2


VEHICLE_TYPES = ("quarter_car", "half_car")  # the built-in kinds of vehicle


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of the traffic (MODEL.md section 12): its quarter car, its tire and
    the road of its lane (None: the scenario's ``[road]``)."""

    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    tire: TireConfig = field(default_factory=TireConfig)
    road: RoadConfig | None = None
    half_car: HalfCarConfig | None = None  # a half car (its tire is the front axle's)
    tire2: TireConfig | None = None  # a half car's rear tire

    @property
    def kind(self) -> str:
        return "quarter_car" if self.half_car is None else "half_car"

    @property
    def wheelbase(self) -> float:
        """How far the last contact point is behind the first (0: one contact point)."""
        return 0.0 if self.half_car is None else self.half_car.wheelbase

    @property
    def tires(self) -> tuple[TireConfig, ...]:
        """The tire of each contact point, front first."""
        if self.half_car is None:
            return (self.tire,)
        return (self.tire, self.tire if self.tire2 is None else self.tire2)


@dataclass(frozen=True)
class Scenario:
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    tire: TireConfig = field(default_factory=TireConfig)
    bridge: BridgeConfig = field(default_factory=BridgeConfig)
    road: RoadConfig = field(default_factory=RoadConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    coupling: CouplingConfig = field(default_factory=CouplingConfig)
    # [[vehicles]] (and the rows of a traffic file), resolved; empty: the one vehicle
    # of [vehicle] and [tire], which are otherwise the defaults of every listed vehicle.
    vehicles: tuple[VehicleSpec, ...] = ()

    @property
    def fleet(self) -> tuple[VehicleSpec, ...]:
        """Every vehicle of the run, in order (vehicle j is ``fleet[j - 1]``)."""
        return self.vehicles or (VehicleSpec(self.vehicle, self.tire),)

    @property
    def contact_points(self) -> int:
        """How many tire contact points the vehicles put on the bridge (its K)."""
        return sum(len(spec.tires) for spec in self.fleet)

    def road_of(self, spec: VehicleSpec) -> RoadConfig:
        """The road of a vehicle's lane."""
        return self.road if spec.road is None else spec.road

    @property
    def stop_time(self) -> float:
        s = self.simulation.stop_time
        if s is None:
            # Until the last contact centre is over the support it leaves by.
            L = self.bridge.length
            return max(((L if s.vehicle.sign > 0 else 0.0) - s.vehicle.x_start
                        + s.vehicle.sign * s.wheelbase) / s.vehicle.velocity
                       for s in self.fleet)
        return s

    @property
    def n_steps(self) -> int:
        return int(round(self.stop_time / self.simulation.dt))
