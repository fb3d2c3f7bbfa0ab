"""Unit factors to SI. Multiply to convert into SI, divide to convert out of it::

    mass = 45 * units.tonne          # kg
    v0 = 10 * units.kmh              # m/s
    f_kN = force_N / units.kN
"""

from __future__ import annotations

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
