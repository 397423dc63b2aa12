"""The physics objects of a scenario, for the quantities the report derives from them
(natural frequencies, the speed parameter, the body mode's damping, the patch length)."""

from __future__ import annotations

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.scenario import Scenario
from cbv_cosim.vehicle_tire.contact import ContactModel, make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar


def quarter_car(s: Scenario) -> QuarterCar:
    v = s.vehicle
    return QuarterCar(m_v=v.m_v, m_t=v.m_t, k_s=v.k_s, c_s=v.c_s, g=v.g)


def beam(s: Scenario) -> ModalBeam:
    b = s.bridge
    return ModalBeam(b.length, b.E, b.I, b.A, b.rho, b.modes, b.damping_ratio)


def contact(s: Scenario) -> ContactModel:
    t = s.tire
    return make_contact(t.model, t.k_t, t.c_t, t.n_springs, t.footprint_length, t.exponent,
                        t.radius)
