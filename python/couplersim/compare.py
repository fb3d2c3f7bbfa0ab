"""Comparison of several runs (design variants, speed sweeps): ``couplersim compare DIR_A
DIR_B [...]``.

Reads each results folder (:class:`couplersim.plots.RunData`) and writes a comparison folder
(default ``comparison/``; written atomically like a results folder: complete or absent, an
existing one replaced only with ``--force`` and only if it is a comparison folder (holds
``comparison.json``) or empty; never one of the runs compared or a folder holding one):

* ``comparison.html`` (self-contained) and ``comparison.pdf``, ``plots/*.png``;
* ``comparison.json`` — the tabulated figures of every run and their differences from the
  first run (the reference).

Figures: car speeds of every run overlaid (one panel per train, one colour per run), the
force–stroke of the interfaces all runs share (one panel each), the energies over time
(kinetic, couplers, car bodies, friction), and — when the runs differ in impact speed — the
energy split, peak force and stroke against the impact speed (a speed sweep).
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .plots import NamedFigure, RunData, _figure
from .report import _CSS, Table, _png, _table_pages, table_html

#: the figures tabulated per run: (key, label, format)
FIGURES = (
    ("impact_speed_kmh", "impact speed, km/h", ".2f"),
    ("initial_kJ", "initial energy, kJ", ".1f"),
    ("final_kJ", "final energy, kJ", ".1f"),
    ("buffers_kJ", "absorbed energy buffer, kJ", ".1f"),
    ("car_bodies_kJ", "absorbed energy (car body), kJ", ".1f"),
    ("brakes_kJ", "energy dissipation (brake), kJ", ".1f"),
    ("balance_error_percent", "balance error, %", ".2e"),
    ("peak_force_kN", "highest interface force, kN", ".0f"),
    ("max_stroke_mm", "largest interface stroke, mm", ".1f"),
    ("exceedances", "elements beyond capacity", "d"),
    ("solid_interfaces", "interfaces gone solid", "d"),
    ("fractures", "fractures", "d"),
    ("max_peak_g", "highest peak |a|, g", ".2f"),
    ("max_mean_g", "highest mean deceleration, g", ".2f"),
    ("cars_over_limit", "cars above the deceleration limit", "d"),
)


def impact_speed_kmh(d: RunData) -> float:
    """The run's impact speed, km/h: the spread of the initial car speeds (the closing speed
    when two trains both move; the moving train's speed against a standing train, wall or rig)."""
    if d.model and d.model.get("cars"):
        v = [float(c.get("velocity", 0.0)) for c in d.model["cars"]]
        cars = {c["name"] for c in d.model["cars"]}
        if any(i["rear"] not in cars or i["front"] not in cars for i in d.model.get("interfaces", [])):
            v.append(0.0)  # a wall or rig stands still
        return (max(v) - min(v)) * 3.6
    v = d.wide("cars", "car", "speed_kmh")
    return float(np.abs(v.iloc[0]).max()) if len(v) else float("nan")


def run_figures(d: RunData) -> dict[str, Any]:
    s = d.summary
    e = s.get("energy_kJ", {})
    a = s.get("assessment") or {}
    dec = (a.get("deceleration") or {}).get("cars", [])
    ifs = s.get("interfaces", [])
    return {
        "impact_speed_kmh": impact_speed_kmh(d),
        "initial_kJ": e.get("initial"),
        "final_kJ": e.get("final_kinetic"),
        "buffers_kJ": e.get("absorbed_couplers"),
        "car_bodies_kJ": e.get("absorbed_car_bodies"),
        "brakes_kJ": e.get("friction"),
        "balance_error_percent": e.get("balance_error_percent"),
        "peak_force_kN": max((i["peak_force_kN"] for i in ifs), default=None),
        "max_stroke_mm": max((i["max_stroke_mm"] for i in ifs), default=None),
        "exceedances": len((a.get("strokes") or {}).get("exceedances", [])),
        "solid_interfaces": len(a.get("solid_contact", [])),
        "fractures": len(a.get("fractures", [])),
        "max_peak_g": max((c["peak_g"] for c in dec if c["peak_g"] is not None), default=None),
        "max_mean_g": max((c["mean_g"] for c in dec if c["mean_g"] is not None), default=None),
        "cars_over_limit": len((a.get("deceleration") or {}).get("cars_over_limit", [])),
    }


def _diff(v: Any, ref: Any) -> tuple[float | None, float | None]:
    if not isinstance(v, (int, float)) or not isinstance(ref, (int, float)) or v is None or ref is None:
        return None, None
    dv = float(v) - float(ref)
    return dv, (100.0 * dv / abs(ref) if ref else None)


def comparison_data(runs: Sequence[RunData]) -> dict[str, Any]:
    """The comparison's numbers: per run its figures and the differences from the first run;
    per shared interface its peak force, stroke and energy in every run (``runs``, in the order
    of the runs, each with its ``label``: a label cannot clash with a key)."""
    figs = [run_figures(d) for d in runs]
    ref = figs[0]
    out_runs = []
    for d, f in zip(runs, figs):
        diffs = {k: dict(zip(("abs", "percent"), _diff(f[k], ref[k]))) for k, _, _ in FIGURES}
        out_runs.append({"label": d.label, "title": d.title, "folder": str(d.folder) if d.folder else None, "figures": f, "difference_from_first": diffs})
    shared = [n for n in runs[0].interface_names if all(n in r.interface_names for r in runs[1:])]
    per_iface = []
    for n in shared:
        row: dict[str, Any] = {"interface": n, "runs": []}
        for d in runs:
            i = next(i for i in d.summary["interfaces"] if i["name"] == n)
            row["runs"].append({"label": d.label, "peak_force_kN": i["peak_force_kN"], "max_stroke_mm": i["max_stroke_mm"], "energy_kJ": i["energy_kJ"]})
        per_iface.append(row)
    return {"reference": runs[0].label, "runs": out_runs, "interfaces": per_iface}


# --------------------------------------------------------------------------- figures


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"] if n <= 10 else colormaps["viridis"]
    return [cmap(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def _suptitle(fig: Figure, what: str, runs: Sequence[RunData]) -> None:
    fig.suptitle(f"{what} — {len(runs)} runs: " + ", ".join(r.label for r in runs), fontsize=10)


def speeds(runs: Sequence[RunData]) -> Figure:
    trains: list[str] = []
    for r in runs:
        for t in r.trains():
            if t not in trains:
                trains.append(t)
    cols = _colors(len(runs))
    fig = _figure(9.0, 2.8 * max(len(trains), 1) + 1.0)
    axes = fig.subplots(max(len(trains), 1), 1, sharex=True, squeeze=False)[:, 0]
    for ax, train in zip(axes, trains or [""]):
        for r, c in zip(runs, cols):
            v = r.wide("cars", "car", "speed_kmh")
            cars = r.trains().get(train, list(v.columns) if not train else [])
            for k, car in enumerate(cars):
                ax.plot(v.index.to_numpy(), v[car].to_numpy(), color=c, lw=1.1 if k == 0 else 0.6, alpha=1.0 if k == 0 else 0.55, label=r.label if k == 0 else None)
        ax.set_ylabel("speed, km/h")
        ax.set_title(f"train {train} (all cars; the thick line is its first car)" if train else "cars", fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[-1].set_xlabel("time, s")
    _suptitle(fig, "Car speeds", runs)
    return fig


def force_stroke(runs: Sequence[RunData], interfaces: Sequence[str] | None = None) -> Figure:
    names = list(interfaces) if interfaces is not None else [n for n in runs[0].interface_names if all(n in r.interface_names for r in runs[1:])]
    n = max(len(names), 1)
    ncol = min(n, 5 if n > 12 else 4 if n > 6 else 3 if n > 2 else n)
    nrow = math.ceil(n / ncol)
    cols = _colors(len(runs))
    fig = _figure(3.0 * ncol + 1.8, 2.4 * nrow + 1.0)
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(names):
            ax.set_visible(False)
            continue
        for r, c in zip(runs, cols):
            f = r.wide("interfaces", "interface", "force_kN")[names[k]]
            x = r.wide("interfaces", "interface", "stroke_mm")[names[k]]
            ax.plot(x.to_numpy(), f.to_numpy(), color=c, lw=0.9, label=r.label)
        ax.set_title(names[k], fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3, alpha=0.6)
    axes.flat[0].legend(fontsize=7, loc="upper left")
    fig.supxlabel("stroke, mm", fontsize=9)
    fig.supylabel("force, kN (compression +)", fontsize=9)
    _suptitle(fig, "Force–stroke", runs)
    return fig


def energies(runs: Sequence[RunData]) -> Figure:
    panels = [("kinetic_kJ", "kinetic energy"), ("couplers_kJ", "absorbed energy buffer"), ("car_bodies_kJ", "absorbed energy (car body)"), ("friction_kJ", "energy dissipation (brake)")]
    cols = _colors(len(runs))
    fig = _figure(10.0, 6.5)
    axes = fig.subplots(2, 2, sharex=True)
    for ax, (key, label) in zip(axes.flat, panels):
        for r, c in zip(runs, cols):
            ax.plot(r.energy["time_s"].to_numpy(), r.energy[key].to_numpy(), color=c, lw=1.0, label=r.label)
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("kJ")
        ax.grid(True, lw=0.3, alpha=0.6)
    for ax in axes[-1]:
        ax.set_xlabel("time, s")
    axes[0, 0].legend(fontsize=8)
    _suptitle(fig, "Energies over time", runs)
    return fig


def sweep(runs: Sequence[RunData]) -> Figure | None:
    """End figures against the impact speed, when the runs differ in it."""
    figs = [run_figures(r) for r in runs]
    v = np.array([f["impact_speed_kmh"] for f in figs])
    if len(set(np.round(v, 6))) < 2:
        return None
    order = np.argsort(v)
    fig = _figure(11.0, 4.2)
    ax1, ax2, ax3 = fig.subplots(1, 3)
    for key, label, c in [("buffers_kJ", "absorbed energy buffer", "#ff7f0e"), ("car_bodies_kJ", "car bodies", "#d62728"), ("brakes_kJ", "brakes", "#2ca02c"), ("final_kJ", "final", "#1f77b4")]:
        ax1.plot(v[order], np.array([figs[i][key] for i in order], dtype=float), "o-", color=c, label=label)
    ax1.set_ylabel("energy, kJ")
    ax1.legend(fontsize=8)
    ax2.plot(v[order], [figs[i]["peak_force_kN"] for i in order], "o-", color="k")
    ax2.set_ylabel("highest interface force, kN")
    ax3.plot(v[order], [figs[i]["max_stroke_mm"] for i in order], "o-", color="k", label="largest interface stroke")
    ax3.set_ylabel("stroke, mm")
    ax3b = ax3.twinx()
    ax3b.plot(v[order], [figs[i]["exceedances"] for i in order], "s--", color="#b42318", label="elements beyond capacity")
    ax3b.set_ylabel("elements beyond capacity", color="#b42318")
    for ax in (ax1, ax2, ax3):
        ax.set_xlabel("impact speed, km/h")
        ax.grid(True, lw=0.3, alpha=0.6)
    _suptitle(fig, "Speed sweep", runs)
    return fig


def figures(runs: Sequence[RunData]) -> list[NamedFigure]:
    out = [NamedFigure("speeds", "Car speeds of every run", speeds(runs)), NamedFigure("force_stroke", "Force–stroke of the shared interfaces", force_stroke(runs)), NamedFigure("energies", "Energies over time", energies(runs))]
    sw = sweep(runs)
    if sw is not None:
        out.append(NamedFigure("sweep", "End figures against the impact speed", sw))
    return out


# --------------------------------------------------------------------------- tables and writing


def tables(cmp: dict[str, Any]) -> list[Table]:
    runs = cmp["runs"]
    labels = [r["label"] for r in runs]
    rows, fmts = [], [None] + [None] * len(runs)
    for key, label, spec in FIGURES:
        row: list[Any] = [label]
        for k, r in enumerate(runs):
            v = r["figures"][key]
            txt = "—" if v is None else format(v, spec)
            if k > 0 and key != "initial_kJ":
                d = r["difference_from_first"][key]
                if d["abs"] is not None and d["abs"] != 0:
                    txt += f" ({d['abs']:+{spec if spec != 'd' else '.0f'}}" + (f", {d['percent']:+.1f} %" if d["percent"] is not None and spec != "d" else "") + ")"
            row.append(txt)
        rows.append(row)
    t1 = Table("figures", "Figures of every run (differences from the first run in brackets)", ["figure"] + labels, rows, fmts, f"Reference: {cmp['reference']}.")
    irows = []
    for i in cmp["interfaces"]:
        row = [i["interface"]]
        for x in i["runs"]:
            row.append(f"{x['peak_force_kN']:.0f} kN / {x['max_stroke_mm']:.0f} mm / {x['energy_kJ']:.1f} kJ")
        irows.append(row)
    t2 = Table("interfaces", "Shared interfaces: peak force / largest stroke / energy absorbed", ["interface"] + labels, irows, [None] * (len(labels) + 1))
    return [t1, t2]


def _html(cmp: dict[str, Any], figs: Sequence[tuple[NamedFigure, bytes]]) -> str:
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8"><title>couplersim comparison</title>', f"<style>{_CSS}</style></head><body>", f"<h1>Comparison of {len(cmp['runs'])} runs</h1>", "<ul>"]
    parts += [f"<li><code>{html.escape(r['label'])}</code>: {html.escape(r['title'])}</li>" for r in cmp["runs"]]
    parts.append("</ul>")
    parts += [table_html(t) for t in tables(cmp)]
    parts.append("<h2>Plots</h2>")
    for nf, png in figs:
        parts.append(f'<figure id="fig-{nf.name}"><img alt="{html.escape(nf.title)}" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}"><figcaption>{html.escape(nf.title)}</figcaption></figure>')
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _labels(folders: Sequence[Path]) -> list[str]:
    names = [f.name for f in folders]
    if len(set(names)) == len(names):
        return names
    return [str(f) for f in folders]


def write_comparison(folders: Sequence[str | os.PathLike[str]], out_dir: str | os.PathLike[str] = "comparison", force: bool = False) -> Path:
    """Compare the results folders and write the comparison folder; returns its path."""
    from matplotlib.backends.backend_pdf import PdfPages

    from .results import check_target, write_folder

    paths = [Path(f) for f in folders]
    if len(paths) < 2:
        raise ValueError("compare needs at least two results folders")
    check_target(out_dir, force, "comparison", paths)  # fail before the runs are read and the figures made
    runs = [RunData.from_folder(p, label) for p, label in zip(paths, _labels(paths))]
    # every run assessed (in memory) at the first run's deceleration limit, so the table
    # compares like with like, also for folders written before the assessment existed
    from .assessment import DEFAULT_DECEL_LIMIT_G, decel_limit_of
    from .report import ensure_assessment

    limit = decel_limit_of(runs[0].summary) or DEFAULT_DECEL_LIMIT_G
    for r in runs:
        ensure_assessment(r, limit)
    cmp = comparison_data(runs)
    figs = figures(runs)

    def fill(tmp: Path) -> None:
        (tmp / "plots").mkdir()
        pngs = []
        for nf in figs:
            png = _png(nf.figure)
            (tmp / "plots" / f"{nf.name}.png").write_bytes(png)
            pngs.append((nf, png))
        (tmp / "comparison.json").write_text(json.dumps(cmp, indent=2, ensure_ascii=False, allow_nan=False) + "\n", encoding="utf-8")
        (tmp / "comparison.html").write_text(_html(cmp, pngs), encoding="utf-8")
        with PdfPages(tmp / "comparison.pdf", metadata={"Title": "couplersim comparison", "Creator": "couplersim"}) as pdf:
            for t in tables(cmp):
                _table_pages(pdf, t, "couplersim comparison: " + ", ".join(r.label for r in runs))
            for nf in figs:
                pdf.savefig(nf.figure)

    out, _ = write_folder(out_dir, force, fill, "comparison", paths)
    return out


__all__ = ["write_comparison", "comparison_data", "run_figures", "figures", "tables"]
