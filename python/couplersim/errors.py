"""Exceptions raised by couplersim.

All are defined by the compiled core binding and re-exported here:

* :class:`CouplerSimError` — base class of all of them.
* :class:`ModelError` — the model or the solver options are invalid. ``path`` names the
  offending item (``"cars[0].mass"``, ``"interfaces[2].assembly.series[1][buffer].loading"``,
  ``"solver.t_end"``), ``reason`` says what was expected (with "did you mean" hints for names).
* :class:`SimulationError` — the run stopped early. ``kind`` (``"non_finite"``,
  ``"step_underflow"``, ``"too_many_steps"``, ``"no_convergence"``), ``time_s`` and
  ``location`` (the car or element concerned, None where not known).
* :class:`Cancelled` — the progress callback returned False. ``time_s`` is when.
"""

from __future__ import annotations

from ._core import Cancelled, CouplerSimError, ModelError, SimulationError


def model_error(path: str, reason: str) -> ModelError:
    """A :class:`ModelError` raised on the Python side, shaped like the core's."""
    e = ModelError(f"invalid model at {path}: {reason}")
    e.path = path
    e.reason = reason
    return e


__all__ = ["CouplerSimError", "ModelError", "SimulationError", "Cancelled", "model_error"]
