"""Results of a run as numpy arrays and pandas tables with named, unit-suffixed columns."""

from __future__ import annotations

import json
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd

from . import _core

CAR_QUANTITIES = ("displacement_m", "speed_mps", "acceleration_mps2", "friction_N")
INTERFACE_QUANTITIES = ("force_N", "deflection_m")
ELEMENT_QUANTITIES = ("deflection_m", "force_N", "work_J", "stored_J", "dissipated_J", "state")
ENERGY_COLUMNS = (
    "kinetic_J",
    "couplers_J",
    "car_bodies_J",
    "friction_J",
    "stored_elastic_J",
    "interfaces_J",
    "balance_error",
)

_BRANCH_NAMES: dict[int, str] = dict(_core.branch_names())
# code -> name, with index 13 for an unknown code
_STATE_LOOKUP = np.array([_BRANCH_NAMES.get(i, "unknown") for i in range(13)] + ["unknown"], dtype=object)


def _matrix(raw: dict[str, Any], key: str, n: int, width: int) -> np.ndarray:
    a = np.frombuffer(raw[key], dtype="<f8")
    return a.reshape(n, width)


class Result:
    """The outcome of :func:`couplersim.simulate`.

    Attributes (SI units; tables are pandas DataFrames indexed by ``time_s``, built on first
    access):

    * ``time`` — sample times, s (numpy array)
    * ``cars`` — columns (car, quantity) with quantities ``displacement_m``, ``speed_mps``,
      ``acceleration_mps2``, ``friction_N``
    * ``interfaces`` — columns (interface, quantity): ``force_N``, ``deflection_m``
    * ``elements`` — columns (element, quantity): ``deflection_m``, ``force_N``, ``work_J``,
      ``stored_J``, ``dissipated_J``, ``state`` (the regime name, e.g. ``"loading"``); element
      names are ``"interface/element"``
    * ``energy`` — ``kinetic_J``, ``couplers_J``, ``car_bodies_J``, ``friction_J``,
      ``stored_elastic_J``, ``interfaces_J``, ``balance_error`` (relative to the initial energy)
    * ``summary`` — end figures (dict), with the solver statistics under ``"solver"`` and the
      events under ``"events"``
    * ``events`` — table of ``time_s``, ``kind``, ``where``
    * ``plot`` — the plots of :mod:`couplersim.plots` (matplotlib figures)
    """

    def __init__(self, raw: dict[str, Any], model: Any = None, options: dict[str, Any] | None = None) -> None:
        self._raw = raw
        self.model = model
        self.options: dict[str, Any] = dict(options or {})
        self.time: np.ndarray = np.frombuffer(raw["time"], dtype="<f8")
        self.car_names: list[str] = list(raw["car_names"])
        self.interface_names: list[str] = list(raw["iface_names"])
        self.element_names: list[str] = list(raw["elem_names"])
        self.stats: dict[str, Any] = json.loads(raw["stats_json"])
        self.event_list: list[dict[str, Any]] = json.loads(raw["events_json"])
        self._summary: dict[str, Any] = json.loads(raw["summary_json"]) or {}

    # ------------------------------------------------------------------ raw arrays

    @property
    def n_samples(self) -> int:
        return int(self.time.shape[0])

    def array(self, key: str) -> np.ndarray:
        """A raw series of the core as a (samples × items) array, e.g. ``"car_v"``,
        ``"iface_force"``, ``"elem_work"``; energies (``"e_kinetic"``, ...) are 1-D."""
        n = self.n_samples
        if key.startswith("car_"):
            return _matrix(self._raw, key, n, len(self.car_names))
        if key.startswith("iface_"):
            return _matrix(self._raw, key, n, len(self.interface_names))
        if key.startswith("elem_"):
            return _matrix(self._raw, key, n, len(self.element_names))
        if key.startswith("e_"):
            return np.frombuffer(self._raw[key], dtype="<f8")
        raise KeyError(f"no series '{key}'")

    def _index(self) -> pd.Index:
        index: pd.Index = pd.Index(self.time, name="time_s")
        return index

    # ------------------------------------------------------------------ tables

    @cached_property
    def cars(self) -> pd.DataFrame:
        blocks = [self.array(k) for k in ("car_u", "car_v", "car_a", "car_friction")]
        data = {
            (car, q): blocks[qi][:, j]
            for j, car in enumerate(self.car_names)
            for qi, q in enumerate(CAR_QUANTITIES)
        }
        return self._frame(data, ("car", "quantity"))

    @cached_property
    def interfaces(self) -> pd.DataFrame:
        blocks = [self.array("iface_force"), self.array("iface_defl")]
        data = {
            (name, q): blocks[qi][:, j]
            for j, name in enumerate(self.interface_names)
            for qi, q in enumerate(INTERFACE_QUANTITIES)
        }
        return self._frame(data, ("interface", "quantity"))

    @cached_property
    def elements(self) -> pd.DataFrame:
        defl, force, work, stored, br = (
            self.array(k) for k in ("elem_defl", "elem_force", "elem_work", "elem_stored", "elem_branch")
        )
        data: dict[tuple[str, str], Any] = {}
        for j, name in enumerate(self.element_names):
            codes = br[:, j].astype(np.int64)
            state = _STATE_LOOKUP[np.where((codes >= 0) & (codes < 13), codes, 13)]
            data[(name, "deflection_m")] = defl[:, j]
            data[(name, "force_N")] = force[:, j]
            data[(name, "work_J")] = work[:, j]
            data[(name, "stored_J")] = stored[:, j]
            data[(name, "dissipated_J")] = work[:, j] - stored[:, j]
            data[(name, "state")] = state
        return self._frame(data, ("element", "quantity"))

    @cached_property
    def energy(self) -> pd.DataFrame:
        keys = ("e_kinetic", "e_couplers", "e_car_bodies", "e_friction", "e_stored", "e_interfaces", "e_balance_error")
        data = {col: self.array(k) for col, k in zip(ENERGY_COLUMNS, keys)}
        return pd.DataFrame(data, index=self._index())

    @cached_property
    def events(self) -> pd.DataFrame:
        return pd.DataFrame(
            {
                "time_s": [e["time_s"] for e in self.event_list],
                "kind": [e["kind"] for e in self.event_list],
                "where": [e["where"] for e in self.event_list],
            },
            columns=["time_s", "kind", "where"],
        )

    @cached_property
    def summary(self) -> dict[str, Any]:
        s = dict(self._summary)
        s["solver"] = self.stats
        s["events"] = self.event_list
        return s

    def _frame(self, data: dict[tuple[str, str], Any], names: tuple[str, str]) -> pd.DataFrame:
        cols = pd.MultiIndex.from_tuples(list(data), names=list(names))
        if not data:
            return pd.DataFrame(index=self._index(), columns=cols)
        df = pd.DataFrame(dict(zip(range(len(data)), data.values())), index=self._index())
        df.columns = cols
        return df

    # ------------------------------------------------------------------ plots

    @cached_property
    def plot(self) -> Any:
        """Plots of this run as matplotlib figures (:class:`couplersim.plots.PlotAccessor`):
        ``result.plot.force_stroke("A1-B1")``, ``.force_stroke_grid()``, ``.speeds()``,
        ``.energy()``, ``.interface_forces()``, ``.force_heatmap()``, ``.accelerations()``."""
        from .plots import PlotAccessor

        return PlotAccessor(self)

    # ------------------------------------------------------------------ conveniences

    @property
    def balance_error(self) -> float:
        """Energy balance error at the end, relative to the initial energy."""
        return float(self._summary.get("balance_error", float("nan")))

    def __repr__(self) -> str:
        s = self._summary
        return (
            f"<couplersim.Result {self.n_samples} samples to t = {self.time[-1]:.4g} s, "
            f"{len(self.car_names)} cars, {len(self.element_names)} elements, "
            f"balance error {s.get('balance_error', float('nan')):.2e}>"
        )
