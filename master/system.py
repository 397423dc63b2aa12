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
BRIDGE_MODEL = "Bridge"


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
    BRIDGE_MODEL: {
        "length": "bridge.length", "E": "bridge.E", "I": "bridge.I", "A": "bridge.A",
        "rho": "bridge.rho", "n_modes": "bridge.modes", "damping_ratio": "bridge.damping_ratio",
        "sensor.x": "bridge.sensor",  # the sensor's position: midspan when not given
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
    """What the ``PARAMETERS`` mapping reads for one vehicle: its ``vehicle`` and ``tire``,
    the scenario's ``bridge``."""
    return SimpleNamespace(vehicle=spec.vehicle, tire=spec.tire, bridge=scenario.bridge)


def vehicle_names(scenario: Scenario) -> tuple[str, ...]:
    """The vehicles' instance names: ``vehicle`` alone, else ``v1`` ... ``vN`` (the prefix
    of their result columns)."""
    n = len(scenario.fleet)
    return ("vehicle",) if n == 1 else tuple(f"v{j}" for j in range(1, n + 1))


def contact_connections(vehicle: str, bridge: str, point: int) -> tuple[Connection, ...]:
    """The eight connections of a vehicle on contact point ``point`` of a bridge."""
    return (
        *(Connection(vehicle, f"contact.{n}", bridge, f"contact[{point}].{n}")
          for n in CONTACT_LOAD),
        *(Connection(bridge, f"contact[{point}].{n}", vehicle, f"contact.{n}")
          for n in CONTACT_KINEMATICS),
    )


def coupled_system(scenario: Scenario, road_files: str | Sequence[str] = "") -> System:
    """The system of a scenario: its vehicles (initialized first, MODEL.md section 8),
    vehicle ``j`` on contact point ``j``, and the bridge with as many contact points.
    ``road_files``: the road file each vehicle reads (one name: all of them)."""
    fleet = scenario.fleet
    files = [road_files] * len(fleet) if isinstance(road_files, str) else list(road_files)
    if len(files) != len(fleet):
        raise ValueError(f"{len(files)} road files for {len(fleet)} vehicles")
    names = vehicle_names(scenario)
    vehicles = tuple(
        Instance(name, VEHICLE_MODEL, model_parameters(
            VEHICLE_MODEL, vehicle_view(scenario, spec), road_file=file))
        for name, spec, file in zip(names, fleet, files, strict=True)
    )
    bridge = Instance("bridge", bridge_model(len(fleet)),
                      model_parameters(BRIDGE_MODEL, scenario))
    connections = tuple(c for j, name in enumerate(names, start=1)
                        for c in contact_connections(name, "bridge", j))
    return System((*vehicles, bridge), connections)


__all__ = [
    "BRIDGE_MODEL", "CONTACT_KINEMATICS", "CONTACT_LOAD", "Connection", "Instance",
    "PARAMETERS", "System", "VEHICLE_MODEL", "bridge_model", "contact_connections",
    "coupled_system", "is_bridge_model", "model_parameters", "vehicle_names", "vehicle_view",
]
