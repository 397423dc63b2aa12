"""The beam of the Bridge FMU's parameters: the exact sines of one uniform span
(MODEL.md section 2, :class:`~.beam.ModalBeam`), or the modes of a continuous deck
by finite elements or from a modes file (section 13). One function for the FMU,
the monolithic solver and the results, so that all three build the same beam.

FMI 2.0 has no arrays: the lists are String parameters of numbers separated by
spaces (``spans = "20 30 20"``), segments by ``;`` (``"20 3.3e9 4800; 70 4e9 5200"``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..common.errors import ModelError
from .beam import ModalBeam
from .continuous import (
    LENGTH_TOLERANCE,
    Deck,
    ModeTable,
    PiecewiseModalBeam,
    check_deck,
    damping_ratios,
    fe_beam,
    file_beam,
    read_modes_file,
)

MODE_SHAPES = ("auto", "fe")


def numbers(text: str, name: str) -> list[float]:
    """The numbers of a String parameter (spaces or commas between them)."""
    try:
        return [float(f) for f in str(text).replace(",", " ").split()]
    except ValueError:
        raise ModelError(f"{name} = {text!r}: not a list of numbers") from None


def segments_of(text: str, name: str = "segments") -> list[tuple[float, float, float]]:
    """``"x_end EI mu; ..."`` as ``[(x_end, EI, mu), ...]``."""
    out = []
    for j, part in enumerate(p for p in str(text).split(";") if p.strip()):
        values = numbers(part, name)
        if len(values) != 3:
            raise ModelError(f"{name}: segment {j + 1} = {part.strip()!r} must be three "
                             "numbers 'x_end EI mu'")
        out.append(tuple(values))
    return out


def deck_of(p: dict[str, Any]) -> Deck:
    """The deck of the parameters: ``spans`` (or one span of ``length``) and
    ``segments`` (or ``E I`` and ``rho A`` everywhere)."""
    for name in ("length", "E", "I", "A", "rho"):
        value = p[name]
        if not (math.isfinite(value) and value > 0):
            raise ModelError(f"{name} must be > 0, got {value!r}")
    spans = numbers(p.get("spans", ""), "spans") if str(p.get("spans", "")).strip() \
        else [p["length"]]
    if str(p.get("spans", "")).strip() and not spans:
        raise ModelError("spans is empty")
    segments = segments_of(p.get("segments", "")) or \
        [(sum(spans), p["E"] * p["I"], p["rho"] * p["A"])]
    deck = check_deck(spans, segments)
    if abs(deck.length - p["length"]) > LENGTH_TOLERANCE * deck.length:
        raise ModelError(f"spans = {p['spans']!r} add up to {deck.length:g} m but length = "
                         f"{p['length']!r} m: set length to the deck length")
    return deck


def is_exact_sine(p: dict[str, Any]) -> bool:
    """Whether the parameters are one uniform span with its exact sines."""
    spans = numbers(p.get("spans", ""), "spans")
    return (len(spans) <= 1 and not str(p.get("segments", "")).strip()
            and not str(p.get("modes_file", "")).strip()
            and p.get("mode_shapes", "auto") == "auto")


def _damping(p: dict[str, Any], n_modes: int):
    ratios = numbers(p.get("damping_ratios", ""), "damping_ratios") or None
    rayleigh = numbers(p.get("rayleigh", ""), "rayleigh") or None
    if ratios is not None and rayleigh is not None:
        raise ModelError("damping_ratios and rayleigh are both set: give one")
    if ratios is not None:
        if len(ratios) != n_modes:
            raise ModelError(f"damping_ratios has {len(ratios)} values for n_modes = "
                             f"{n_modes}")
        for k, z in enumerate(ratios, start=1):
            if not 0.0 <= z < 1.0:
                raise ModelError(f"damping_ratios: mode {k} has {z!r}, must be in [0, 1)")
    if rayleigh is not None and (len(rayleigh) != 2 or min(rayleigh) < 0):
        raise ModelError(f"rayleigh = {p['rayleigh']!r} must be two numbers 'alpha beta' "
                         ">= 0 (C = alpha M + beta K)")
    return ratios, rayleigh


def modes_resources(table: ModeTable) -> dict[str, Any]:
    """A modes file's content as FMU resources (restored without reading the file)."""
    return {"modes_x": table.x, "modes_phi": table.phi, "modes_f": table.frequency_hz,
            "modes_mass": table.modal_mass, "modes_name": table.name}


def make_beam(p: dict[str, Any], resources: dict[str, Any] | None = None
              ) -> tuple[ModalBeam | PiecewiseModalBeam, dict[str, Any]]:
    """The beam of the Bridge FMU's parameters ``p`` and the data read on the way (a
    modes file's table); with ``resources`` given, that data instead of the file."""
    n_modes, zeta = p["n_modes"], p["damping_ratio"]
    if int(n_modes) != n_modes or n_modes < 1:
        raise ModelError(f"n_modes must be a positive integer, got {n_modes!r}")
    if not (math.isfinite(zeta) and 0 <= zeta < 1):
        raise ModelError(f"damping_ratio must be in [0, 1), got {zeta!r}")
    shapes = p.get("mode_shapes", "auto")
    if shapes not in MODE_SHAPES:
        raise ModelError(f"mode_shapes = {shapes!r} must be 'auto' or 'fe'")
    deck = deck_of(p)
    ratios, rayleigh = _damping(p, int(n_modes))
    modes_file = str(p.get("modes_file", "")).strip()
    if modes_file:
        if shapes == "fe":
            raise ModelError("mode_shapes = 'fe' and modes_file are both set: give one")
        if resources and "modes_x" in resources:
            table = ModeTable(resources["modes_x"], resources["modes_phi"],
                              resources["modes_f"], resources["modes_mass"],
                              resources["modes_name"])
        else:
            table = read_modes_file(modes_file)
        beam = file_beam(table, int(n_modes), deck.length, zeta, ratios, rayleigh,
                         spans=deck.spans)
        return beam, modes_resources(table)
    if is_exact_sine(p):
        beam = ModalBeam(p["length"], p["E"], p["I"], p["A"], p["rho"], n_modes, zeta)
        if ratios is not None or rayleigh is not None:
            # The sines with other damping: only C_k changes (MODEL.md section 13).
            beam.damping_ratios = damping_ratios(beam.omega, ratios, rayleigh, zeta)
            beam.modal_damping = 2.0 * beam.damping_ratios * beam.omega * beam.modal_mass
        return beam, {}
    return fe_beam(deck, int(n_modes), zeta, ratios, rayleigh), {}


def supports_of(p: dict[str, Any]) -> np.ndarray:
    """The supports' positions of the parameters' deck."""
    return deck_of(p).supports


def sensor_position(p: dict[str, Any]) -> float:
    """``sensor.x``, or (negative) the midspan of span ``sensor_span``."""
    deck = deck_of(p)
    x = p["sensor.x"]
    if not math.isfinite(x) or x > deck.length:
        raise ModelError(f"sensor.x = {x!r} m is not on the bridge [0, {deck.length:g}] m "
                         "(a negative value means the midspan of span sensor_span)")
    if x >= 0.0:
        return x
    j = p.get("sensor_span", 1)
    if not 1 <= j <= len(deck.spans):
        raise ModelError(f"sensor_span = {j!r} must be a span number, 1 to {len(deck.spans)}")
    a, b = deck.supports[j - 1], deck.supports[j]
    return 0.5 * (a + b) if len(deck.spans) > 1 else 0.5 * deck.length
