"""The ``simulate`` entry point."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any, Literal

from . import _core
from .model import TrainModel
from .result import Result

Solver = Literal["dopri5", "rk4"]

#: Called now and then with the simulated time (s); return False to cancel the run.
ProgressCallback = Callable[[float], "bool | None"]


def _model_json(model: TrainModel | Mapping[str, Any] | str) -> str:
    if isinstance(model, TrainModel):
        return model.to_json()
    if isinstance(model, str):
        return model
    if isinstance(model, Mapping):
        return json.dumps(model)
    raise TypeError(f"model must be a TrainModel, a dict in the core's form or JSON text, got {type(model).__name__}")


def solver_options(
    *,
    solver: Solver = "dopri5",
    t_end: float = 1.0,
    dt: float = 1e-4,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    output_dt: float | None = 1e-3,
    max_steps: int = 50_000_000,
    locate_events: bool = True,
    locate_kinks: bool = True,
    kink_min_change: float | None = None,
    event_tol: float = 1e-7,
    h_max: float = 5e-3,
    h_min: float = 1e-12,
    h_init: float | None = None,
) -> dict[str, Any]:
    """The core's ``Options`` in its serde form (see :func:`simulate` for the meaning)."""
    if solver not in ("dopri5", "rk4"):
        from .errors import model_error

        raise model_error("solver.method", f"unknown solver {solver!r}; expected 'dopri5' or 'rk4'")
    return {
        "method": solver,
        "t_end": float(t_end),
        "dt": float(dt),
        "rtol": float(rtol),
        "atol": float(atol),
        "h_init": None if h_init is None else float(h_init),
        "h_max": float(h_max),
        "h_min": float(h_min),
        "max_steps": int(max_steps),
        "output_dt": None if output_dt is None else float(output_dt),
        "locate_events": bool(locate_events),
        "locate_kinks": bool(locate_kinks),
        "kink_min_change": None if kink_min_change is None else float(kink_min_change),
        "event_tol": float(event_tol),
    }


def simulate(
    model: TrainModel | Mapping[str, Any] | str,
    *,
    solver: Solver = "dopri5",
    t_end: float = 1.0,
    dt: float = 1e-4,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    output_dt: float | None = 1e-3,
    max_steps: int = 50_000_000,
    locate_events: bool = True,
    locate_kinks: bool = True,
    kink_min_change: float | None = None,
    event_tol: float = 1e-7,
    h_max: float = 5e-3,
    h_min: float = 1e-12,
    h_init: float | None = None,
    progress: ProgressCallback | None = None,
) -> Result:
    """Simulate ``model`` from t = 0 to ``t_end`` (s).

    ``solver``: ``"dopri5"`` (adaptive Dormand–Prince 5(4) with ``rtol``/``atol``, steps up to
    ``h_max``) or ``"rk4"`` (classical Runge–Kutta, fixed step ``dt``). ``output_dt``: sampling
    interval of the results (None: every accepted step). ``locate_events``: shorten steps to
    land on regime switches (to ``event_tol`` s, at least 1e-4 of the step); ``locate_kinks``:
    also on the kinks of tabulated curves, the knots where the slope changes by more than
    ``kink_min_change`` (relative to the steeper side; 0: every knot; None: √rtol up to 0.05
    for dopri5, 0.05 for rk4), for more accurate element energies at the cost of more steps.
    ``max_steps``: budget of step attempts.
    ``progress(t_s)`` is called now and then with the simulated time; returning False cancels
    the run (:class:`~couplersim.Cancelled`).

    The computation runs with the GIL released, so other Python threads keep running. On a
    machine of more than one core the output samples inside the steps are evaluated on a
    second thread while the steps go on (the same result bit for bit).

    Raises :class:`~couplersim.ModelError` for invalid input and
    :class:`~couplersim.SimulationError` when the run stops early.
    """
    opts = solver_options(
        solver=solver,
        t_end=t_end,
        dt=dt,
        rtol=rtol,
        atol=atol,
        output_dt=output_dt,
        max_steps=max_steps,
        locate_events=locate_events,
        locate_kinks=locate_kinks,
        kink_min_change=kink_min_change,
        event_tol=event_tol,
        h_max=h_max,
        h_min=h_min,
        h_init=h_init,
    )
    raw = _core.simulate_json(_model_json(model), json.dumps(opts), progress)
    return Result(raw, model=model, options=opts)


def validate(model: TrainModel | Mapping[str, Any] | str) -> None:
    """Check ``model`` in the core without running it; raises :class:`~couplersim.ModelError`."""
    _core.validate_json(_model_json(model))
