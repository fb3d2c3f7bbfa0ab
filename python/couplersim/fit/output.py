"""Writing a fitted component as a library item (TOML + CSV, the format of library/reference)."""

from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path
from typing import Any

from .._io import write_texts_atomic
from ..model import CarBody, DeformationTube, HydraulicBuffer, RubberBuffer
from ..scenario._toml import dumps_toml
from .fitting import Fit


def _csv(header: list[str], rows: list[list[float]]) -> str:
    lines = [",".join(header)] + [",".join(f"{v:.10g}" for v in r) for r in rows]
    return "\n".join(lines) + "\n"


def _clean(v: Any) -> Any:
    """The report as TOML-writable values (None left out)."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items() if x is not None}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if hasattr(v, "item"):
        return v.item()
    return v


def write_component(fit: Fit, out: str | os.PathLike[str], *, validation: Any = None, overwrite: bool = False,
                    description: str | None = None) -> Path:
    """Write ``fit`` as the library item ``out`` (``<name>.toml``, its curve next to it as
    ``<name>.csv``); the item's name is the file stem. The ``[provenance]`` table says it was
    fitted (``reconstructed = false``), from which records, with which conditioning, and (when
    ``validation`` — a :class:`couplersim.fit.Validation` — is given) the fit figures."""
    out = Path(out)
    if out.suffix != ".toml":
        out = out.with_suffix(".toml")
    csv = out.with_suffix(".csv")
    for p in (out, csv):
        for r in fit.records:
            # never replace a record the item was fitted from, whatever overwrite says
            if r.file is not None and _same_file(p, r.file):
                raise FileExistsError(f"{p} is one of the records it was fitted from ({r.file}); choose another name")
        if p.exists() and not overwrite:
            raise FileExistsError(f"{p} exists; pass overwrite=True (--force) to replace it")
    out.parent.mkdir(parents=True, exist_ok=True)
    el = fit.element
    doc: dict[str, Any] = {"kind": el.kind}
    rep = fit.report
    if isinstance(el, RubberBuffer):
        doc.update(description=description or "Rubber buffer fitted from rig records", curve=csv.name,
                   k_eq_kN_per_mm=el.k_eq / 1e6, k_solid_kN_per_mm=el.k_solid / 1e6, k_tension_kN_per_mm=el.k_tension / 1e6)
        table = _csv(["deflection_mm", "loading_kN", "unloading_kN"],
             [[d * 1e3, lo / 1e3, un / 1e3] for d, lo, un in zip(el.deflection, el.loading, el.unloading)])
    elif isinstance(el, HydraulicBuffer):
        doc.update(description=description or "Hydraulic buffer fitted from rig records", map=csv.name,
                   return_damping_kN_s_per_m=el.return_damping / 1e3, extrapolation=el.extrapolation)
        table = _csv(["stroke_mm", "velocity_mps", "force_kN"],
             [[s * 1e3, v, el.force[j][i] / 1e3] for j, v in enumerate(el.velocity) for i, s in enumerate(el.stroke)])
    elif isinstance(el, DeformationTube):
        doc.update(description=description or "Deformation tube fitted from rig records", k_kN_per_mm=el.k / 1e6,
                   trigger_force_kN=el.trigger_force / 1e3, plateau=csv.name)
        table = _csv(["stroke_mm", "force_kN"], [[s * 1e3, f / 1e3] for s, f in zip(el.plateau_stroke, el.plateau_force)])
    elif isinstance(el, CarBody):
        doc.update(description=description or "Car-body end structure fitted from a crush record", curve=csv.name)
        table = _csv(["crush_mm", "force_kN"], [[s * 1e3, f / 1e3] for s, f in zip(el.crush, el.force)])
    else:  # pragma: no cover
        raise TypeError(f"cannot write a {el.kind}")
    facts = []
    if validation is not None:
        facts = validation.lines()
    settings = {k: v for k, v in rep.items() if k not in ("conditioning", "per_record", "records")}
    doc["provenance"] = {
        "reconstructed": False,
        "source": f"fitted from rig test records by couplersim fit ({_dt.date.today().isoformat()}): "
        + ", ".join(Path(r).name for r in rep["records"]),
        "facts": facts or None,
        "reasoning": (fit.fitter_doc or "").strip() or None,
        "calibrated": "fitted to the records listed in notes.records (conditioning in notes.conditioning); "
        "the facts are the re-simulated rig tests against the records",
        "notes": _clean({"fitted": True, "records": rep["records"], "settings": settings,
                         "conditioning": rep["conditioning"], "per_record": rep.get("per_record")}),
    }
    text = dumps_toml(_clean(doc), "couplersim component fitted from rig records (couplersim fit); see docs/fitting.md")
    write_texts_atomic([(csv, table), (out, text)])
    return out


def _same_file(a: Path, b: str | os.PathLike[str]) -> bool:
    """``a`` and ``b`` are the same file (the same path once resolved, or a hard link)."""
    b = Path(b)
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


__all__ = ["write_component"]
