"""couplersim: train-collision and coupler energy-absorption simulation.

Build a :class:`TrainModel` (cars, interfaces made of elements in :class:`Series` and
:class:`Parallel`, friction curves), run :func:`simulate`, and read the :class:`Result`
tables. SI units throughout; :mod:`couplersim.units` helps with engineering units.

>>> from couplersim import *
>>> from couplersim import units as u
>>> m = TrainModel(
...     cars=[Car("car", 20 * u.tonne, velocity=2.0)],
...     interfaces=[Interface("buffer", "car", "wall", Gap(0.0, 2e7))],
... )
>>> r = simulate(m, t_end=0.2)
>>> round(r.interfaces["buffer"]["force_N"].max() / u.kN)
1265
"""

from __future__ import annotations

from . import units
from ._core import __version__ as _core_version
from ._core import schema_version
from .errors import Cancelled, CouplerSimError, ModelError, SimulationError
from .examples import three_car_example
from .model import (
    WALL,
    Car,
    CarBody,
    Crush,
    DeformationTube,
    Friction,
    Gap,
    HydraulicBuffer,
    Interface,
    LinearDamper,
    LinearSpring,
    Parallel,
    QuadraticDamper,
    RubberBuffer,
    Series,
    ShearBolt,
    TrainModel,
)
from .batch import simulate_many
from .result import Result
from .simulation import simulate, solver_options, validate

__version__ = _core_version

__all__ = [
    "__version__",
    "units",
    "schema_version",
    "simulate",
    "simulate_many",
    "validate",
    "solver_options",
    "Result",
    "three_car_example",
    "CouplerSimError",
    "ModelError",
    "SimulationError",
    "Cancelled",
    "WALL",
    "TrainModel",
    "Car",
    "Friction",
    "Interface",
    "Series",
    "Parallel",
    "LinearSpring",
    "Gap",
    "Crush",
    "LinearDamper",
    "QuadraticDamper",
    "RubberBuffer",
    "HydraulicBuffer",
    "DeformationTube",
    "ShearBolt",
    "CarBody",
]
