"""The HalfCar FMU: the half car on two tire footprints (MODEL.md section 14).

Variables map to :class:`~.vehicle.HalfCarTire`; one doStep is one Newmark step of
the communication step size with the bridge kinematics at both contacts held as
step-end values (MODEL.md section 8). Contact ports are named as the bridge's,
``contact[1]`` (front) and ``contact[2]`` (rear). The FMI glue is
``common/fmi_slave.py``; the tires, road and footprint are the VehicleTire FMU's.
"""

from __future__ import annotations

from typing import Any

from ..common.fmi_slave import CosimSlave, DefaultExperiment
from ..vehicle_tire.contact import make_contact
from ..vehicle_tire.road import road_of
from ..vehicle_tire.vehicle import BridgeKinematics, Footprint, direction_sign
from .half_car import HalfCar
from .vehicle import HalfCarTire

AXLES = (1, 2)

# Start values: HalfCar's defaults (the paper's quarter car split over two axles) and
# the paper's tire (MODEL.md section 10) on each axle.
PARAMETERS = (
    ("m_b", 4.8e4, "kg", "body mass"),
    ("I_b", 1.536e5, "kg.m2", "body pitch inertia about its centre of gravity"),
    ("a_1", 2.0, "m", "front axle ahead of the centre of gravity (> 0)"),
    ("a_2", 2.0, "m", "rear axle behind the centre of gravity (> 0)"),
    *(row for i in AXLES for row in (
        (f"k_s{i}", 4.57e7, "N/m", f"suspension stiffness, axle {i}"),
        (f"c_s{i}", 2.62e5, "N.s/m", f"suspension damping, axle {i}"),
        (f"m_t{i}", 6.0e3, "kg", f"wheel mass, axle {i}"),
    )),
    ("g", 9.81, "m/s2", "gravitational acceleration"),
    ("speed", 5.0, "m/s", "vehicle speed v (> 0), constant"),
    ("x_start", 0.0, "m", "front contact-centre position at the start time"),
    ("direction", "left-to-right", "", "left-to-right (+x) or right-to-left (-x)"),
    *(row for i in AXLES for row in (
        (f"tire[{i}].model", "RNMST", "", f"NSST, NMST or RNMST, axle {i}"),
        (f"tire[{i}].n_springs", 250, "", f"springs in the footprint, axle {i}"),
        (f"tire[{i}].k_t", 1.08e9, "N/m", f"tire stiffness, all springs, axle {i}"),
        (f"tire[{i}].c_t", 2.9e3, "N.s/m", f"tire damping, all springs, axle {i}"),
        (f"tire[{i}].footprint_length", 0.25, "m", f"footprint length Lc, axle {i}"),
        (f"tire[{i}].radius", 0.2, "m", f"free spring length lo of RNMST, axle {i}"),
        (f"tire[{i}].exponent", 1.0, "", f"spring law exponent p (1 or 1.5), axle {i}"),
    )),
    ("road_file", "", "", "CSV road profile x,z (m) of both axles' line; empty: flat"),
    ("initial_state", "static", "", "static (equilibrium on the rigid road) or unloaded"),
    ("bridge_length", 25.0, "m", "the bridge spans x in [0, bridge_length]: springs there load it"),
)
INPUTS = tuple(row for i in AXLES for row in (
    (f"contact[{i}].w", 0.0, "m", f"bridge deflection at contact {i}"),
    (f"contact[{i}].slope", 0.0, "", f"bridge slope dw/dx at contact {i}"),
    (f"contact[{i}].w_rate", 0.0, "m/s", f"total time rate of contact[{i}].w"),
    (f"contact[{i}].slope_rate", 0.0, "1/s", f"total time rate of contact[{i}].slope"),
))
OUTPUTS = (
    *(row for i in AXLES for row in (
        (f"contact[{i}].x", float, "m", f"contact-centre position, axle {i}"),
        (f"contact[{i}].v", float, "m/s", f"contact-centre velocity (signed), axle {i}"),
        (f"contact[{i}].Fz", float, "N", f"vertical load on the bridge, axle {i}, >= 0 down"),
        (f"contact[{i}].My", float, "N.m", f"moment of that load about contact {i}"),
        (f"contact[{i}].Fx", float, "N", f"horizontal force on wheel {i} (RNMST)"),
        (f"contact[{i}].stiffness", float, "N/m", f"vertical contact stiffness, axle {i}"),
        (f"contact[{i}].n_active", int, "", f"springs in contact, axle {i}"),
        (f"tire[{i}].Fz", float, "N", f"total vertical tire force on wheel {i}, >= 0"),
    )),
    ("u_b", float, "m", "body bounce at the centre of gravity, up positive"),
    ("v_b", float, "m/s", "body bounce velocity"),
    ("a_b", float, "m/s2", "body bounce acceleration"),
    ("theta", float, "rad", "body pitch, positive when the front rises"),
    ("theta_rate", float, "rad/s", "body pitch rate"),
    ("theta_acc", float, "rad/s2", "body pitch acceleration"),
    *(row for i in AXLES for row in (
        (f"u_t{i}", float, "m", f"wheel {i} displacement, up positive"),
        (f"v_t{i}", float, "m/s", f"wheel {i} velocity"),
        (f"a_t{i}", float, "m/s2", f"wheel {i} acceleration"),
    )),
)
_TIRE_KEYS = ("model", "n_springs", "k_t", "c_t", "footprint_length", "radius", "exponent")


class HalfCarSlave(CosimSlave):
    """Half car (bounce and pitch) on two tire footprints crossing the bridge."""

    MODEL_IDENTIFIER = "HalfCar"
    PARAMETERS, INPUTS, OUTPUTS = PARAMETERS, INPUTS, OUTPUTS
    description = (
        "Half car (4 DOF: bounce, pitch, two wheels) on two NSST, NMST or RNMST tire "
        "footprints over a road profile, driven by the bridge kinematics at each contact"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.vehicle: HalfCarTire | None = None
        self._initial_state = "static"
        self._reach = (0.0, 0.0)

    def _build(self, p: dict[str, Any], resources: dict[str, Any] | None) -> dict[str, Any]:
        car = HalfCar(**{k: p[k] for k in ("m_b", "I_b", "a_1", "a_2", "k_s1", "c_s1", "m_t1",
                                           "k_s2", "c_s2", "m_t2", "g")})
        contacts = []
        for i in AXLES:
            t = {k: p[f"tire[{i}].{k}"] for k in _TIRE_KEYS}
            contacts.append(make_contact(t["model"], t["k_t"], t["c_t"], t["n_springs"],
                                         t["footprint_length"], t["exponent"], t["radius"]))
        road = road_of(resources, p["road_file"])
        footprints = tuple(Footprint(c, road, p["bridge_length"]) for c in contacts)
        self.vehicle = HalfCarTire(car, footprints, p["speed"], p["x_start"],
                                   direction_sign(p["direction"]))
        self._initial_state = p["initial_state"]
        self._reach = tuple(0.5 * c.footprint_length for c in contacts)
        if road is None:
            return {}
        duration = 0.0 if self._stop_time is None else self._stop_time - self._start_time
        for i, reach in enumerate(self._reach):
            x0 = self.vehicle.x_contact(i, 0.0)
            x1 = self.vehicle.x_contact(i, max(duration, 0.0))
            road.require_covers(min(x0, x1) - reach, max(x0, x1) + reach)
        return road.as_resources()

    def _outputs(self) -> list:
        vt = self.vehicle
        out: list = []
        for i, o in enumerate(vt.outputs):  # OUTPUTS' order: each axle's, then the body's
            out += (vt.x_contact(i), vt.velocity, o.Fz_bridge, o.My, o.Fx, o.stiffness,
                    o.n_active, o.Fz)
        u, v, a = vt.u.tolist(), vt.v.tolist(), vt.a.tolist()
        out += (u[0], v[0], a[0], u[1], v[1], a[1], u[2], v[2], a[2], u[3], v[3], a[3])
        return out

    @staticmethod
    def _kinematics(inputs: list) -> tuple[BridgeKinematics, BridgeKinematics]:
        # INPUTS' order: w, slope, w_rate, slope_rate of contact 1, then of contact 2.
        return tuple(BridgeKinematics(w=w, slope=slope, w_rate=w_rate, slope_rate=slope_rate)
                     for w, slope, w_rate, slope_rate in (inputs[:4], inputs[4:]))

    def _initialize(self, inputs: list) -> list:
        self.vehicle.initialize(self._initial_state, self._kinematics(inputs))
        return self._outputs()

    def _step(self, t: float, dt: float, inputs: list) -> list:
        vt = self.vehicle
        road = vt.footprints[0].road
        if road is not None:
            for i, reach in enumerate(self._reach):
                road.require_under(vt.x_contact(i, vt.t + dt), reach, t + dt,
                                   f"footprint {i + 1}")
        vt.step(dt, self._kinematics(inputs))
        return self._outputs()

    def _physics_state(self) -> dict[str, Any]:
        return self.vehicle.get_state()

    def _set_physics_state(self, state: dict[str, Any]) -> None:
        self.vehicle.set_state(state)
