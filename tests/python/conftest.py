"""Shared fixtures of the Python tests."""

from __future__ import annotations

import pytest

import couplersim as cs


def wall_model(mass: float = 20_000.0, v0: float = 2.0, assembly: cs.model.Node | None = None) -> cs.TrainModel:
    """One car running into the rigid wall through ``assembly`` (default: a linear contact
    spring Gap(0, 2e7))."""
    return cs.TrainModel(
        cars=[cs.Car("car", mass, velocity=v0)],
        interfaces=[cs.Interface("buffer", "car", cs.WALL, assembly if assembly is not None else cs.Gap(0.0, 2e7))],
        name="into_wall",
    )


@pytest.fixture(scope="session")
def example_result() -> cs.Result:
    return cs.simulate(cs.three_car_example(), t_end=3.0)
