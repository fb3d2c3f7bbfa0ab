"""Validation of a fitted component: re-simulate each record's rig test with it and compare.

Figures per record (record against model): peak force, largest stroke, the energy taken up
to the largest stroke (the work of the force, ∫F dx on compression), the energy absorbed
(the work over the whole record, ∫F dx, what the component did not give back), and the RMS
force error along the stroke (the model's force at the record's stroke, on the same branch,
compression and rebound; as kN and as a share of the record's peak). Overlay plots (PNG) of
record and model: force over stroke and force over time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .fitting import Fit
from .rig import RigRun, run_rig
from .signal import Conditioned, branches, work


#: the largest deviation (model against record, any figure of :meth:`Validation.worst`) that
#: ``couplersim fit`` accepts without --accept-poor-fit. The shipped records fit within 1.3 %;
#: a wrong unit or mass in a record is off by orders of magnitude (docs/fitting.md)
DEVIATION_LIMIT = 0.10


def _branch_rms(xr: np.ndarray, fr: np.ndarray, xm: np.ndarray, fm: np.ndarray) -> np.ndarray:
    """Force differences of the record's branch against the model's at the same stroke."""
    if len(xr) == 0 or len(xm) < 2:
        return np.array([])
    o = np.argsort(xm, kind="stable")
    xs, fs = xm[o], fm[o]
    return fr - np.interp(xr, xs, fs)


@dataclass
class RecordFit:
    record: str
    speed_kmh: float
    peak_force_kN: tuple[float, float]
    max_stroke_mm: tuple[float, float]
    energy_to_max_stroke_kJ: tuple[float, float]
    absorbed_kJ: tuple[float, float]
    rms_force_kN: float
    rms_force_share: float
    run: RigRun | None = field(default=None, repr=False)
    cond: Conditioned | None = field(default=None, repr=False)

    @staticmethod
    def _dev(pair: tuple[float, float]) -> float:
        rec, mod = pair
        return (mod - rec) / rec if rec else float("nan")

    def deviations(self) -> dict[str, float]:
        return {
            "peak_force": self._dev(self.peak_force_kN),
            "max_stroke": self._dev(self.max_stroke_mm),
            "energy_to_max_stroke": self._dev(self.energy_to_max_stroke_kJ),
            "absorbed": self._dev(self.absorbed_kJ),
        }

    def as_dict(self) -> dict[str, Any]:
        return {
            "record": self.record, "speed_kmh": self.speed_kmh,
            "peak_force_kN": {"record": self.peak_force_kN[0], "model": self.peak_force_kN[1]},
            "max_stroke_mm": {"record": self.max_stroke_mm[0], "model": self.max_stroke_mm[1]},
            "energy_to_max_stroke_kJ": {"record": self.energy_to_max_stroke_kJ[0], "model": self.energy_to_max_stroke_kJ[1]},
            "absorbed_kJ": {"record": self.absorbed_kJ[0], "model": self.absorbed_kJ[1]},
            "rms_force_kN": self.rms_force_kN, "rms_force_share_of_peak": self.rms_force_share,
            "deviations": self.deviations(),
        }


@dataclass
class Validation:
    kind: str
    records: list[RecordFit]
    plots: list[Path] = field(default_factory=list)

    def worst(self) -> dict[str, float]:
        """The largest |deviation| of each figure over the records, and the largest RMS share."""
        out: dict[str, float] = {}
        for r in self.records:
            for k, v in r.deviations().items():
                out[k] = max(out.get(k, 0.0), abs(v))
            out["rms_force_share"] = max(out.get("rms_force_share", 0.0), r.rms_force_share)
        return out

    def poor(self) -> dict[str, float]:
        """The figures of :meth:`worst` beyond :data:`DEVIATION_LIMIT` (NaN counts as poor)."""
        return {k: d for k, d in self.worst().items() if not d <= DEVIATION_LIMIT}

    def poor_message(self) -> str:
        """Why a poor fit is refused (empty where it is not poor)."""
        poor = self.poor()
        if not poor:
            return ""
        return ("the fitted component does not reproduce its records: largest deviation "
                + ", ".join(f"{k} {100 * d:.4g} %" for k, d in poor.items())
                + f", above the limit of {100 * DEVIATION_LIMIT:g} % (docs/fitting.md); check the records (units in the "
                "headers, mass, sensor signs)")

    def table(self) -> str:
        head = (f"{'record':<30} {'km/h':>5} {'peak kN rec/mod':>17} {'stroke mm rec/mod':>18} "
                f"{'E(max) kJ rec/mod':>18} {'absorbed kJ rec/mod':>20} {'RMS kN':>7} {'RMS %pk':>7}")
        lines = [head, "-" * len(head)]
        for r in self.records:
            lines.append(
                f"{r.record:<30} {r.speed_kmh:>5.1f} {r.peak_force_kN[0]:>8.1f}/{r.peak_force_kN[1]:<8.1f} "
                f"{r.max_stroke_mm[0]:>8.2f}/{r.max_stroke_mm[1]:<9.2f} {r.energy_to_max_stroke_kJ[0]:>8.2f}/{r.energy_to_max_stroke_kJ[1]:<9.2f} "
                f"{r.absorbed_kJ[0]:>9.2f}/{r.absorbed_kJ[1]:<10.2f} {r.rms_force_kN:>7.2f} {100 * r.rms_force_share:>7.2f}"
            )
        w = self.worst()
        lines.append("-" * len(head))
        lines.append("largest deviation model vs record: " + ", ".join(f"{k} {100 * v:.2f} %" for k, v in w.items()))
        return "\n".join(lines)

    def lines(self) -> list[str]:
        """One line per record for the provenance ``facts``."""
        out = []
        for r in self.records:
            d = r.deviations()
            out.append(
                f"{r.record} ({r.speed_kmh:.2f} km/h), record / model: peak {r.peak_force_kN[0]:.1f} / {r.peak_force_kN[1]:.1f} kN "
                f"({100 * d['peak_force']:+.2f} %), stroke {r.max_stroke_mm[0]:.2f} / {r.max_stroke_mm[1]:.2f} mm "
                f"({100 * d['max_stroke']:+.2f} %), energy to max stroke {r.energy_to_max_stroke_kJ[0]:.2f} / {r.energy_to_max_stroke_kJ[1]:.2f} kJ, "
                f"absorbed {r.absorbed_kJ[0]:.2f} / {r.absorbed_kJ[1]:.2f} kJ ({100 * d['absorbed']:+.2f} %), "
                f"RMS force error along the stroke {r.rms_force_kN:.2f} kN ({100 * r.rms_force_share:.2f} % of peak)"
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "records": [r.as_dict() for r in self.records], "worst": self.worst(),
                "plots": [str(p) for p in self.plots]}


def validate_fit(fit: Fit, *, plots: str | os.PathLike[str] | None = None) -> Validation:
    """Re-simulate every record of ``fit`` with the fitted component (and the known series
    parts it was tested with) and compare; write overlay PNGs into the folder ``plots``."""
    comp = fit.rig_component()
    out: list[RecordFit] = []
    for c in fit.conditioned:
        rec = c.record
        t_imp = c.time[c.impact_index]
        duration = float(c.time[-1] - t_imp)
        run = run_rig(comp, rec.mass, rec.impact_speed, duration, output_dt=min(rec.dt, 5e-4))
        comp_i, reb_i, imax = branches(c)
        xr, fr = c.displacement, c.force
        contact = np.arange(c.impact_index, len(xr))
        # the model's branches
        mi = int(np.argmax(run.stroke))
        xm, fm = run.stroke, run.force
        d_comp = _branch_rms(xr[comp_i], fr[comp_i], xm[: mi + 1], fm[: mi + 1])
        d_reb = _branch_rms(xr[reb_i], fr[reb_i], xm[mi:], fm[mi:])
        d = np.concatenate([d_comp, d_reb])
        rms = float(np.sqrt(np.mean(d * d))) if len(d) else float("nan")
        peak_r = float(fr.max())
        out.append(RecordFit(
            rec.name, rec.impact_speed * 3.6,
            (peak_r / 1e3, float(fm.max()) / 1e3),
            (float(xr[imax]) * 1e3, float(xm.max()) * 1e3),
            (work(xr[comp_i], fr[comp_i]) / 1e3, work(xm[: mi + 1], fm[: mi + 1]) / 1e3),
            (work(xr[contact], fr[contact]) / 1e3, work(xm, fm) / 1e3),
            rms / 1e3, rms / peak_r, run, c,
        ))
    v = Validation(fit.kind, out)
    if plots is not None:
        v.plots = plot_validation(fit, v, Path(plots))
    return v


def plot_validation(fit: Fit, v: Validation, folder: Path) -> list[Path]:
    """Overlay PNGs (matplotlib, Agg): per record force–stroke and force–time, record
    (raw samples and filtered) against the model; for a hydraulic buffer also the map, tested
    part solid, extension dashed. Figures are built without pyplot (as couplersim.plots does),
    so a notebook's backend is left alone."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in v.records:
        c, run = r.cond, r.run
        assert c is not None and run is not None
        t0 = c.time[c.impact_index]
        fig = Figure(figsize=(11, 4.2))
        a1, a2 = fig.subplots(1, 2)
        i = np.arange(c.impact_index, len(c.time))
        a1.plot(c.displacement_raw[i] * 1e3, c.force_raw[i] / 1e3, ".", ms=1.5, color="0.7", label="record (zeroed, unfiltered)")
        a1.plot(c.displacement[i] * 1e3, c.force[i] / 1e3, "-", color="k", lw=1, label=f"record (filtered {c.report['cutoff_hz']:g} Hz)")
        a1.plot(run.stroke * 1e3, run.force / 1e3, "-", color="tab:red", lw=1.3, label="model (re-simulated)")
        a1.set_xlabel("stroke [mm]")
        a1.set_ylabel("force [kN]")
        a1.legend(fontsize=7)
        a1.grid(alpha=0.3)
        a2.plot((c.time - t0) * 1e3, c.force_raw / 1e3, ".", ms=1.5, color="0.7")
        a2.plot((c.time - t0) * 1e3, c.force / 1e3, "-", color="k", lw=1)
        a2.plot(run.time * 1e3, run.force / 1e3, "-", color="tab:red", lw=1.3)
        a2.set_xlabel("time from impact [ms]")
        a2.set_ylabel("force [kN]")
        a2.grid(alpha=0.3)
        fig.suptitle(f"{fit.kind} fit: {r.record} ({r.speed_kmh:.1f} km/h) — RMS force error {r.rms_force_kN:.2f} kN "
                     f"({100 * r.rms_force_share:.2f} % of peak)", fontsize=9)
        fig.tight_layout()
        p = folder / f"{r.record}.png"
        fig.savefig(p, dpi=90)
        paths.append(p)
    if fit.kind == "hydraulic_buffer" and fit.tested is not None:
        el = fit.element
        F = np.array(el.force) / 1e3  # type: ignore[attr-defined]
        s = np.array(el.stroke) * 1e3  # type: ignore[attr-defined]
        T = np.array(fit.tested)
        fig = Figure(figsize=(7, 4.5))
        ax = fig.subplots()
        cmap = colormaps["viridis"]
        vel = el.velocity  # type: ignore[attr-defined]
        for j, vj in enumerate(vel):
            col = cmap(j / max(1, len(vel) - 1))
            ax.plot(s, F[j], "--", color=col, lw=0.9)
            ft = np.where(T[j], F[j], np.nan)
            ax.plot(s, ft, "-", color=col, lw=1.8, label=f"v = {vj:.2f} m/s")
        ax.set_xlabel("stroke [mm]")
        ax.set_ylabel("force [kN]")
        ax.set_title("fitted force map: solid = within the tested velocities, dashed = extension", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        p = folder / "force_map.png"
        fig.savefig(p, dpi=90)
        paths.append(p)
    return paths


__all__ = ["Validation", "RecordFit", "validate_fit", "plot_validation", "DEVIATION_LIMIT"]
