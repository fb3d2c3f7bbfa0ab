"""Scenario files (TOML) and component libraries; the format is docs/scenario-format.md.

>>> from couplersim.scenario import load, dump
>>> sc = load("scenarios/paper/heavy_collision_25kmh.toml")     # doctest: +SKIP
>>> r = couplersim.simulate(sc.model, **sc.options)             # doctest: +SKIP
>>> dump(sc, "explicit.toml")        # the explicit form; load() reads it back to sc.model  # doctest: +SKIP

* :func:`load` / :func:`loads` read the *consist form* (trains of library car types and
  couplers) or the *explicit form* (cars and interfaces, elements inline or from the library)
  into a :class:`Scenario`: ``model`` (a :class:`couplersim.TrainModel`, SI units) and
  ``options`` (keyword arguments of :func:`couplersim.simulate`).
* :func:`dump` / :func:`dumps` write any model (or scenario) in the explicit form, exactly:
  ``load(dump(m)).model == m``.
* :func:`schema` is the JSON Schema of scenario and library item files.
* Bad input raises :class:`ScenarioError` (file, key, line, value, expected, valid names with
  close matches); implausible values are listed in ``Scenario.warnings``.
"""

from __future__ import annotations

from ._dump import dump, dumps, to_document
from ._errors import ScenarioError
from ._library import LIBRARY_ENV, CarType, Library, reference_library_path
from ._load import CONTACT_STIFFNESS, SCHEMA_VERSION, TEST_MASS, Scenario, load, loads
from ._schema import schema

__all__ = [
    "load",
    "loads",
    "dump",
    "dumps",
    "to_document",
    "schema",
    "Scenario",
    "ScenarioError",
    "Library",
    "CarType",
    "reference_library_path",
    "LIBRARY_ENV",
    "SCHEMA_VERSION",
    "CONTACT_STIFFNESS",
    "TEST_MASS",
]
