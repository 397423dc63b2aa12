"""The coupled system as data: FMU instances, their parameters, their connections.

One :class:`System` is built from a scenario by :func:`coupled_system`; the
co-simulation master runs it, the SSP and OSP writers write it, and the
monolithic solver takes its physics parameters from it, so nothing else spells
out a connection or a parameter name. ``PARAMETERS`` is the one mapping between
scenario keys and FMU parameter names (CONTRACT.md).

Connections are MODEL.md section 8, per contact point: the vehicle's
``contact.x``, ``.v``, ``.Fz``, ``.My`` to the bridge's ``contact[k].*``, and the
bridge's ``contact[k].w``, ``.slope``, ``.w_rate``, ``.slope_rate`` back. A system
of several vehicles (MODEL.md section 12) is the same data with more instances,
vehicle ``j`` on contact point ``j`` of a bridge built with as many.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from operator import attrgetter
from types import SimpleNamespace

from cbv_cosim.scenario import Scenario, VehicleSpec

VEHICLE_MODEL = "VehicleTire"
HALF_CAR_MODEL = "HalfCar"
BRIDGE_MODEL = "Bridge"
VEHICLE_MODELS = (VEHICLE_MODEL, HALF_CAR_MODEL)


def bridge_model(contacts: int) -> str:
    """The model identifier of the Bridge FMU with ``contacts`` contact points:
    ``Bridge`` (one contact, the FMU of CONTRACT.md) or ``Bridge_K<contacts>``."""
    if int(contacts) != contacts or contacts < 1:
        raise ValueError(f"a bridge has at least one contact point, got {contacts!r}")
    return BRIDGE_MODEL if contacts == 1 else f"{BRIDGE_MODEL}_K{int(contacts)}"


def is_bridge_model(model: str) -> bool:
    """Whether ``model`` is a Bridge FMU's identifier (any number of contacts)."""
    return model == BRIDGE_MODEL or model.startswith(f"{BRIDGE_MODEL}_K")

# FMU parameter -> the Scenario attribute it takes its value from, per model. The
# one place where a scenario key and an FMU variable are paired (names differ where
# the FMU's are CONTRACT.md's: tire.radius is tire_radius, bridge.modes n_modes).
PARAMETERS: dict[str, dict[str, str]] = {
    VEHICLE_MODEL: {
        "m_v": "vehicle.m_v", "m_t": "vehicle.m_t", "k_s": "vehicle.k_s", "c_s": "vehicle.c_s",
        "g": "vehicle.g", "k_t": "tire.k_t", "c_t": "tire.c_t", "speed": "vehicle.speed",
        "x_start": "vehicle.x_start", "tire_model": "tire.model", "n_springs": "tire.n_springs",
        "footprint_length": "tire.footprint_length", "tire_radius": "tire.radius",
        "spring_exponent": "tire.exponent", "road_file": "",  # the run's own road file
        "initial_state": "vehicle.initial_state", "bridge_length": "bridge.length",
        "direction": "vehicle.direction",
    },
    HALF_CAR_MODEL: {
        **{k: f"half_car.{k}" for k in ("m_b", "I_b", "a_1", "a_2", "k_s1", "c_s1", "m_t1",
                                        "k_s2", "c_s2", "m_t2")},
        "g": "vehicle.g", "speed": "vehicle.speed", "x_start": "vehicle.x_start",
        "direction": "vehicle.direction",
        **{f"tire[{i}].{k}": f"{t}.{k}" for i, t in ((1, "tire"), (2, "tire2"))
           for k in ("model", "n_springs", "k_t", "c_t", "footprint_length", "radius",
                     "exponent")},
        "road_file": "", "initial_state": "vehicle.initial_state",
        "bridge_length": "bridge.length",
    },
    BRIDGE_MODEL: {
        "length": "bridge.length", "E": "bridge.E", "I": "bridge.I", "A": "bridge.A",
        "rho": "bridge.rho", "n_modes": "bridge.modes", "damping_ratio": "bridge.damping_ratio",
        "sensor.x": "bridge.sensor",  # the sensor's position: midspan when not given
        # Continuous decks and other modes (MODEL.md section 13), as String parameters.
        "spans": "bridge.fmu_spans", "segments": "bridge.fmu_segments",
        "modes_file": "bridge.fmu_modes_file", "mode_shapes": "bridge.mode_shapes",
        "damping_ratios": "bridge.fmu_damping_ratios", "rayleigh": "bridge.fmu_rayleigh",
        "sensor_span": "bridge.sensor_span",
    },
}

# The variables of one contact point, vehicle side and bridge side (MODEL.md section 8).
CONTACT_LOAD = ("x", "v", "Fz", "My")  # vehicle -> bridge
CONTACT_KINEMATICS = ("w", "slope", "w_rate", "slope_rate")  # bridge -> vehicle


@dataclass(frozen=True)
class Instance:
    """One FMU instance: its name in the system, its model and its parameter values."""

    name: str
    model: str  # model identifier: the FMU is <model>.fmu
    parameters: dict[str, object]


@dataclass(frozen=True)
class Connection:
    """An output of one instance feeding an input of another."""

    source: str  # instance
    output: str  # variable
    target: str
    input: str


@dataclass(frozen=True)
class System:
    instances: tuple[Instance, ...]
    connections: tuple[Connection, ...]

    def instance(self, name: str) -> Instance:
        for instance in self.instances:
            if instance.name == name:
                return instance
        raise KeyError(f"no instance {name!r} in the system")

    def inputs(self, name: str) -> tuple[Connection, ...]:
        """The connections into instance ``name``, in system order."""
        return tuple(c for c in self.connections if c.target == name)

    def outputs(self, name: str) -> tuple[Connection, ...]:
        """The connections out of instance ``name``, in system order."""
        return tuple(c for c in self.connections if c.source == name)

    def parameters(self) -> dict[str, dict[str, object]]:
        """``{instance: {parameter: value}}``."""
        return {i.name: dict(i.parameters) for i in self.instances}

    def __iter__(self) -> Iterator[Instance]:
        return iter(self.instances)


def model_parameters(model: str, scenario: Scenario | object, **given: object
                     ) -> dict[str, object]:
    """The parameter values of ``model`` in ``scenario`` (``given``: those that are not
    scenario keys, such as the vehicle's ``road_file``). ``scenario`` may be any object
    with the attributes the mapping names (one vehicle's view: :func:`vehicle_view`)."""
    values = {}
    for name, attribute in PARAMETERS[model].items():
        values[name] = given[name] if not attribute else attrgetter(attribute)(scenario)
    return values


def vehicle_view(scenario: Scenario, spec: VehicleSpec) -> SimpleNamespace:
    """What the ``PARAMETERS`` mapping reads for one vehicle: its ``vehicle``, ``tire``
    (and a half car's ``half_car`` and ``tire2``), the scenario's ``bridge``."""
    return SimpleNamespace(vehicle=spec.vehicle, tire=spec.tire, bridge=scenario.bridge,
                           half_car=spec.half_car, tire2=spec.tires[-1])


def vehicle_model(spec: VehicleSpec) -> str:
    """The FMU model of a vehicle: ``VehicleTire`` or ``HalfCar``."""
    return HALF_CAR_MODEL if spec.half_car is not None else VEHICLE_MODEL


def contact_ports(model: str) -> tuple[str, ...]:
    """A vehicle model's contact ports, front first: ``contact`` (the quarter car's one),
    or ``contact[1]``, ``contact[2]`` (the half car's axles, named as the bridge's)."""
    return ("contact[1]", "contact[2]") if model == HALF_CAR_MODEL else ("contact",)


def vehicle_names(scenario: Scenario) -> tuple[str, ...]:
    """The vehicles' instance names: ``vehicle`` for a lone quarter car (today's
    columns, unprefixed), else ``v1`` ... ``vN`` (the prefix of their result columns)."""
    fleet = scenario.fleet
    if len(fleet) == 1 and fleet[0].half_car is None:
        return ("vehicle",)
    return tuple(f"v{j}" for j in range(1, len(fleet) + 1))


def contact_connections(vehicle: str, bridge: str, point: int, port: str = "contact"
                        ) -> tuple[Connection, ...]:
    """The eight connections of a vehicle's contact ``port`` on contact point ``point``
    of a bridge."""
    return (
        *(Connection(vehicle, f"{port}.{n}", bridge, f"contact[{point}].{n}")
          for n in CONTACT_LOAD),
        *(Connection(bridge, f"contact[{point}].{n}", vehicle, f"{port}.{n}")
          for n in CONTACT_KINEMATICS),
    )


def coupled_system(scenario: Scenario, road_files: str | Sequence[str] = "") -> System:
    """The system of a scenario: its vehicles (initialized first, MODEL.md section 8),
    each contact port on the next contact point of the bridge (vehicle order, front
    axle first), and the bridge with as many contact points.
    ``road_files``: the road file each vehicle reads (one name: all of them)."""
    fleet = scenario.fleet
    files = [road_files] * len(fleet) if isinstance(road_files, str) else list(road_files)
    if len(files) != len(fleet):
        raise ValueError(f"{len(files)} road files for {len(fleet)} vehicles")
    vehicles, connections = [], []
    point = 0
    for name, spec, file in zip(vehicle_names(scenario), fleet, files, strict=True):
        model = vehicle_model(spec)
        vehicles.append(Instance(name, model, model_parameters(
            model, vehicle_view(scenario, spec), road_file=file)))
        for port in contact_ports(model):
            point += 1
            connections += contact_connections(name, "bridge", point, port)
    bridge = Instance("bridge", bridge_model(point), model_parameters(BRIDGE_MODEL, scenario))
    return System((*vehicles, bridge), tuple(connections))


__all__ = [
    "BRIDGE_MODEL", "CONTACT_KINEMATICS", "CONTACT_LOAD", "Connection", "HALF_CAR_MODEL",
    "Instance", "VEHICLE_MODELS", "contact_ports", "vehicle_model",
    "PARAMETERS", "System", "VEHICLE_MODEL", "bridge_model", "contact_connections",
    "coupled_system", "is_bridge_model", "model_parameters", "vehicle_names", "vehicle_view",
]
