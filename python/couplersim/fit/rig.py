"""Simulating a rig test: a test mass towed into the fixed rig wall through a component.

The layout is the scenario format's ``mass_to_rig`` (a contact gap of 5000 kN/mm, then the
component's parts); used to make synthetic records and to validate fitted components.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Car, Gap, Interface, Node, Series, TrainModel, WALL
from ..scenario import CONTACT_STIFFNESS, TEST_MASS
from ..simulation import simulate


@dataclass
class RigRun:
    """A simulated rig test, SI: time (0 at the impact), force at the wall, the component's
    stroke (its deflection: the contact's is taken off), the test mass's speed."""

    time: np.ndarray
    force: np.ndarray
    stroke: np.ndarray
    speed: np.ndarray
    summary: dict


def rig_model(component: Node, mass: float, speed: float, clearance: float = 0.0) -> TrainModel:
    parts = list(component.members) if isinstance(component, Series) else [component]
    return TrainModel(
        cars=[Car(TEST_MASS, mass, velocity=speed)],
        interfaces=[Interface(f"{TEST_MASS}-wall", TEST_MASS, WALL, Series(Gap(clearance, CONTACT_STIFFNESS, name="contact"), *parts))],
        name="rig",
    )


def run_rig(component: Node, mass: float, speed: float, duration: float, *, pre_impact: float = 0.0,
            output_dt: float = 1e-4, rtol: float = 1e-8) -> RigRun:
    """Simulate the test for ``duration`` s after the impact (and ``pre_impact`` s before it,
    the mass approaching the open contact). Time is 0 at the impact."""
    model = rig_model(component, mass, speed, clearance=speed * pre_impact)
    r = simulate(model, t_end=pre_impact + duration, output_dt=output_dt, rtol=rtol, atol=1e-11)
    iface = r.interfaces[f"{TEST_MASS}-wall"]
    contact = r.elements[f"{TEST_MASS}-wall/contact"]
    t = np.asarray(r.time, dtype=float) - pre_impact
    stroke = np.asarray(iface["deflection_m"], dtype=float) - np.asarray(contact["deflection_m"], dtype=float)
    return RigRun(t, np.asarray(iface["force_N"], dtype=float), stroke,
                  np.asarray(r.cars[TEST_MASS]["speed_mps"], dtype=float), r.summary)


__all__ = ["RigRun", "rig_model", "run_rig"]
