"""Batch runs: many models with the same solver options, in Rust, on all cores.

>>> import couplersim as cs
>>> runs = cs.simulate_many([cs.three_car_example(speed_kmh=v) for v in (5, 10, 15)], t_end=1.0)
>>> [round(r.summary["absorbed_couplers_j"] / 1e3) for r in runs]   # doctest: +SKIP
[...]

:func:`simulate_many` compiles and runs every model in the core on a pool of worker threads
(one per core by default) with the GIL released, and returns one entry per model **in input
order**: a :class:`BatchRun` when the run succeeded, a :class:`BatchError` when it did not. A
failed run (an invalid model, a run that stops early, a scenario file that cannot be read)
never stops the others.

The Python part of each run (writing its model's JSON, making its entry from the summary) is
done on the calling thread while the workers run: each model's JSON is written once a worker
is about to be free, and each entry is made as its run ends. So it overlaps the runs instead
of coming before and after them all (about 3 ms a run for the heavy collision, which on many
cores would otherwise bound the batch's speed).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from . import _core
from .model import TrainModel
from .result import Result
from .simulation import solver_options

#: What :func:`simulate_many` accepts as one model: a :class:`TrainModel`, a loaded
#: :class:`couplersim.scenario.Scenario` (its ``model`` is used), a scenario file path
#: (``str`` or ``os.PathLike``), a dict in the core's form, or the core's JSON text (a ``str``
#: starting with ``{``).
BatchModel = Union[TrainModel, Mapping[str, Any], str, "os.PathLike[str]", Any]


@dataclass
class BatchRun:
    """A run of :func:`simulate_many` that succeeded.

    * ``index`` — its position in the input
    * ``summary`` — as :attr:`couplersim.Result.summary`: the core's end figures (energy
      balance, per-interface peak force and stroke, per-car figures, ...) with the solver
      statistics under ``"solver"`` and the events under ``"events"``
    * ``result`` — the full :class:`couplersim.Result` (time series) with ``full=True``, else
      None
    """

    index: int
    summary: dict[str, Any]
    result: Result | None = None

    ok: bool = field(default=True, init=False, repr=False)

    @property
    def balance_error(self) -> float:
        """Energy balance error at the end, relative to the initial energy."""
        return float(self.summary.get("balance_error", float("nan")))


@dataclass
class BatchError:
    """A run of :func:`simulate_many` that failed.

    * ``index`` — its position in the input
    * ``error`` — the exception class name (``"ModelError"``, ``"SimulationError"``,
      ``"ScenarioError"``, ...)
    * ``message`` — the exception's message
    * ``exception`` — the exception itself (with its attributes, e.g. ``path`` of a
      :class:`~couplersim.ModelError`, ``kind`` / ``time_s`` of a
      :class:`~couplersim.SimulationError`); ``raise entry.exception`` re-raises it
    """

    index: int
    error: str
    message: str
    exception: BaseException | None = field(default=None, compare=False)

    ok: bool = field(default=False, init=False, repr=False)


BatchEntry = Union[BatchRun, BatchError]


def _resolve(model: Any) -> tuple[Any, str]:
    """The model object (for ``Result.model``) and its JSON text for the core."""
    if isinstance(model, TrainModel):
        return model, model.to_json()
    if isinstance(model, str) and model.lstrip().startswith("{"):
        return model, model
    if isinstance(model, (str, os.PathLike)):
        from .scenario import load

        sc = load(Path(model))
        return sc.model, sc.model.to_json()
    inner = getattr(model, "model", None)
    if isinstance(inner, TrainModel):  # a couplersim.scenario.Scenario (or anything with .model)
        return inner, inner.to_json()
    if isinstance(model, Mapping):
        return model, json.dumps(model, allow_nan=True)
    raise TypeError(
        "each model must be a TrainModel, a Scenario, a scenario file path, a dict in the core's "
        f"form or JSON text; got {type(model).__name__}"
    )


def _error(index: int, exc: BaseException) -> BatchError:
    return BatchError(index=index, error=type(exc).__name__, message=str(exc), exception=exc)


def simulate_many(
    models: Iterable[BatchModel],
    *,
    threads: int | None = None,
    full: bool = False,
    **options: Any,
) -> list[BatchEntry]:
    """Simulate every model in ``models`` with the same solver ``options`` and return one
    entry per model, in input order.

    ``models``: :class:`~couplersim.TrainModel` objects, :class:`couplersim.scenario.Scenario`
    objects or scenario file paths (their ``model`` is used; the scenario's own solver
    options are **not**: all runs take the ``options`` of this call), dicts in the core's form
    or its JSON text.

    ``options``: the keyword arguments of :func:`couplersim.simulate` (``solver``, ``t_end``,
    ``dt``, ``rtol``, ``atol``, ``output_dt``, ``max_steps``, ``locate_events``, ...) except
    ``progress``; the same defaults.

    ``threads``: number of worker threads (None: one per core). The runs execute in the Rust
    core with the GIL released; the result does not depend on ``threads``.

    ``full``: also return each run's full :class:`~couplersim.Result` (time series; memory
    grows with the number of runs and ``output_dt``). Without it only the summaries are
    kept, and the output samples inside the steps are not even evaluated (the heavy
    collision at a 1 ms grid costs about 40 % less). The runs are the same bit for bit either
    way (steps, energies, final state, events). The peaks (forces, accelerations,
    deflections) are then taken over the committed states, the states at each located switch
    and at each turn of a buffer inside a step, not over the output samples too: a force
    that peaks at a switch or a turn (a buffer's reversal, a tube's trigger force) comes out
    the same, one that peaks inside a step can come out lower (a spring contact, a damper at
    its highest speed; on the heavy collision at rtol 1e-3 every peak comes out as with the
    samples).

    Each entry is a :class:`BatchRun` (``summary``, and ``result`` with ``full=True``) or a
    :class:`BatchError` (``index``, ``error``, ``message``, ``exception``) for a run that
    failed: an invalid model or scenario file, a run that stopped early. A failed run never
    stops the others. Bad ``options`` (the same for all runs) raise
    :class:`~couplersim.ModelError` at once; Ctrl-C cancels the remaining runs and raises
    KeyboardInterrupt.
    """
    if "progress" in options:
        raise TypeError("simulate_many() does not take a progress callback")
    if threads is None:
        n_threads = 0
    else:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise ValueError(f"threads must be a positive integer or None (all cores), got {threads!r}")
        n_threads = threads
    opts = solver_options(**options)

    items = list(models)
    entries: list[BatchEntry | None] = [None] * len(items)
    objects: dict[int, Any] = {}

    def jobs() -> Iterator[tuple[int, str]]:
        # each model's JSON is written while the runs before it go on in the core
        for i, m in enumerate(items):
            try:
                obj, text = _resolve(m)
            except Exception as e:  # a model that cannot even be read fails alone
                entries[i] = _error(i, e)
                continue
            objects[i] = obj
            yield i, text

    def on_result(i: int, raw: dict[str, Any]) -> None:
        entries[i] = _entry(i, objects.pop(i), raw, opts, full)

    _core.simulate_many_stream(jobs(), len(items), json.dumps(opts), n_threads, bool(full), on_result)
    assert all(e is not None for e in entries), "one entry per model"
    return [e for e in entries if e is not None]


def _entry(i: int, obj: Any, raw: dict[str, Any], opts: dict[str, Any], full: bool) -> BatchEntry:
    """The entry of run i (model ``obj``) from what the core handed back."""
    if "error" in raw:
        return BatchError(index=i, error=str(raw["error"]), message=str(raw.get("message", "")), exception=raw.get("exception"))
    if full:
        result = Result(raw, model=obj, options=opts)
        return BatchRun(index=i, summary=result.summary, result=result)
    summary: dict[str, Any] = json.loads(raw["summary_json"]) or {}
    summary["solver"] = json.loads(raw["stats_json"])
    summary["events"] = json.loads(raw["events_json"])
    return BatchRun(index=i, summary=summary)


__all__ = ["simulate_many", "BatchRun", "BatchError", "BatchEntry", "BatchModel"]
