"""The vehicles of the monolithic system (MODEL.md sections 3, 12 and 14): each
vehicle's DOFs in the system's unknowns and its tire contact points, built from
the parameters its FMU instance would be given (one source for both solvers).

A :class:`Body` is one vehicle, a quarter car (2 DOF, one contact point) or a half
car (4 DOF, two); a :class:`Point` is one tire on its footprint. The vehicle's own
stepped subsystem (``VehicleTire`` or ``HalfCarTire``, what its FMU wraps) starts it
and steps it where the monolithic solver steps a vehicle on its own.
"""

from __future__ import annotations

from cbv_cosim.half_car.half_car import HalfCar
from cbv_cosim.half_car.vehicle import HalfCarTire
from cbv_cosim.system import HALF_CAR_MODEL, System
from cbv_cosim.vehicle_tire.contact import make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.vehicle import (
    BridgeKinematics,
    Footprint,
    VehicleOutputs,
    VehicleTire,
    direction_sign,
)

_TIRE = ("model", "n_springs", "k_t", "c_t", "footprint_length", "radius", "exponent")
_HALF_CAR = ("m_b", "I_b", "a_1", "a_2", "k_s1", "c_s1", "m_t1", "k_s2", "c_s2", "m_t2", "g")


class Point:
    """One tire contact point: its footprint and the wheel DOF it acts on."""

    def __init__(self, index: int, body: Body, dof: int, footprint: Footprint, offset: float):
        self.index = index  # among all contact points of the system, from 0
        self.body, self.dof, self.footprint = body, dof, footprint
        self.contact = footprint.contact
        self.offset = float(offset)  # from the vehicle's x_start, along x
        self.velocity = body.velocity

    def x_c(self, t: float) -> float:
        return self.body.x_start + self.velocity * t + self.offset


class Body:
    """One vehicle: its DOFs ``start .. start + size`` in the system's unknowns, its
    matrices, its contact points (front first) and its stepped subsystem."""

    def __init__(self, index: int, start: int, vehicle, physics, velocity: float,
                 x_start: float, initial_state: str, footprints: list[Footprint],
                 offsets: list[float]):
        self.index, self.start = index, start
        self.vehicle, self.physics = vehicle, physics
        self.size = physics.mass.shape[0]
        self.dofs = slice(start, start + self.size)
        self.velocity, self.x_start = float(velocity), float(x_start)
        self.initial_state = initial_state
        self.half_car = isinstance(vehicle, HalfCarTire)
        wheels = range(start + self.size - len(footprints), start + self.size)
        self.points: list[Point] = [Point(-1, self, dof, f, o)
                                    for dof, f, o in zip(wheels, footprints, offsets, strict=True)]

    def wheel_stiffnesses(self, dt: float) -> tuple[float, ...]:
        s = self.vehicle.wheel_stiffness(dt)
        return s if isinstance(s, tuple) else (s,)

    def set_state(self, i: int, dt: float, U, V, Acc,
                  outputs: list[VehicleOutputs] | None) -> None:
        """The subsystem at the end of step ``i - 1`` (``t = (i - 1) dt``) with the
        state ``U, V, Acc`` of the system; ``outputs``: its last outputs (None: evaluate
        them)."""
        d = self.dofs
        zero = (0.0, 0.0, 0.0, 0.0)
        state = {"t": (i - 1) * dt, "clock": (0.0, dt, i - 1),  # t_new = i dt, as here
                 "u": U[d], "v": V[d], "a": Acc[d]}
        if self.half_car:
            state.update(bridge=[zero, zero],
                         outputs=None if outputs is None else tuple(outputs))
        else:
            state.update(bridge=zero, outputs=None if outputs is None else outputs[0])
        self.vehicle.set_state(state)

    def step(self, dt: float, kinematics: list[BridgeKinematics]) -> list[VehicleOutputs]:
        if self.half_car:
            return list(self.vehicle.step(dt, tuple(kinematics)))
        return [self.vehicle.step(dt, kinematics[0])]


def build_bodies(system: System, roads) -> list[Body]:
    """Every vehicle instance of ``system`` as a :class:`Body`, in order, on its road;
    the points numbered as the bridge's contact points (system order, front first)."""
    bodies: list[Body] = []
    start = 0
    vehicles = [i for i in system if not i.model.startswith("Bridge")]
    for j, (instance, road) in enumerate(zip(vehicles, roads, strict=True)):
        v = instance.parameters
        sign = direction_sign(v["direction"])
        if instance.model == HALF_CAR_MODEL:
            car = HalfCar(**{k: v[k] for k in _HALF_CAR})
            footprints = [Footprint(make_contact(*_tire(v, f"tire[{k}].")), road,
                                    v["bridge_length"]) for k in (1, 2)]
            vehicle = HalfCarTire(car, tuple(footprints), v["speed"], v["x_start"], sign)
            offsets = list(vehicle.offsets)
        else:
            car = QuarterCar(m_v=v["m_v"], m_t=v["m_t"], k_s=v["k_s"], c_s=v["c_s"], g=v["g"])
            contact = make_contact(v["tire_model"], v["k_t"], v["c_t"], v["n_springs"],
                                   v["footprint_length"], v["spring_exponent"],
                                   v["tire_radius"])
            footprints = [Footprint(contact, road, v["bridge_length"])]
            vehicle = VehicleTire(car, footprints[0], v["speed"], v["x_start"], sign)
            offsets = [0.0]
        body = Body(j, start, vehicle, car, sign * v["speed"], v["x_start"],
                    v["initial_state"], footprints, offsets)
        bodies.append(body)
        start += body.size
    for k, point in enumerate(p for b in bodies for p in b.points):
        point.index = k
    return bodies


def _tire(v: dict, prefix: str) -> tuple:
    """``make_contact``'s arguments from a half car's ``tire[k].*`` parameters."""
    t = {k: v[prefix + k] for k in _TIRE}
    return (t["model"], t["k_t"], t["c_t"], t["n_springs"], t["footprint_length"],
            t["exponent"], t["radius"])


__all__ = ["Body", "Point", "build_bodies"]

