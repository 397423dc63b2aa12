"""The seed paper's scenarios and its published numbers, typed in once.

Source of ``TABLE_I``: Chen, Jin, Xuan, *Data Analysis for Dynamics of Cooperative
Bridge-Vehicle System Considering Pavement Roughness and Separation*, IEEE T-ITS
2021, Table I ("Maximum and minimum values of displacement, velocity and
acceleration of vehicle, tire and bridge under different road profile"). Values
are in SI units as printed (m, m/s, m/s^2); the bridge values are at midspan.

The extracted text of the table is damaged in places. Every cell below is the
printed value except where ``TABLE_I_NOTES`` says otherwise:

- digits split by a space ("0.052 8") are one number (0.0528); in every such
  cell the paper's running text quotes the same value unspaced, where it
  quotes it at all;
- a minus sign split from its number ("- 0.0716") is read as a negative number;
- a cell whose meaning cannot be recovered is ``None`` with a note.
"""

from __future__ import annotations

from dataclasses import dataclass

MODELS = ("NSST", "NMST", "RNMST")
STATS = ("min", "max")


@dataclass(frozen=True)
class PaperScenario:
    """One of the paper's two pavement cases (its section III and IV)."""

    key: str  # "PT1", "PT2"
    road_type: str  # scenario road.type
    road_class: str
    speed: float  # m/s
    title: str  # as the paper names it
    figures: str  # which of the paper's figures show it


SCENARIOS: dict[str, PaperScenario] = {
    "PT1": PaperScenario(
        "PT1", "iso8608", "A", 5.0,
        "Pavement type 1 (ISO 8608 harmonic superposition), class A, 5 m/s",
        "Figs 3, 5, 6, 9",
    ),
    "PT2": PaperScenario(
        "PT2", "filtered_noise", "A", 20.0,
        "Pavement type 2 (first-order filtered white noise), class A, 20 m/s",
        "Figs 4, 7, 8, 10, 11",
    ),
}

# Springs in the footprint: the paper's figures show 250 (1 mm spacing over Lc).
N_SPRINGS = {"NSST": 1, "NMST": 250, "RNMST": 250}


@dataclass(frozen=True)
class Quantity:
    column: str  # result column (CONTRACT.md)
    label: str  # row label of Table I
    unit: str


# The rows of Table I, in the paper's order.
QUANTITIES: tuple[Quantity, ...] = (
    Quantity("u_v", "Displacement of vehicle", "m"),
    Quantity("u_t", "Displacement of tire", "m"),
    Quantity("v_v", "Velocity of vehicle", "m/s"),
    Quantity("v_t", "Velocity of tire", "m/s"),
    Quantity("a_v", "Acceleration of vehicle", "m/s^2"),
    Quantity("a_t", "Acceleration of tire", "m/s^2"),
    Quantity("w_mid", "Displacement of bridge (midspan)", "m"),
    Quantity("v_mid", "Velocity of bridge (midspan)", "m/s"),
    Quantity("a_mid", "Acceleration of bridge (midspan)", "m/s^2"),
)
QUANTITY = {q.column: q for q in QUANTITIES}

# TABLE_I[scenario][model][column] = (min, max), paper's Table I.
TABLE_I: dict[str, dict[str, dict[str, tuple[float | None, float | None]]]] = {
    "PT1": {
        "NSST": {
            "u_v": (-0.0773, 0.0), "u_t": (-0.0719, 0.0),
            "v_v": (-0.5089, 0.4249), "v_t": (-0.3920, 0.2378),
            "a_v": (-12.0831, 12.6749), "a_t": (-12.4193, 22.1495),
            "w_mid": (-0.0593, None), "v_mid": (-0.0317, 0.0339),
            "a_mid": (-1.1173, 1.0779),
        },
        "NMST": {
            "u_v": (-0.0767, 0.0), "u_t": (-0.0715, 0.0),
            "v_v": (-0.0616, 0.0528), "v_t": (-0.0411, 0.0286),
            "a_v": (-1.5108, 1.6159), "a_t": (-0.8317, 1.2726),
            "w_mid": (-0.0589, 0.0), "v_mid": (-0.0180, 0.0173),
            "a_mid": (-0.2259, 0.2457),
        },
        "RNMST": {
            "u_v": (-0.0716, 0.0), "u_t": (-0.0667, 0.0),
            "v_v": (-0.0410, 0.0352), "v_t": (-0.0305, 0.0196),
            "a_v": (-1.0013, 1.1171), "a_t": (-0.5679, 0.8853),
            "w_mid": (-0.0550, 0.0), "v_mid": (-0.0171, 0.0164),
            "a_mid": (-0.2003, 0.2249),
        },
    },
    "PT2": {
        "NSST": {
            "u_v": (-0.0708, 0.0), "u_t": (-0.0654, 4.2116e-4),
            "v_v": (-0.2455, 0.2137), "v_t": (-0.1866, 0.1168),
            "a_v": (-9.8000, 6.2667), "a_t": (-12.1970, 11.0494),
            "w_mid": (-0.0601, 5.6014e-9), "v_mid": (-0.0400, 0.0365),
            "a_mid": (-2.5878, 2.9443),
        },
        "NMST": {
            "u_v": (-0.0700, 0.0), "u_t": (-0.0648, 0.0),
            "v_v": (-0.0295, 0.0270), "v_t": (-0.0197, 0.0188),
            "a_v": (-0.7655, 0.8335), "a_t": (-0.6547, 0.5457),
            "w_mid": (-0.0596, 9.3465e-10), "v_mid": (-0.0174, 0.0176),
            "a_mid": (-0.2948, 0.2271),
        },
        "RNMST": {
            "u_v": (-0.0653, 0.0), "u_t": (-0.0605, 0.0),
            "v_v": (-0.0198, 0.0193), "v_t": (-0.0182, 0.0180),
            "a_v": (-0.5268, 0.5673), "a_t": (-0.4618, 0.3916),
            "w_mid": (-0.0556, 8.3574e-10), "v_mid": (-0.0163, 0.0165),
            "a_mid": (-0.2636, 0.2073),
        },
    },
}


@dataclass(frozen=True)
class CellNote:
    printed: str  # the cell as the extracted text has it
    note: str
    uncertain: bool  # True: the value is None or may not be what the paper meant


# The NMST max column of PT1 is printed with spaced digits: (column, as printed, the
# unit with which the text quotes the value, or None where it does not).
_SPACED_DIGITS = (
    ("v_v", "0.052 8", "m/s"), ("v_t", "0.028 6", "m/s"), ("a_v", "1.615 9", "m/s^2"),
    ("a_t", "1.272 6", "m/s^2"), ("v_mid", "0.017 3", None), ("a_mid", "0.245 7", None),
)


def _spaced_digits(printed: str, unit: str | None) -> CellNote:
    if unit is None:
        return CellNote(printed, "spaced digits (the NMST max column of PT1 is split "
                                 "throughout)", False)
    return CellNote(printed, f"spaced digits; the text quotes {printed.replace(' ', '')} "
                             f"{unit}", False)


# (scenario, model, column, stat) -> how the cell was transcribed.
TABLE_I_NOTES: dict[tuple[str, str, str, str], CellNote] = {
    ("PT1", "NSST", "w_mid", "max"): CellNote(
        "34465x10⁻¹",
        "garbled: as printed 3446.5 m, impossible; presumably 3.4465x10^-n m with the "
        "exponent lost (the PT2 cells of this row are of order 1e-9 m). Left blank.",
        True,
    ),
    ("PT1", "RNMST", "u_v", "min"): CellNote(
        "- 0.0716", "minus sign split from the number; the text quotes -0.0716 m", False
    ),
    **{("PT1", "NMST", column, "max"): _spaced_digits(printed, unit)
       for column, printed, unit in _SPACED_DIGITS},
    ("PT1", "NSST", "a_t", "max"): CellNote(
        "22.1495", "the text quotes 22.1496 m/s^2 for the same value", False
    ),
    ("PT2", "NSST", "a_v", "min"): CellNote(
        "-9.8000",
        "exactly -g: the body in free fall at t = 0 of the paper's unloaded start (23)",
        False,
    ),
}

# The row "Displacement of tire" carries the unit "(m/s)" in the paper: a misprint for m.
UNIT_MISPRINTS = {"u_t": "printed as (m/s); a displacement, so m"}


def paper_value(scenario: str, model: str, column: str, stat: str) -> float | None:
    low, high = TABLE_I[scenario][model][column]
    return low if stat == "min" else high


# Ratios and ranges the paper states in its text (section IV), for the report.
PAPER_TEXT = {
    "pt1_bridge_acc_ratio_nsst_rnmst": 4.7927,  # 1.0779 / 0.2249, section IV-A
    "pt2_bridge_acc_ratio_nsst_rnmst": 14.20308,  # 2.9443 / 0.2073, section IV-B
    "pt1_settling_time_s": 0.1,  # "initial transient response of less than 0.1 seconds"
    "fig11_stiffness_range": (8.5e7, 9.5e7),  # N/m, section IV-D
    "fig11_force_range": (-0.65e7, 0.65e7),  # N, section IV-D
    "pt1_road_range": (-0.01, 0.01),  # m, section III
    "pt2_road_range": (-0.004, 0.005),  # m, section III
}
