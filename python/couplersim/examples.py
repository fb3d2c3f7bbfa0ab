"""Built-in example models.

The component data here are **illustrative**: plausible orders of magnitude for 45 t freight
or passenger cars with side buffers / a central coupler, not data of any real product. Use
them to learn the API and to check an installation, not for design decisions.
"""

from __future__ import annotations

from . import units as u
from .model import (
    Car,
    CarBody,
    DeformationTube,
    Friction,
    Gap,
    HydraulicBuffer,
    Interface,
    RubberBuffer,
    Series,
    TrainModel,
)


def rubber_buffer(name: str = "rubber") -> RubberBuffer:
    """Rubber draft gear / buffer: ~1000 kN at 100 mm on loading, stiffening to 1600 kN at its
    120 mm stroke, with a much lower unloading curve (the loop between them, about half of the
    energy taken on loading, is dissipated). Solid beyond the stroke. Illustrative numbers."""
    return RubberBuffer(
        deflection=[0.0, 20 * u.mm, 40 * u.mm, 60 * u.mm, 80 * u.mm, 100 * u.mm, 120 * u.mm],
        loading=[0.0, 100 * u.kN, 220 * u.kN, 380 * u.kN, 620 * u.kN, 1000 * u.kN, 1600 * u.kN],
        unloading=[0.0, 40 * u.kN, 100 * u.kN, 190 * u.kN, 330 * u.kN, 560 * u.kN, 950 * u.kN],
        k_eq=60 * u.kN_per_mm,  # slope of the neutral line between the curves after a reversal
        k_solid=500 * u.kN_per_mm,  # solid block beyond the stroke
        k_tension=20 * u.kN_per_mm,  # draft (tension) side
        name=name,
    )


def deformation_tube(name: str = "tube") -> DeformationTube:
    """Deformation tube behind the draft gear: triggers at 1800 kN (above what the rubber takes
    in normal service), then a 1400–1500 kN plateau over 200 mm (~290 kJ). Illustrative."""
    return DeformationTube(
        k=400 * u.kN_per_mm,
        trigger_force=1800 * u.kN,
        plateau_stroke=[0.0, 100 * u.mm, 200 * u.mm],
        plateau_force=[1400 * u.kN, 1450 * u.kN, 1500 * u.kN],
        name=name,
    )


def hydraulic_buffer(name: str = "hydraulic") -> HydraulicBuffer:
    """Hydraulic crash buffer: 300 mm stroke; at rest a 60 kN preload rising to 200 kN at full
    stroke (gas spring); when stroking an orifice force of 600 kN/(m/s)² · v² on top.
    Illustrative numbers."""
    stroke = [0.0, 100 * u.mm, 200 * u.mm, 300 * u.mm]
    velocity = [0.0, 0.5, 1.0, 2.0, 3.0, 4.0]  # m/s
    static = [60 * u.kN, 90 * u.kN, 130 * u.kN, 200 * u.kN]
    c = 600 * u.kN  # N per (m/s)²
    force = [[f0 + c * v * v for f0 in static] for v in velocity]
    return HydraulicBuffer(
        stroke=stroke,
        velocity=velocity,
        force=force,
        return_damping=50 * u.kN,  # N·s/m on the return stroke
        extrapolation="quadratic",
        name=name,
    )


def car_end(name: str) -> CarBody:
    """Car-body end structure: stiff up to 2500 kN (above the tube), then collapsing at
    2500–2800 kN. Illustrative numbers."""
    return CarBody(
        crush=[0.0, 5 * u.mm, 100 * u.mm, 500 * u.mm],
        force=[0.0, 2500 * u.kN, 2600 * u.kN, 2800 * u.kN],
        name=name,
    )


def three_car_example(speed_kmh: float = 10.0, car_mass_t: float = 45.0) -> TrainModel:
    """A moving 3-car train (A1–A3, ``speed_kmh``) runs into a standing, braked 3-car train
    (B1–B3). Cars of ``car_mass_t`` tonnes.

    Track coordinate positive in the moving direction; car order from the rear: A1, A2, A3
    (front of the moving train), then B1 (struck end), B2, B3.

    * Couplings within a train: ``Series(rubber buffer, deformation tube)``.
    * Collision interface A3→B1: ``Series(contact gap 0 mm, rubber A, hydraulic buffer,
      rubber B, car end A3, car end B1)``.
    * Friction of the braked train: µ ≈ 0.15, nearly constant in speed.

    The force levels are staged as in a crashworthy design: rubber and hydraulic buffers take
    a 10 km/h impact; the tubes (1800 kN) and car bodies (2500 kN) only act at higher speeds.
    After the impact the unbraked train A pushes the braked train B until both stop (~2 s).

    All component data are illustrative (see the module docstring).
    """
    v0 = speed_kmh * u.kmh
    mass = car_mass_t * u.tonne
    cars = [Car(f"A{i}", mass, velocity=v0, train="A") for i in (1, 2, 3)]
    cars += [Car(f"B{i}", mass, velocity=0.0, braked=True, friction="brake", train="B") for i in (1, 2, 3)]

    def coupling(rear: str, front: str) -> Interface:
        return Interface(f"{rear}-{front}", rear, front, Series(rubber_buffer(), deformation_tube()))

    collision = Interface(
        "A3-B1",
        "A3",
        "B1",
        Series(
            Gap(0.0, 1e9, name="contact"),
            rubber_buffer("rubber_A3"),
            hydraulic_buffer("hydraulic"),
            rubber_buffer("rubber_B1"),
            car_end("end_A3"),
            car_end("end_B1"),
        ),
    )
    interfaces = [coupling("A1", "A2"), coupling("A2", "A3"), collision, coupling("B1", "B2"), coupling("B2", "B3")]
    friction = {"brake": Friction(speed=[0.0, 1.0, 5.0, 20.0], mu=[0.15, 0.15, 0.14, 0.12], static_mu=0.16)}
    return TrainModel(cars=cars, interfaces=interfaces, friction=friction, name="three_car_example")


__all__ = ["three_car_example", "rubber_buffer", "deformation_tube", "hydraulic_buffer", "car_end"]
