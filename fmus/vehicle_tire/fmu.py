"""The VehicleTire FMU: the quarter car on its tire footprint (CONTRACT.md).

Variables map to :class:`~.vehicle.VehicleTire`; one doStep is one Newmark step
of the communication step size with the bridge kinematics held as step-end
values (MODEL.md section 8). The FMI glue lives in ``common/fmi_slave.py``.
"""

from __future__ import annotations

from typing import Any

from ..common.fmi_slave import CosimSlave, DefaultExperiment
from .contact import make_contact
from .quarter_car import QuarterCar
from .road import road_of
from .vehicle import BridgeKinematics, Footprint, VehicleTire, direction_sign

# Start values: MODEL.md section 10 (the paper's PT1 vehicle, RNMST, 250 springs).
PARAMETERS = (
    ("m_v", 4.8e4, "kg", "sprung (body) mass"),
    ("m_t", 1.2e4, "kg", "unsprung (wheel) mass"),
    ("k_s", 9.14e7, "N/m", "suspension stiffness"),
    ("c_s", 5.24e5, "N.s/m", "suspension damping"),
    ("k_t", 1.08e9, "N/m", "tire stiffness, all springs (N/m^1.5 if spring_exponent = 1.5)"),
    ("c_t", 2.9e3, "N.s/m", "tire damping, all springs together"),
    ("g", 9.81, "m/s2", "gravitational acceleration"),
    ("speed", 5.0, "m/s", "vehicle speed v (> 0), constant"),
    ("x_start", 0.0, "m", "contact-centre position at the start time"),
    ("tire_model", "RNMST", "", "NSST, NMST or RNMST"),
    ("n_springs", 250, "", "springs in the footprint (ignored by NSST)"),
    ("footprint_length", 0.25, "m", "footprint length Lc (ignored by NSST)"),
    ("tire_radius", 0.2, "m", "free spring length lo of RNMST (needs Lc < 2 lo)"),
    ("spring_exponent", 1.0, "", "p: 1 (linear) or 1.5 (Hertz)"),
    ("road_file", "", "", "CSV road profile x,z (m), read at initialization; empty: flat"),
    ("initial_state", "static", "", "static (equilibrium on the rigid road) or unloaded"),
    ("bridge_length", 25.0, "m", "the bridge spans x in [0, bridge_length]: springs there load it"),
    ("direction", "left-to-right", "", "left-to-right (+x) or right-to-left (-x)"),
)
INPUTS = (
    ("contact.w", 0.0, "m", "bridge deflection at the contact centre"),
    ("contact.slope", 0.0, "", "bridge slope dw/dx at the contact centre"),
    ("contact.w_rate", 0.0, "m/s", "total time rate of contact.w (moving point)"),
    ("contact.slope_rate", 0.0, "1/s", "total time rate of contact.slope (moving point)"),
)
OUTPUTS = (
    ("contact.x", float, "m", "contact-centre position x_c"),
    ("contact.v", float, "m/s", "contact-centre velocity (signed: negative right to left)"),
    ("contact.Fz", float, "N", "vertical load on the bridge (its springs), >= 0 pushes down"),
    ("contact.My", float, "N.m", "moment of that load about the contact centre, sum Fz_i xi_i"),
    ("contact.Fx", float, "N", "horizontal force -sum f_i sin(theta_i) on the wheel (RNMST)"),
    ("contact.stiffness", float, "N/m", "vertical contact stiffness -dFz/du_t, 0 in separation"),
    ("contact.n_active", int, "", "springs in contact (carrying load)"),
    ("u_v", float, "m", "body displacement from the unloaded reference, up positive"),
    ("v_v", float, "m/s", "body velocity"),
    ("a_v", float, "m/s2", "body acceleration"),
    ("u_t", float, "m", "wheel-centre displacement from the unloaded reference, up positive"),
    ("v_t", float, "m/s", "wheel velocity"),
    ("a_t", float, "m/s2", "wheel acceleration"),
    ("tire.Fz", float, "N", "total vertical tire force on the wheel (all springs), >= 0"),
)


class VehicleTireSlave(CosimSlave):
    """Quarter car and tire contact crossing the bridge at constant speed."""

    MODEL_IDENTIFIER = "VehicleTire"
    PARAMETERS, INPUTS, OUTPUTS = PARAMETERS, INPUTS, OUTPUTS
    description = (
        "Quarter car (2 DOF) on an NSST, NMST or RNMST tire footprint over a road "
        "profile, driven by the bridge kinematics at the contact centre"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.vehicle: VehicleTire | None = None
        self._initial_state = "static"
        self._reach = 0.0  # half the footprint: how far the springs reach from x_c

    def _build(self, p: dict[str, Any], resources: dict[str, Any] | None) -> dict[str, Any]:
        car = QuarterCar(m_v=p["m_v"], m_t=p["m_t"], k_s=p["k_s"], c_s=p["c_s"], g=p["g"])
        contact = make_contact(
            p["tire_model"], p["k_t"], p["c_t"], p["n_springs"], p["footprint_length"],
            p["spring_exponent"], p["tire_radius"],
        )
        road = road_of(resources, p["road_file"])
        self.vehicle = VehicleTire(car, Footprint(contact, road, p["bridge_length"]),
                                   p["speed"], p["x_start"], direction_sign(p["direction"]))
        self._initial_state = p["initial_state"]
        self._reach = 0.5 * contact.footprint_length  # 0 for NSST
        if road is None:
            return {}
        # The footprint's whole path must be on the profile, checked before the run
        # (MODEL.md section 5); without a stop time only the start is known.
        duration = 0.0 if self._stop_time is None else self._stop_time - self._start_time
        x0 = p["x_start"]
        x1 = x0 + self.vehicle.velocity * max(duration, 0.0)
        road.require_covers(min(x0, x1) - self._reach, max(x0, x1) + self._reach)
        return road.as_resources()

    def _outputs(self) -> list:
        vt = self.vehicle
        o = vt.outputs
        (u_v, u_t), (v_v, v_t), (a_v, a_t) = vt.u.tolist(), vt.v.tolist(), vt.a.tolist()
        # OUTPUTS' order.
        return [vt.x_c, vt.velocity, o.Fz_bridge, o.My, o.Fx, o.stiffness, o.n_active,
                u_v, v_v, a_v, u_t, v_t, a_t, o.Fz]

    @staticmethod
    def _kinematics(inputs: list) -> BridgeKinematics:
        w, slope, w_rate, slope_rate = inputs  # INPUTS' order
        return BridgeKinematics(w=w, slope=slope, w_rate=w_rate, slope_rate=slope_rate)

    def _initialize(self, inputs: list) -> list:
        self.vehicle.initialize(self._initial_state, self._kinematics(inputs))
        return self._outputs()

    def _step(self, t: float, dt: float, inputs: list) -> list:
        vt = self.vehicle
        road = vt.footprint.road
        if road is not None:
            road.require_under(vt.x_start + vt.velocity * (vt.t + dt), self._reach, t + dt)
        vt.step(dt, self._kinematics(inputs))
        return self._outputs()

    def _physics_state(self) -> dict[str, Any]:
        return self.vehicle.get_state()

    def _set_physics_state(self, state: dict[str, Any]) -> None:
        self.vehicle.set_state(state)
