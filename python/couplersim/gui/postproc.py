"""Post-processing data for the GUI's charts and tables, read from a run's results folder:
time series (decimated to a few thousand points), force–stroke of an interface with the
characteristic curves of its elements, the energy and assessment tables of the report and the
comparison of two runs (the numbers of :mod:`couplersim.compare`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import report
from ..compare import FIGURES, comparison_data
from ..plots import RunData, characteristic
from .scenarios import BadRequest

MAX_POINTS = 2500


def _num(v: Any) -> Any:
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def pick(n: int, max_points: int = MAX_POINTS, keep: list[int] | None = None) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread samples of ``n`` (the first and last
    always, and the samples in ``keep`` such as peaks)."""
    if n <= max_points:
        return np.arange(n)
    idx = np.linspace(0, n - 1, max_points).round().astype(int)
    if keep:
        idx = np.concatenate([idx, np.asarray(keep, dtype=int)])
    return np.unique(idx)


def _arr(a: Any, idx: np.ndarray) -> list[Any]:
    x = np.asarray(a, dtype=float)[idx]
    return [None if not math.isfinite(v) else float(v) for v in x]


def table_json(t: report.Table) -> dict[str, Any]:
    rows = [[_num(v) for v in r] for r in t.rows]
    return {
        "id": t.id,
        "title": t.title,
        "columns": t.columns,
        "rows": rows,
        "cells": [[t.cell(i, j) for j in range(len(t.columns))] for i in range(len(t.rows))],
        "flags": list(t.flags) if t.flags else [False] * len(t.rows),
        "note": t.note,
    }


def load(folder: Path, label: str | None = None) -> RunData:
    try:
        return RunData.from_folder(folder, label=label)
    except FileNotFoundError as e:
        raise BadRequest(404, str(e)) from None


def results(folder: Path) -> dict[str, Any]:
    """Summary, tables (energy in the paper's form, assessment, solver, events) and the names
    the page's choosers offer."""
    d = load(folder)
    s = d.summary
    tables = [report.energy_table(s)]
    if s.get("assessment"):
        tables += report.assessment_tables(s)
    tables += [report.solver_table(s), report.events_table(s)]
    return {
        "summary": s,
        "tables": [table_json(t) for t in tables],
        "interfaces": d.interface_names,
        "cars": d.car_names,
        "trains": d.trains(),
        "events": s.get("events", [])[:1000],
        "warnings": s.get("warnings", []),
    }


def series(folder: Path, max_points: int = MAX_POINTS) -> dict[str, Any]:
    """Car speeds (km/h), the energy balance (kJ) and the interface forces (kN) over time."""
    d = load(folder)
    sp = d.wide("cars", "car", "speed_kmh")
    idx = pick(len(sp.index), max_points)
    t = _arr(sp.index.to_numpy(), idx)
    trains = d.trains()
    car_train = {c: tr for tr, cars in trains.items() for c in cars}
    speeds = [{"name": c, "train": car_train.get(c, ""), "y": _arr(sp[c].to_numpy(), idx)} for c in sp.columns]
    en = d.energy.set_index("time_s") if "time_s" in d.energy.columns else d.energy
    eidx = pick(len(en.index), max_points)
    energy = {
        "t": _arr(en.index.to_numpy(), eidx),
        "series": [{"name": c, "y": _arr(en[c].to_numpy(), eidx)} for c in en.columns if c.endswith("_kJ")],
        "balance_error": _arr(en["balance_error"].to_numpy(), eidx) if "balance_error" in en.columns else None,
    }
    fo = d.wide("interfaces", "interface", "force_kN")
    fidx = pick(len(fo.index), max_points)
    forces = {"t": _arr(fo.index.to_numpy(), fidx), "series": [{"name": c, "y": _arr(fo[c].to_numpy(), fidx)} for c in fo.columns]}
    return {"speeds": {"t": t, "series": speeds}, "energy": energy, "forces": forces}


def force_stroke(folder: Path, interface: str, max_points: int = MAX_POINTS) -> dict[str, Any]:
    """Force over stroke of ``interface`` and of each of its elements (over its own
    deflection), with the elements' characteristic curves (:func:`couplersim.plots.characteristic`)."""
    d = load(folder)
    if interface not in d.interface_names:
        raise BadRequest(404, f"unknown interface '{interface}'", names=d.interface_names)
    st = d.wide("interfaces", "interface", "stroke_mm")[interface].to_numpy()
    fo = d.wide("interfaces", "interface", "force_kN")[interface].to_numpy()
    idx = pick(len(st), max_points, keep=[int(np.nanargmax(np.abs(fo)))] if len(fo) else None)
    defl = d.element_frame(interface, "deflection_mm")
    ef = d.element_frame(interface, "force_kN")
    kinds = d.element_kinds()
    models = {m.get("name"): m for m in d.element_models(interface)}
    elements = []
    for name in defl.columns:
        x = defl[name].to_numpy()
        eidx = pick(len(x), max_points, keep=[int(np.nanargmax(np.abs(x)))] if len(x) else None)
        m = models.get(name)
        curves = []
        if m is not None:
            xmax = float(np.nanmax(np.abs(x))) if len(x) else None
            curves = [{"label": c.label, "x": _arr(c.x_mm, np.arange(len(c.x_mm))), "y": _arr(c.f_kN, np.arange(len(c.f_kN)))}
                      for c in characteristic(m, x_max_mm=xmax)]
            if (m.get("model") or {}).get("kind") == "hydraulic_buffer":
                curves = curves[:5]
        elements.append({
            "name": name,
            "kind": kinds.get((interface, name), ("", ""))[0],
            "x": _arr(x, eidx),
            "y": _arr(ef[name].to_numpy(), eidx),
            "characteristic": curves,
        })
    return {"interface": interface, "stroke_mm": _arr(st, idx), "force_kN": _arr(fo, idx), "elements": elements}


def compare(folders: list[tuple[str, Path]], max_points: int = MAX_POINTS) -> dict[str, Any]:
    """Two (or more) runs: the figures of :func:`couplersim.compare.comparison_data` with the
    differences from the first, and their speeds and energies for overlays."""
    runs = [load(f, label=label) for label, f in folders]
    cmp = comparison_data(runs)
    labels = {k: (lab, spec) for k, lab, spec in FIGURES}
    rows = []
    for key, (lab, spec) in labels.items():
        vals = [_num(r["figures"].get(key)) for r in cmp["runs"]]
        diff = cmp["runs"][-1]["difference_from_first"][key]
        rows.append({"key": key, "label": lab, "format": spec, "values": vals,
                     "difference": _num(diff.get("abs")), "difference_percent": _num(diff.get("percent"))})
    overlays = []
    for label, f in folders:
        s = series(f, max_points=max_points // 2)
        overlays.append({"label": label, "speeds": s["speeds"], "energy": s["energy"]})
    return {"reference": cmp["reference"], "labels": [r["label"] for r in cmp["runs"]], "figures": rows,
            "interfaces": _clean(cmp["interfaces"]), "overlays": overlays}


def _clean(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return _num(v)
