"""Plots of a run: coupler force–stroke with the component characteristics, car speeds, the
energy balance, interface forces (lines and a heatmap) and car accelerations.

One code path for both sources: every plot function takes a :class:`RunData` — the tables of
the results folder (engineering units: kN, mm, km/h, kJ; tidy long form, see
:mod:`couplersim.results`), its ``summary.json`` content and the model in the core's JSON form.
:meth:`RunData.from_folder` reads them from a results folder, :meth:`RunData.from_result` builds
the same tables from an in-memory :class:`~couplersim.Result` (``result.plot`` does this for
you). Functions return :class:`matplotlib.figure.Figure` objects made without pyplot (no global
state; they render with the Agg canvas when saved, and display in notebooks).

>>> fig = result.plot.force_stroke("A1-B1")        # doctest: +SKIP
>>> fig.savefig("a1_b1.svg")                        # PNG, PDF or SVG by extension
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .assessment import DEFAULT_DECEL_LIMIT_G, G, wide_arrays

#: at most this many per-interface force–stroke figures in a report (the highest peak forces)
MAX_INTERFACE_FIGURES = 40
#: above this many interfaces the interface-force plot shows a heatmap only
MAX_FORCE_LINES = 24

_KIND_LABELS = {
    "rubber_buffer": "rubber buffers",
    "hydraulic_buffer": "hydraulic buffers",
    "deformation_tube": "deformation tubes",
    "shear_bolt": "shear bolts",
    "car_body": "car bodies",
    "gap": "contacts (gaps)",
    "crush": "crush elements",
    "linear_spring": "springs",
    "linear_damper": "linear dampers",
    "quadratic_damper": "quadratic dampers",
}
_KIND_COLORS = {
    "rubber_buffer": "#1f77b4",
    "hydraulic_buffer": "#17becf",
    "deformation_tube": "#ff7f0e",
    "shear_bolt": "#9467bd",
    "gap": "#bcbd22",
    "crush": "#8c564b",
    "linear_spring": "#7f7f7f",
    "linear_damper": "#e377c2",
    "quadratic_damper": "#e377c2",
}
_CAR_BODY_COLOR = "#d62728"
_FRICTION_COLOR = "#2ca02c"
_KINETIC_COLOR = "#aec7e8"
_TRAIN_CMAPS = ("Blues", "Reds", "Greens", "Purples", "Oranges", "Greys")


def kind_label(kind: str) -> str:
    return _KIND_LABELS.get(kind, kind.replace("_", " "))


# --------------------------------------------------------------------------- data


@dataclass
class RunData:
    """What the plots (and the report) read: the results-folder tables, the summary and the
    model. Build it with :meth:`from_folder` or :meth:`from_result`."""

    summary: dict[str, Any]
    cars: pd.DataFrame
    interfaces: pd.DataFrame
    elements: pd.DataFrame
    energy: pd.DataFrame
    events: pd.DataFrame
    model: dict[str, Any] | None = None
    label: str = ""
    folder: Path | None = None
    _wide: dict[tuple[str, str, str], pd.DataFrame] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_folder(cls, folder: str | Path, label: str | None = None) -> RunData:
        """Read a results folder written by ``couplersim run`` (Parquet where present, else
        CSV)."""
        folder = Path(folder)
        summary_path = folder / "summary.json"
        if not summary_path.is_file():
            raise FileNotFoundError(f"'{folder}' is not a results folder (no summary.json)")
        summary = json.loads(summary_path.read_text(encoding="utf-8"))

        def table(stem: str) -> pd.DataFrame:
            pq, csv = folder / f"{stem}.parquet", folder / f"{stem}.csv"
            if pq.is_file():
                return pd.read_parquet(pq)
            if csv.is_file():
                return pd.read_csv(csv, keep_default_na=False, na_values=[""])
            raise FileNotFoundError(f"results folder '{folder}' has no {stem}.parquet or {stem}.csv")

        ev_path = folder / "events.csv"
        events = pd.read_csv(ev_path, keep_default_na=False) if ev_path.is_file() and ev_path.stat().st_size else None
        if events is None or not len(events.columns):
            events = pd.DataFrame(summary.get("events", []), columns=["time_s", "kind", "where"])
        model_path = folder / "model.json"
        model = json.loads(model_path.read_text(encoding="utf-8")) if model_path.is_file() else None
        return cls(
            summary=summary,
            cars=table("cars"),
            interfaces=table("interfaces"),
            elements=table("elements"),
            energy=table("energy"),
            events=events,
            model=model,
            label=label or folder.name,
            folder=folder,
        )

    @classmethod
    def from_tables(
        cls,
        summary: dict[str, Any],
        tables: Mapping[str, pd.DataFrame],
        events: pd.DataFrame,
        model: Any = None,
        label: str = "",
        folder: Path | None = None,
    ) -> RunData:
        if model is not None and not isinstance(model, Mapping):
            model = model.to_dict() if hasattr(model, "to_dict") else None
        return cls(
            summary=summary,
            cars=tables["cars"],
            interfaces=tables["interfaces"],
            elements=tables["elements"],
            energy=tables["energy"],
            events=events,
            model=dict(model) if model is not None else None,
            label=label,
            folder=folder,
        )

    @classmethod
    def from_result(cls, result: Any, scenario: Any = None, decel_limit_g: float = DEFAULT_DECEL_LIMIT_G) -> RunData:
        """The same tables and summary (with its ``assessment``) as the results folder of
        ``result`` would hold."""
        from . import results as R

        tabs = R.tables(result)
        summary = R.build_summary(result, scenario, tables=tabs, decel_limit_g=decel_limit_g)
        return cls.from_tables(summary, tabs, result.events, result.model, label=summary["scenario"]["name"])

    # ------------------------------------------------------------------ access

    @property
    def title(self) -> str:
        sc = self.summary.get("scenario", {})
        return str(sc.get("title") or sc.get("name") or self.label)

    @property
    def car_names(self) -> list[str]:
        return [c["name"] for c in self.summary.get("cars", [])] or list(pd.unique(self.cars["car"]))

    @property
    def interface_names(self) -> list[str]:
        return [i["name"] for i in self.summary.get("interfaces", [])] or list(pd.unique(self.interfaces["interface"]))

    def trains(self) -> dict[str, list[str]]:
        """Car names by train, in the summary's order."""
        out: dict[str, list[str]] = {}
        for c in self.summary.get("cars", []):
            out.setdefault(c.get("train") or "", []).append(c["name"])
        return out

    def wide(self, table: str, item: str, value: str) -> pd.DataFrame:
        """A (time × item) frame of ``value`` from a long table (``"cars"``, ``"car"``,
        ``"speed_kmh"``), items in their order of appearance."""
        key = (table, item, value)
        if key not in self._wide:
            names, time, vals = wide_arrays(getattr(self, table), item, value)
            self._wide[key] = pd.DataFrame(vals, index=pd.Index(time, name="time_s"), columns=names)
        return self._wide[key]

    def element_frame(self, interface: str, value: str) -> pd.DataFrame:
        """(time × element) frame of ``value`` for the elements of ``interface`` (short names)."""
        el = self.elements
        names, time, vals = wide_arrays(el[el["interface"] == interface], "element", value)
        return pd.DataFrame(vals, index=pd.Index(time, name="time_s"), columns=names)

    def element_kinds(self) -> dict[tuple[str, str], tuple[str, str]]:
        """(interface, element) -> (kind, category) from the summary."""
        out = {}
        for i in self.summary.get("interfaces", []):
            for e in i.get("elements", []):
                out[(i["name"], e["name"])] = (e["kind"], e.get("category") or "coupler")
        return out

    def work_by_kind(self) -> pd.DataFrame:
        """(time × kind) work done on the coupler-category elements, kJ, summed per kind."""
        el = self.elements
        kinds = self.element_kinds()
        time = self.energy["time_s"].to_numpy()
        keys = list(zip(el["interface"].to_numpy()[:: max(len(time), 1)], el["element"].to_numpy()[:: max(len(time), 1)]))
        n = len(time)
        if not keys or len(el) != n * len(keys):
            return pd.DataFrame(index=pd.Index(time, name="time_s"))
        work = el["work_kJ"].to_numpy(dtype=float).reshape(len(keys), n)
        sums: dict[str, np.ndarray] = {}
        for j, key in enumerate(keys):
            kind, cat = kinds.get(key, ("", "coupler"))
            if cat == "coupler":
                sums[kind] = sums.get(kind, 0.0) + work[j]
        order = [k for k in _KIND_COLORS if k in sums] + [k for k in sums if k not in _KIND_COLORS]
        return pd.DataFrame({k: sums[k] for k in order}, index=pd.Index(time, name="time_s"))

    def element_models(self, interface: str) -> list[dict[str, Any]]:
        """The elements of ``interface`` in model.json (``{"name", "category", "model"}``), in
        assembly order; empty without a model."""
        if not self.model:
            return []
        for i in self.model.get("interfaces", []):
            if i.get("name") == interface:
                return list(_leaves(i.get("assembly", {})))
        return []


def _leaves(node: Mapping[str, Any]) -> Iterable[dict[str, Any]]:
    if "element" in node:
        yield node["element"]
        return
    for key in ("series", "parallel"):
        for m in node.get(key, []) or []:
            yield from _leaves(m)


def as_data(source: Any) -> RunData:
    """A :class:`RunData` from a RunData, a results folder path or a Result."""
    if isinstance(source, RunData):
        return source
    if isinstance(source, (str, Path)):
        return RunData.from_folder(source)
    if hasattr(source, "plot") and hasattr(source.plot, "data"):
        return source.plot.data  # type: ignore[no-any-return]
    return RunData.from_result(source)


# --------------------------------------------------------------------------- characteristics


@dataclass
class Curve:
    label: str
    x_mm: np.ndarray
    f_kN: np.ndarray
    style: str = "--"


def characteristic(element: Mapping[str, Any], x_max_mm: float | None = None) -> list[Curve]:
    """The characteristic curves of one element (model.json form) as force (kN) against the
    element's own deflection (mm): rubber loading and unloading, tube trigger and plateau
    (with the elastic part), the hydraulic map's force–stroke rows per velocity, the car body's
    collapse curve, the shear bolts' break, a crush force, a spring line. Dampers and contact
    gaps have no static curve (empty list)."""
    m = element.get("model", {})
    kind = m.get("kind")
    name = element.get("name", kind)
    mm, kn = 1e3, 1e-3
    xm = (x_max_mm or 0.0) / mm
    if kind == "rubber_buffer":
        d = np.asarray(m["deflection"]) * mm
        return [
            Curve(f"{name}: loading", d, np.asarray(m["loading"]) * kn),
            Curve(f"{name}: unloading", d, np.asarray(m["unloading"]) * kn, ":"),
        ]
    if kind == "deformation_tube":
        k, trig = float(m["k"]), float(m["trigger_force"])
        s, f = np.asarray(m["plateau_stroke"]), np.asarray(m["plateau_force"])
        x = np.concatenate([[0.0, trig / k], s + f / k]) * mm
        y = np.concatenate([[0.0, trig], f]) * kn
        return [Curve(f"{name}: trigger + plateau", x, y)]
    if kind == "hydraulic_buffer":
        s = np.asarray(m["stroke"]) * mm
        v = list(m["velocity"])
        rows = list(range(len(v)))
        if len(rows) > 5:
            rows = sorted({int(round(r)) for r in np.linspace(0, len(v) - 1, 5)})
        return [
            Curve(f"{name}: map at {v[j]:.2g} m/s", s, np.asarray(m["force"][j]) * kn, "-." if j else ":")
            for j in rows
        ]
    if kind == "car_body":
        return [Curve(f"{name}: collapse", np.asarray(m["crush"]) * mm, np.asarray(m["force"]) * kn)]
    if kind == "shear_bolt":
        k, fs = float(m["k"]), float(m["shear_force"])
        x0 = fs / k
        return [Curve(f"{name}: shear at {fs * kn:.0f} kN", np.array([0.0, x0, x0]) * mm, np.array([0.0, fs, 0.0]) * kn)]
    if kind == "crush":
        k, fc = float(m["k"]), float(m["force"])
        x1 = max(xm, 2 * fc / k)
        return [Curve(f"{name}: crush force", np.array([0.0, fc / k, x1]) * mm, np.array([0.0, fc, fc]) * kn)]
    if kind == "linear_spring" and xm > 0:
        k = float(m["k"])
        return [Curve(f"{name}: spring", np.array([0.0, xm]) * mm, np.array([0.0, k * xm]) * kn)]
    return []


# --------------------------------------------------------------------------- figures


def _figure(w: float, h: float) -> Figure:
    return Figure(figsize=(w, h), dpi=100, layout="constrained")


def _title(fig: Figure, data: RunData, what: str) -> None:
    fig.suptitle(f"{what}\n{data.title}", fontsize=10)


def _car_colors(data: RunData) -> dict[str, Any]:
    from matplotlib import colormaps

    out: dict[str, Any] = {}
    for t, (train, cars) in enumerate(data.trains().items()):
        cmap = colormaps[_TRAIN_CMAPS[t % len(_TRAIN_CMAPS)]]
        for i, c in enumerate(cars):
            out[c] = cmap(0.95 - 0.6 * i / max(len(cars) - 1, 1))
    return out


def _legend(ax: Any, n: int, **kw: Any) -> None:
    if n == 0:
        return
    ax.legend(fontsize=7 if n > 6 else 8, ncol=1 if n <= 10 else 2, **kw)


def _draw_force_stroke(ax: Any, data: RunData, interface: str, overlay: bool, compact: bool = False) -> None:
    f = data.wide("interfaces", "interface", "force_kN")[interface]
    x = data.wide("interfaces", "interface", "stroke_mm")[interface]
    xs, fs = x.to_numpy(), f.to_numpy()
    ax.plot(xs, fs, color="0.15", lw=1.8, label=f"{interface} (interface)", zorder=2)
    if overlay:
        x_max = float(np.nanmax(x.to_numpy())) if len(x) else 0.0
        elems = data.element_models(interface)
        kinds = {e["name"]: e["model"].get("kind", "") for e in elems}
        seen_colors: dict[str, int] = {}
        f_peak = float(np.nanmax(np.abs(f.to_numpy()))) if len(f) else 0.0
        for e in elems:
            kind = kinds[e["name"]]
            if kind == "car_body" and compact:
                continue
            for c in characteristic(e, x_max):
                base = _CAR_BODY_COLOR if kind == "car_body" else _KIND_COLORS.get(kind, "#7f7f7f")
                n = seen_colors.get(base, 0)
                seen_colors[base] = n + 1
                keep = c.f_kN <= max(3.0 * f_peak, 1e-9) if f_peak > 0 else np.ones_like(c.f_kN, dtype=bool)
                keep[: 2] = True
                ax.plot(c.x_mm[keep], c.f_kN[keep], c.style, color=base, lw=1.2, alpha=0.95 if n < 2 else 0.65, label=c.label, zorder=3)
        if f_peak > 0:
            ax.set_ylim(min(ax.get_ylim()[0], -0.05 * f_peak), 1.25 * f_peak)
        if x_max > 0:
            # from the least stroke under load (a separated contact's free travel is not shown)
            loaded = np.abs(fs) > 0.01 * f_peak if f_peak > 0 else np.ones_like(fs, dtype=bool)
            x_lo = float(np.nanmin(xs[loaded])) if loaded.any() else 0.0
            ax.set_xlim(min(x_lo, 0.0) - 0.03 * x_max, 1.15 * x_max)
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.grid(True, lw=0.3, alpha=0.6)
    if not compact:
        ax.set_xlabel("stroke (interface) / deflection (element), mm")
        ax.set_ylabel("force, kN (compression +)")


def force_stroke(source: Any, interface: str, overlay: bool = True) -> Figure:
    """Force against stroke of one interface (the paper's Fig. 24a), with the characteristic
    curves of its elements overlaid (each against the element's own deflection)."""
    data = as_data(source)
    if interface not in data.interface_names:
        raise KeyError(f"no interface '{interface}'; interfaces: {data.interface_names}")
    fig = _figure(10.5, 5.5)
    ax = fig.add_subplot()
    _draw_force_stroke(ax, data, interface, overlay)
    info = next((i for i in data.summary.get("interfaces", []) if i["name"] == interface), None)
    sub = ""
    if info:
        sub = f" — peak {info['peak_force_kN']:.0f} kN, max stroke {info['max_stroke_mm']:.0f} mm, {info['energy_kJ']:.1f} kJ"
    ax.set_title(f"interface {interface}{sub}", fontsize=9)
    _legend(ax, len(ax.get_lines()), loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _title(fig, data, "Coupler force–stroke (dashed: element characteristics against their own deflection)")
    return fig


def force_stroke_grid(source: Any, interfaces: Sequence[str] | None = None, overlay: bool = True) -> Figure:
    """Force–stroke of every interface (or ``interfaces``) in one grid of small panels."""
    data = as_data(source)
    names = list(interfaces) if interfaces is not None else data.interface_names
    n = max(len(names), 1)
    ncol = min(n, 5 if n > 12 else 4 if n > 6 else 3 if n > 2 else n)
    nrow = math.ceil(n / ncol)
    fig = _figure(max(3.0 * ncol + 0.6, 9.0), max(2.4 * nrow + 1.0, 4.5))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(names):
            ax.set_visible(False)
            continue
        _draw_force_stroke(ax, data, names[k], overlay, compact=True)
        ax.set_title(names[k], fontsize=8)
        ax.tick_params(labelsize=7)
    fig.supxlabel("stroke / element deflection, mm", fontsize=9)
    fig.supylabel("force, kN", fontsize=9)
    _title(fig, data, "Force–stroke of every interface (black: interface; dashed: coupler element characteristics)")
    return fig


def speeds(source: Any) -> Figure:
    """Speed of every car of both trains over time (the paper's Fig. 24b)."""
    data = as_data(source)
    v = data.wide("cars", "car", "speed_kmh")
    colors = _car_colors(data)
    fig = _figure(9.0, 5.0)
    ax = fig.add_subplot()
    for c in v.columns:
        ax.plot(v.index.to_numpy(), v[c].to_numpy(), color=colors.get(c), lw=1.0, label=c)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time, s")
    ax.set_ylabel("speed, km/h")
    ax.grid(True, lw=0.3, alpha=0.6)
    _legend(ax, len(v.columns), loc="center left", bbox_to_anchor=(1.01, 0.5))
    _title(fig, data, "Car speeds")
    return fig


def energy(source: Any) -> Figure:
    """The energy balance over time as stacked areas (the paper's Fig. 24c): kinetic energy,
    the work done on the coupler elements per kind, the car bodies and friction; the initial
    energy as a dashed line and the balance error in a panel below."""
    data = as_data(source)
    en = data.energy
    t = en["time_s"].to_numpy()
    by_kind = data.work_by_kind()
    layers: list[tuple[str, np.ndarray, str]] = [("kinetic", en["kinetic_kJ"].to_numpy(), _KINETIC_COLOR)]
    if not by_kind.empty and len(by_kind) == len(t):
        for k in by_kind.columns:
            col = by_kind[k].to_numpy()
            if np.nanmax(np.abs(col)) > 0:
                layers.append((f"absorbed: {kind_label(k)}", col, _KIND_COLORS.get(k, "#7f7f7f")))
    else:
        layers.append(("absorbed: couplers", en["couplers_kJ"].to_numpy(), _KIND_COLORS["rubber_buffer"]))
    layers.append(("absorbed: car bodies", en["car_bodies_kJ"].to_numpy(), _CAR_BODY_COLOR))
    layers.append(("dissipated: friction (brakes)", en["friction_kJ"].to_numpy(), _FRICTION_COLOR))
    e0 = data.summary.get("energy_kJ", {}).get("initial") or float(en["kinetic_kJ"].iloc[0])
    fig = _figure(9.0, 6.0)
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[4, 1])
    ax.stackplot(t, *[l[1] for l in layers], labels=[l[0] for l in layers], colors=[l[2] for l in layers], alpha=0.9, lw=0)
    ax.plot(t, np.full_like(t, e0), "k--", lw=1.0, label=f"initial energy {e0:.1f} kJ")
    ax.set_ylabel("energy, kJ")
    ax.set_ylim(0, 1.08 * e0 if e0 > 0 else 1)
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    err = en["balance_error"].to_numpy() * 100.0
    ax2.plot(t, err, color="black", lw=0.9)
    ax2.axhline(0.0, color="0.6", lw=0.6)
    ax2.set_ylabel("balance error, %")
    ax2.set_xlabel("time, s")
    ax2.grid(True, lw=0.3, alpha=0.6)
    final = data.summary.get("energy_kJ", {}).get("balance_error_percent")
    ax2.text(0.99, 0.92, f"(E0 − kinetic − absorbed − friction) / E0; at the end {final:.2e} %" if final is not None else "", transform=ax2.transAxes, ha="right", va="top", fontsize=7)
    _title(fig, data, "Energy balance")
    return fig


def interface_forces(source: Any) -> Figure:
    """Force of every interface over time (lines, coloured along the train)."""
    from matplotlib import colormaps

    data = as_data(source)
    f = data.wide("interfaces", "interface", "force_kN")
    fig = _figure(9.0, 5.0)
    ax = fig.add_subplot()
    cmap = colormaps["viridis"]
    n = len(f.columns)
    for k, c in enumerate(f.columns):
        ax.plot(f.index.to_numpy(), f[c].to_numpy(), color=cmap(k / max(n - 1, 1)), lw=0.9, label=c)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time, s")
    ax.set_ylabel("interface force, kN (compression +)")
    ax.grid(True, lw=0.3, alpha=0.6)
    if n <= MAX_FORCE_LINES:
        _legend(ax, n, loc="center left", bbox_to_anchor=(1.01, 0.5))
    _title(fig, data, "Interface forces")
    return fig


def force_heatmap(source: Any) -> Figure:
    """Interface force over time and position along the train (interfaces in the model's
    order: rear of the moving train to the front of the standing one)."""
    from matplotlib.colors import TwoSlopeNorm

    data = as_data(source)
    f = data.wide("interfaces", "interface", "force_kN")
    t = f.index.to_numpy()
    vals = f.to_numpy().T
    lo, hi = float(np.nanmin(vals)) if vals.size else -1.0, float(np.nanmax(vals)) if vals.size else 1.0
    lo, hi = min(lo, -1e-6), max(hi, 1e-6)
    n = len(f.columns)
    fig = _figure(9.0, max(3.5, 0.22 * n + 2.0))
    ax = fig.add_subplot()
    im = ax.imshow(
        vals,
        aspect="auto",
        origin="lower",
        interpolation="nearest",
        extent=(t[0] if t.size else 0, t[-1] if t.size else 1, -0.5, n - 0.5),
        cmap="RdBu_r",
        norm=TwoSlopeNorm(vmin=lo, vcenter=0.0, vmax=hi),
    )
    step = max(1, n // 30)
    ax.set_yticks(range(0, n, step), [str(c) for c in f.columns[::step]], fontsize=7)
    ax.set_xlabel("time, s")
    ax.set_ylabel("interface")
    cb = fig.colorbar(im, ax=ax)
    cb.set_label("force, kN (compression +, tension −)")
    _title(fig, data, "Interface forces along the train")
    return fig


def accelerations(source: Any, decel_limit_g: float | None = None) -> Figure:
    """Longitudinal acceleration of every car over time (g), one panel per train, with the
    assessment's deceleration limit as dashed lines."""
    data = as_data(source)
    if decel_limit_g is None:
        decel_limit_g = float(data.summary.get("assessment", {}).get("deceleration", {}).get("limit_g", DEFAULT_DECEL_LIMIT_G))
    a = data.wide("cars", "car", "acceleration_mps2") / G
    trains = data.trains() or {"": list(a.columns)}
    colors = _car_colors(data)
    fig = _figure(9.0, 2.6 * len(trains) + 1.0)
    axes = fig.subplots(len(trains), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (train, cars) in zip(axes, trains.items()):
        for c in cars:
            if c in a.columns:
                ax.plot(a.index.to_numpy(), a[c].to_numpy(), color=colors.get(c), lw=0.8, label=c)
        for s in (1, -1):
            ax.axhline(s * decel_limit_g, color="k", ls="--", lw=0.8, label=f"limit ±{decel_limit_g:g} g" if s > 0 else None)
        ax.set_ylabel("acceleration, g")
        ax.set_title(f"train {train}" if train else "cars", fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.6)
        _legend(ax, len(cars) + 1, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[-1].set_xlabel("time, s")
    _title(fig, data, "Car accelerations (positive in the moving direction)")
    return fig


# --------------------------------------------------------------------------- sets of figures


@dataclass
class NamedFigure:
    name: str  # file stem, e.g. "force_stroke_A1-B1"
    title: str
    figure: Figure


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def report_figures(source: Any, decel_limit_g: float | None = None) -> list[NamedFigure]:
    """Every figure of the report, in report order. Per-interface force–stroke figures for at
    most :data:`MAX_INTERFACE_FIGURES` interfaces (those with the highest peak forces, kept in
    train order)."""
    data = as_data(source)
    out = [
        NamedFigure("speeds", "Car speeds", speeds(data)),
        NamedFigure("energy", "Energy balance", energy(data)),
        NamedFigure("force_stroke_all", "Force–stroke of every interface", force_stroke_grid(data)),
    ]
    if len(data.interface_names) <= MAX_FORCE_LINES:
        out.append(NamedFigure("interface_forces", "Interface forces over time", interface_forces(data)))
    out.append(NamedFigure("interface_force_heatmap", "Interface forces along the train", force_heatmap(data)))
    out.append(NamedFigure("accelerations", "Car accelerations", accelerations(data, decel_limit_g)))
    names = data.interface_names
    if len(names) > MAX_INTERFACE_FIGURES:
        peak = {i["name"]: i["peak_force_kN"] for i in data.summary.get("interfaces", [])}
        keep = set(sorted(names, key=lambda n: -(peak.get(n) or 0.0))[:MAX_INTERFACE_FIGURES])
        names = [n for n in names if n in keep]
    for n in names:
        out.append(NamedFigure(f"force_stroke_{_safe(n)}", f"Force–stroke of {n}", force_stroke(data, n)))
    return out


def save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Save ``fig`` (format from the extension: .png, .pdf, .svg)."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path


class PlotAccessor:
    """``result.plot``: the plot functions of :mod:`couplersim.plots` on an in-memory result
    (the tables are built once, on first use, exactly as the results folder holds them)."""

    def __init__(self, result: Any) -> None:
        self._result = result
        self._data: RunData | None = None

    @property
    def data(self) -> RunData:
        if self._data is None:
            self._data = RunData.from_result(self._result)
        return self._data

    def force_stroke(self, interface: str, overlay: bool = True) -> Figure:
        return force_stroke(self.data, interface, overlay)

    def force_stroke_grid(self, interfaces: Sequence[str] | None = None, overlay: bool = True) -> Figure:
        return force_stroke_grid(self.data, interfaces, overlay)

    def speeds(self) -> Figure:
        return speeds(self.data)

    def energy(self) -> Figure:
        return energy(self.data)

    def interface_forces(self) -> Figure:
        return interface_forces(self.data)

    def force_heatmap(self) -> Figure:
        return force_heatmap(self.data)

    def accelerations(self, decel_limit_g: float | None = None) -> Figure:
        return accelerations(self.data, decel_limit_g)

    def all(self) -> list[NamedFigure]:
        return report_figures(self.data)


__all__ = [
    "RunData",
    "Curve",
    "characteristic",
    "force_stroke",
    "force_stroke_grid",
    "speeds",
    "energy",
    "interface_forces",
    "force_heatmap",
    "accelerations",
    "report_figures",
    "save",
    "PlotAccessor",
    "NamedFigure",
]
