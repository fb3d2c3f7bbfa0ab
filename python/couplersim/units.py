"""Unit factors to SI. Multiply to convert into SI, divide to convert out of it::

    mass = 45 * units.tonne          # kg
    v0 = 10 * units.kmh              # m/s
    f_kN = force_N / units.kN
"""

from __future__ import annotations

import math
from decimal import Decimal

# speed
kmh: float = 1.0 / 3.6  #: 1 km/h in m/s
mps: float = 1.0
# mass
kg: float = 1.0
tonne: float = 1000.0  #: 1 t in kg
t: float = tonne
# length
m: float = 1.0
mm: float = 1e-3
cm: float = 1e-2
# force
N: float = 1.0
kN: float = 1e3
MN: float = 1e6
# stiffness / damping
N_per_m: float = 1.0
kN_per_mm: float = 1e6  #: 1 kN/mm in N/m
MN_per_m: float = 1e6
# energy
J: float = 1.0
kJ: float = 1e3
MJ: float = 1e6
# time
s: float = 1.0
ms: float = 1e-3
# acceleration
g: float = 9.81  #: standard gravity used by the model default, m/s²


def to_kmh(v_mps: float) -> float:
    """m/s → km/h."""
    return v_mps / kmh


def to_kN(f_n: float) -> float:
    """N → kN."""
    return f_n / kN


def to_kJ(e_j: float) -> float:
    """J → kJ."""
    return e_j / kJ


def to_mm(x_m: float) -> float:
    """m → mm."""
    return x_m / mm


# --------------------------------------------------------------------------- unit-suffixed keys
#
# Scenario files and CSV headers name the unit of every dimensional value in the key:
# ``mass_t``, ``speed_kmh``, ``k_eq_kN_per_mm``, ``deflection_mm``. The tables below are the
# accepted suffixes per quantity with their conversion to SI as (multiplier, divisor):
# ``si = value * multiplier / divisor``, computed in decimal from the value as written and
# rounded once (``47.1234 t`` -> ``47123.4 kg``); SI suffixes leave the value unchanged.

#: quantity -> {suffix: (multiplier, divisor)}; the first suffix of each quantity is the
#: engineering unit, the SI one is :data:`SI_SUFFIX`.
QUANTITY_UNITS: dict[str, dict[str, tuple[float, float]]] = {
    "mass": {"t": (1000.0, 1.0), "kg": (1.0, 1.0)},
    "speed": {"kmh": (1.0, 3.6), "mps": (1.0, 1.0)},
    "length": {"mm": (1.0, 1000.0), "m": (1.0, 1.0)},
    "force": {"kN": (1000.0, 1.0), "N": (1.0, 1.0)},
    "stiffness": {"kN_per_mm": (1e6, 1.0), "N_per_m": (1.0, 1.0)},
    "damping": {"kN_s_per_m": (1000.0, 1.0), "N_s_per_m": (1.0, 1.0)},
    "damping2": {"kN_s2_per_m2": (1000.0, 1.0), "N_s2_per_m2": (1.0, 1.0)},
    "time": {"s": (1.0, 1.0), "ms": (1.0, 1000.0)},
    "acceleration": {"mps2": (1.0, 1.0)},
}

#: The SI suffix of each quantity (what :mod:`couplersim.scenario` writes).
SI_SUFFIX: dict[str, str] = {
    "mass": "kg",
    "speed": "mps",
    "length": "m",
    "force": "N",
    "stiffness": "N_per_m",
    "damping": "N_s_per_m",
    "damping2": "N_s2_per_m2",
    "time": "s",
    "acceleration": "mps2",
}

#: Human names of the quantities, for messages.
QUANTITY_NAMES: dict[str, str] = {
    "mass": "mass",
    "speed": "speed",
    "length": "length",
    "force": "force",
    "stiffness": "stiffness",
    "damping": "linear damping",
    "damping2": "quadratic damping",
    "time": "time",
    "acceleration": "acceleration",
}

#: suffix -> quantity, for every accepted suffix (the suffixes are unique across quantities).
SUFFIX_QUANTITY: dict[str, str] = {sfx: q for q, table in QUANTITY_UNITS.items() for sfx in table}

# longest first, so that "k_eq_N_per_m" ends in "N_per_m" and not in "m"
_SUFFIXES_LONGEST_FIRST: tuple[str, ...] = tuple(sorted(SUFFIX_QUANTITY, key=len, reverse=True))


def split_unit(key: str) -> tuple[str, str, str] | None:
    """Split a unit-suffixed key into ``(base, suffix, quantity)``:
    ``split_unit("k_eq_kN_per_mm") == ("k_eq", "kN_per_mm", "stiffness")``. None when the key
    ends in no known unit suffix (``"mu"``, ``"method"``)."""
    for sfx in _SUFFIXES_LONGEST_FIRST:
        if key.endswith("_" + sfx) and len(key) > len(sfx) + 1:
            return key[: -len(sfx) - 1], sfx, SUFFIX_QUANTITY[sfx]
    return None


def unit_keys(base: str, quantity: str) -> list[str]:
    """The keys accepted for ``base`` of ``quantity``: ``unit_keys("mass", "mass") ==
    ["mass_t", "mass_kg"]``."""
    return [f"{base}_{sfx}" for sfx in QUANTITY_UNITS[quantity]]


def _scale(value: float, mul: float, div: float) -> float:
    v = float(value)
    if (mul == 1.0 and div == 1.0) or not math.isfinite(v):
        return v * mul / div
    # in decimal, from the shortest repr (what was written: 47.1234 t -> 47123.4 kg, not
    # 47123.399999999994), then rounded once to the nearest float
    d = Decimal(repr(v)) * Decimal(repr(mul)) / Decimal(repr(div))
    return float(d)


def to_si(value: float, suffix: str) -> float:
    """``value`` given in the unit ``suffix`` (``"kN"``, ``"mm"``, ``"kmh"`` ...) in SI:
    ``to_si(47.1234, "t") == 47123.4``, ``to_si(25, "kmh") == 25 / 3.6``. Exact for SI
    suffixes; for the others the decimal value as written, rounded once to a float."""
    mul, div = QUANTITY_UNITS[SUFFIX_QUANTITY[suffix]][suffix]
    return _scale(value, mul, div)


def from_si(value: float, suffix: str) -> float:
    """``value`` in SI expressed in the unit ``suffix`` (the inverse of :func:`to_si`)."""
    mul, div = QUANTITY_UNITS[SUFFIX_QUANTITY[suffix]][suffix]
    return _scale(value, div, mul)
