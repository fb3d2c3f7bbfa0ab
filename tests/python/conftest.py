"""Shared fixtures of the Python tests."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any, Callable

import pytest

import couplersim as cs


def interrupted_within(seconds: float, run: Callable[[], Any], delay: float = 0.3) -> None:
    """Send this process SIGINT ``delay`` s into ``run()`` (a long run) and check that it
    raises KeyboardInterrupt within ``seconds``."""
    with _sigint_after(delay):
        t0 = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            run()
    assert time.perf_counter() - t0 < seconds


@contextlib.contextmanager
def _sigint_after(delay: float) -> Iterator[None]:
    timer = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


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
