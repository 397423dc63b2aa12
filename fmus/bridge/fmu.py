"""The Bridge FMU: the simply supported beam by modal superposition (CONTRACT.md).

Variables map to :class:`~.beam.BridgeModes`; one doStep is one Newmark step of
the communication step size with the contact loads held as step-end values
(MODEL.md section 8). The FMI glue lives in ``common/fmi_slave.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..common.fmi_slave import CosimSlave, DefaultExperiment
from . import build_config
from .beam import BridgeModes, ContactSet
from .beams import make_beam, sensor_position

# contact[1] .. contact[N_CONTACTS]: 1 in Bridge.fmu, K in Bridge_K<K>.fmu, whose
# bundle carries a build_config of its own (fmu_build/builder.py).
N_CONTACTS = int(build_config.N_CONTACTS)
MODEL_IDENTIFIER = str(build_config.MODEL_IDENTIFIER)
# From this many contacts on, the products over all contacts at once (ContactSet) beat
# those of each contact in turn (BridgeModes.respond): measured a step and the
# kinematics at 76 against 86 us with six contacts, all moving and loaded, 75 against
# 75 with five and 75 against 62 with four (with one of them loaded, contact by contact
# wins up to twelve and beyond). Contact by contact, one that carries nothing adds
# nothing to the load: below this, Bridge_K<K>.fmu with one loaded contact is
# Bridge.fmu bit for bit.
VECTORIZED_FROM = 6

# Start values: MODEL.md section 10 (the paper's bridge). sensor.x < 0 means
# midspan, whatever the length: a user who changes only `length` keeps the
# sensor at midspan, as CONTRACT.md's default "length/2" says.
PARAMETERS = (
    ("length", 25.0, "m", "span L"),
    ("E", 27.5e9, "Pa", "Young's modulus"),
    ("I", 0.12, "m4", "second moment of area"),
    ("A", 2.0, "m2", "cross-section area"),
    ("rho", 2400.0, "kg/m3", "density"),
    ("n_modes", 5, "", "modes m in the series"),
    ("damping_ratio", 0.02, "", "modal damping ratio zeta, every mode"),
    ("sensor.x", -1.0, "m",
     "where sensor.* is read, in [0, length]; negative: midspan of span sensor_span"),
    # Continuous decks and other modes (MODEL.md section 13); lists as text, FMI 2.0
    # having no arrays. Empty: one span of `length`, E I and rho A, damping_ratio.
    ("spans", "", "", "span lengths in m, e.g. '20 30 20' (sum = length); empty: one span"),
    ("segments", "", "", "sections 'x_end EI mu; ...' (m, N.m2, kg/m); empty: E I, rho A"),
    ("modes_file", "", "", "CSV of mode shapes (x, phi_1..), read at initialization"),
    ("mode_shapes", "auto", "", "'auto': sines for one uniform span, else FE; 'fe': FE"),
    ("damping_ratios", "", "", "zeta per mode, n_modes numbers; empty: damping_ratio"),
    ("rayleigh", "", "", "'alpha beta': C = alpha M + beta K (1/s, s); empty: none"),
    ("sensor_span", 1, "", "span whose midspan the sensor reads when sensor.x < 0"),
)
INPUTS = tuple(
    row
    for k in range(1, N_CONTACTS + 1)
    for row in (
        (f"contact[{k}].x", 0.0, "m", f"position of contact {k}"),
        (f"contact[{k}].v", 0.0, "m/s", f"speed of contact {k}"),
        (f"contact[{k}].Fz", 0.0, "N", f"vertical load of contact {k}, >= 0 pushes down"),
        (f"contact[{k}].My", 0.0, "N.m", f"moment of contact {k} about its position"),
    )
)
# The contact outputs in OUTPUTS order (w, slope, w_rate, slope_rate of each contact in
# turn) as indices into BridgeModes.contact_kinematics's rows (every w, every slope, ..).
_OUTPUT_ROWS = tuple(row * N_CONTACTS + k for k in range(N_CONTACTS) for row in range(4))
OUTPUTS = (
    *(
        row
        for k in range(1, N_CONTACTS + 1)
        for row in (
            (f"contact[{k}].w", float, "m", f"deflection at contact {k}"),
            (f"contact[{k}].slope", float, "", f"slope dw/dx at contact {k}"),
            (f"contact[{k}].w_rate", float, "m/s",
             f"total time rate of the deflection at the moving contact {k}"),
            (f"contact[{k}].slope_rate", float, "1/s",
             f"total time rate of the slope at the moving contact {k}"),
        )
    ),
    ("sensor.w", float, "m", "deflection at sensor.x"),
    ("sensor.v", float, "m/s", "velocity at sensor.x"),
    ("sensor.a", float, "m/s2", "acceleration at sensor.x"),
)


class BridgeSlave(CosimSlave):
    """Euler-Bernoulli beam, one span or continuous, under moving contact loads."""

    MODEL_IDENTIFIER = MODEL_IDENTIFIER
    PARAMETERS, INPUTS, OUTPUTS = PARAMETERS, INPUTS, OUTPUTS
    description = (
        "Euler-Bernoulli beam (one simply supported span, or continuous over several) by "
        "modal superposition under moving contact loads; returns the kinematics at each "
        "contact"
        + ("" if N_CONTACTS == 1 else f" ({N_CONTACTS} contact points)")
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modes: BridgeModes | None = None
        self.sensor_x = 12.5

    def _build(self, p: dict[str, Any], resources: dict[str, Any] | None) -> dict[str, Any]:
        beam, data = make_beam(p, resources)
        self.sensor_x = sensor_position(p)
        self.modes = BridgeModes(beam)
        return data

    def _contacts(self, inputs: list) -> ContactSet:
        # INPUTS holds x, v, Fz, My of each contact in turn; ContactSet has them by row.
        return ContactSet(np.reshape(inputs, (N_CONTACTS, 4)).T)

    def _vector_outputs(self, inputs: list) -> list:
        by_row = self.modes.contact_kinematics(self._contacts(inputs))
        return [by_row[i] for i in _OUTPUT_ROWS] + list(self.modes.sensor(self.sensor_x))

    def _initialize(self, inputs: list) -> list:
        # At rest and undeformed, with the accelerations the initial loads give
        # (MODEL.md sections 7 and 8: the master sets them before this call).
        if N_CONTACTS < VECTORIZED_FROM:
            self.modes.initialize_flat(inputs)
            return self.modes.respond(None, inputs, self.sensor_x)
        self.modes.initialize(self._contacts(inputs))
        return self._vector_outputs(inputs)

    def _step(self, t: float, dt: float, inputs: list) -> list:
        if N_CONTACTS < VECTORIZED_FROM:
            return self.modes.respond(dt, inputs, self.sensor_x)
        self.modes.step(dt, self._contacts(inputs))
        return self._vector_outputs(inputs)

    def _physics_state(self) -> dict[str, Any]:
        return self.modes.get_state()

    def _set_physics_state(self, state: dict[str, Any]) -> None:
        self.modes.set_state(state)
