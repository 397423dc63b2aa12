"""The scenario: one typed object, built and validated once at the edge (CLI or API).

Sections and keys are those of CONTRACT.md; every default is MODEL.md section 10
(an empty scenario is the paper's PT1 case with RNMST and 250 springs).
"""

from __future__ import annotations

from dataclasses import dataclass, field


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
    sensor_x: float | None = None  # None: midspan

    @property
    def sensor(self) -> float:
        return 0.5 * self.length if self.sensor_x is None else self.sensor_x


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
    acceleration: str = "iqn-ils"
    tolerance: float = 1e-10
    max_iterations: int = 50
    accept_unconverged: bool = False


@dataclass(frozen=True)
class Scenario:
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    tire: TireConfig = field(default_factory=TireConfig)
    bridge: BridgeConfig = field(default_factory=BridgeConfig)
    road: RoadConfig = field(default_factory=RoadConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    coupling: CouplingConfig = field(default_factory=CouplingConfig)

    @property
    def stop_time(self) -> float:
        s = self.simulation.stop_time
        if s is None:
            return (self.bridge.length - self.vehicle.x_start) / self.vehicle.speed
        return s

    @property
    def n_steps(self) -> int:
        return int(round(self.stop_time / self.simulation.dt))
