"""Crashworthiness assessment of a run, from its results: what ``summary.json`` holds under
``assessment`` and what the report's assessment tables are written from (the same data, so
they cannot disagree).

* **Strokes**: for every element with a stroke capacity (rubber buffers, hydraulic buffers,
  deformation tubes) the largest deflection against the capacity, in percent; an exceedance
  is the core's design-limit flag (a deformation tube whose stroke is used up), with the
  time of the ``stroke_limit_exceeded`` event and the time of the largest deflection. A
  rubber buffer going solid is not an exceedance (it passes the load on by design); it is
  listed under solid contact.
* **Deceleration** per car: the peak of the magnitude of the longitudinal acceleration at the
  output samples (and the core's peak over every accepted step), and the *mean* deceleration:
  the time average of |a| over the car's collision pulse, the interval from the first to the
  last sample with |a| >= ``pulse_threshold_g`` (default 0.5 g, above the 0.15 g of a sliding
  braked car). A car is flagged when its mean deceleration exceeds ``decel_limit_g``.
  The samples must resolve the pulse: where a car's peak over every step is above the limit
  (so its mean could be), but its sampled peak falls short of it by more than 10 % or fewer
  than 10 samples lie in its pulse, the car's verdict is *unresolved*, and the assessment
  does not pass (a coarse ``output_dt`` could otherwise hide an exceedance).
  The default limit, 5 g, follows EN 15227's limit on the mean longitudinal deceleration of
  the vehicles' survival spaces in its collision scenarios 1 and 2; it is an assumption of
  this assessment (the rigid-car model has one acceleration per car, no survival space; no
  filter is applied), configurable with ``--decel-limit-g``. Check it against the edition
  and category the design is assessed to.
* **Energy** absorbed per interface and per element kind, with the share of the total
  absorbed (the sum over the interfaces: couplers and car bodies) and of the initial energy.
* **Solid contact**: the interfaces in which an element went solid, with the elements and the
  first time; **fractures**: the ``bolt_fractured`` events.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from . import units

#: default limit on the mean longitudinal deceleration of a car, g (EN 15227, see above)
DEFAULT_DECEL_LIMIT_G = 5.0
#: |a| above which a car is in its collision pulse, g
DEFAULT_PULSE_THRESHOLD_G = 0.5
#: the samples resolve a pulse whose sampled peak is at least this share of the peak over
#: every step, with at least PULSE_SAMPLES samples in it
RESOLVED_PEAK_SHARE = 0.9
PULSE_SAMPLES = 10
G = units.g  # the g of every acceleration in g in the results (summary.json uses the same)

LIMIT_BASIS = (
    "assumed limit on the mean longitudinal deceleration of each car, after EN 15227 "
    "(mean longitudinal deceleration of the survival spaces, collision scenarios 1 and 2: 5 g); "
    "configurable (couplersim report/run --decel-limit-g); check the edition and category you assess to"
)
MEAN_DEFINITION = (
    "time average of |a| from the first to the last output sample with |a| >= the pulse threshold; "
    "unfiltered, rigid cars; conservative for a car that oscillates or is hit twice (|a| counts "
    "the rebound too, so the mean can exceed the net change of speed over the pulse's duration)"
)


def _f(x: Any) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if np.isfinite(v) else None


def _split(where: str) -> tuple[str, str]:
    return tuple(where.split("/", 1)) if "/" in where else (where, "")  # type: ignore[return-value]


def wide_arrays(df: pd.DataFrame, item: str, value: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(items, time, time x item values) of ``value`` from a tidy long table whose items'
    samples are contiguous and in time order (the results folder's layout)."""
    names = list(pd.unique(df[item]))
    n = len(df) // max(len(names), 1)
    vals = df[value].to_numpy(dtype=float).reshape(len(names), n).T if names else np.empty((n, 0))
    return names, df["time_s"].to_numpy(dtype=float)[:n], vals


def deceleration(
    cars: pd.DataFrame,
    summary: Mapping[str, Any],
    limit_g: float = DEFAULT_DECEL_LIMIT_G,
    pulse_threshold_g: float = DEFAULT_PULSE_THRESHOLD_G,
) -> dict[str, Any]:
    names, t, acc = wide_arrays(cars, "car", "acceleration_mps2")
    info = {c["name"]: c for c in summary.get("cars", [])}
    rows = []
    for j, name in enumerate(names):
        a = np.abs(acc[:, j]) / G
        k = int(np.argmax(a)) if a.size else 0
        above = np.flatnonzero(a >= pulse_threshold_g)
        if above.size >= 2 and t[above[-1]] > t[above[0]]:
            i0, i1 = int(above[0]), int(above[-1])
            tt, aa = t[i0 : i1 + 1], a[i0 : i1 + 1]
            mean = float(np.sum(0.5 * (aa[1:] + aa[:-1]) * np.diff(tt)) / (tt[-1] - tt[0]))
            start, end = float(t[i0]), float(t[i1])
        else:
            mean, start, end = 0.0, None, None
        c = info.get(name, {})
        every_step = _f(c.get("peak_acceleration_g"))
        n_pulse = int(above[-1] - above[0] + 1) if above.size else 0
        # (a pulse whose every-step peak is below the limit cannot have a mean above it)
        resolved = (
            every_step is None
            or every_step <= limit_g
            or (a.size > 0 and a[k] >= RESOLVED_PEAK_SHARE * every_step and n_pulse >= PULSE_SAMPLES)
        )
        rows.append(
            {
                "car": name,
                "train": c.get("train", ""),
                "peak_g": _f(a[k]) if a.size else None,
                "peak_time_s": _f(t[k]) if a.size else None,
                "peak_every_step_g": every_step,
                "mean_g": _f(mean),
                "pulse_start_s": start,
                "pulse_end_s": end,
                "exceeds_limit": bool(mean > limit_g),
                "pulse_samples": n_pulse,
                "resolved": bool(resolved),
                "peak_above_limit": bool(a.size and a[k] > limit_g),
            }
        )
    return {
        "limit_g": float(limit_g),
        "pulse_threshold_g": float(pulse_threshold_g),
        "limit_basis": LIMIT_BASIS,
        "mean_definition": MEAN_DEFINITION,
        "cars": rows,
        "cars_over_limit": [r["car"] for r in rows if r["exceeds_limit"]],
        "cars_unresolved": [r["car"] for r in rows if not r["resolved"] and not r["exceeds_limit"]],
    }


def strokes(summary: Mapping[str, Any], elements: pd.DataFrame | None = None) -> dict[str, Any]:
    events = summary.get("events", [])
    exceeded_at: dict[str, float] = {}
    solid_at: dict[str, float] = {}
    for ev in events:
        if ev["kind"] == "stroke_limit_exceeded":
            exceeded_at.setdefault(ev["where"], ev["time_s"])
        elif ev["kind"] == "solid_contact":
            solid_at.setdefault(ev["where"], ev["time_s"])
    max_at: dict[tuple[str, str], float] = {}
    if elements is not None and len(elements):
        for iface, sub in elements.groupby("interface", sort=False):
            names, t, d = wide_arrays(sub, "element", "deflection_mm")
            if d.size:
                for j, k in enumerate(np.argmax(d, axis=0)):
                    max_at[(str(iface), names[j])] = float(t[k])
    rows = []
    for i in summary.get("interfaces", []):
        for e in i.get("elements", []):
            cap = e.get("capacity_mm")
            if cap is None or not cap > 0:
                continue
            full = f"{i['name']}/{e['name']}"
            used = 100.0 * e["max_deflection_mm"] / cap
            rows.append(
                {
                    "interface": i["name"],
                    "element": e["name"],
                    "kind": e["kind"],
                    "max_deflection_mm": _f(e["max_deflection_mm"]),
                    "capacity_mm": _f(cap),
                    "used_percent": _f(used),
                    "max_at_s": _f(max_at.get((i["name"], e["name"]))),
                    "exceeded": bool(e.get("limit_exceeded")),
                    "exceeded_at_s": _f(exceeded_at.get(full)),
                    "solid": full in solid_at,
                    "solid_at_s": _f(solid_at.get(full)),
                }
            )
    return {
        "elements": rows,
        "exceedances": [
            {"interface": r["interface"], "element": r["element"], "kind": r["kind"], "time_s": r["exceeded_at_s"], "used_percent": r["used_percent"]}
            for r in rows
            if r["exceeded"]
        ],
    }


def energy(summary: Mapping[str, Any]) -> dict[str, Any]:
    e0 = (summary.get("energy_kJ") or {}).get("initial") or 0.0
    ifaces = [(i["name"], float(i.get("energy_kJ") or 0.0)) for i in summary.get("interfaces", [])]
    total = sum(e for _, e in ifaces)

    def share(x: float, of: float) -> float | None:
        return _f(100.0 * x / of) if of > 0 else None

    kinds = [(k, float(v or 0.0)) for k, v in (summary.get("energy_by_element_kind_kJ") or {}).items()]
    kinds.sort(key=lambda kv: -kv[1])
    return {
        "total_absorbed_kJ": _f(total),
        "initial_kJ": _f(e0),
        "by_interface": [
            {"interface": n, "energy_kJ": _f(e), "share_percent": share(e, total), "of_initial_percent": share(e, e0)} for n, e in ifaces
        ],
        "by_kind": [
            {"kind": k, "energy_kJ": _f(e), "share_percent": share(e, total), "of_initial_percent": share(e, e0)} for k, e in kinds
        ],
    }


def solid_contacts(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for ev in summary.get("events", []):
        if ev["kind"] != "solid_contact":
            continue
        iface, el = _split(ev["where"])
        d = out.setdefault(iface, {"interface": iface, "first_time_s": ev["time_s"], "elements": []})
        d["first_time_s"] = min(d["first_time_s"], ev["time_s"])
        if el not in d["elements"]:
            d["elements"].append(el)
    order = {i["name"]: k for k, i in enumerate(summary.get("interfaces", []))}
    return sorted(out.values(), key=lambda d: order.get(d["interface"], 1 << 30))


def fractures(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for ev in summary.get("events", []):
        if ev["kind"] == "bolt_fractured":
            iface, el = _split(ev["where"])
            out.append({"time_s": _f(ev["time_s"]), "interface": iface, "element": el})
    return out


def assess(
    summary: Mapping[str, Any],
    cars: pd.DataFrame,
    elements: pd.DataFrame | None = None,
    decel_limit_g: float = DEFAULT_DECEL_LIMIT_G,
    pulse_threshold_g: float = DEFAULT_PULSE_THRESHOLD_G,
) -> dict[str, Any]:
    """The assessment of a run from its ``summary.json`` content (without ``assessment``) and
    its ``cars`` (and ``elements``) tables in the results-folder form."""
    if not decel_limit_g > 0:
        raise ValueError(f"the deceleration limit must be positive, got {decel_limit_g}")
    st = strokes(summary, elements)
    dec = deceleration(cars, summary, decel_limit_g, pulse_threshold_g)
    sol = solid_contacts(summary)
    fr = fractures(summary)
    findings = []
    if st["exceedances"]:
        findings.append(
            f"{len(st['exceedances'])} element(s) beyond their stroke capacity: "
            + ", ".join(f"{x['interface']}/{x['element']}" for x in st["exceedances"])
        )
    if dec["cars_over_limit"]:
        findings.append(f"mean deceleration above {decel_limit_g:g} g: " + ", ".join(dec["cars_over_limit"]))
    if dec["cars_unresolved"]:
        findings.append(
            "deceleration not resolved by the output samples (peak over every step above the limit, "
            f"sampled peak below {RESOLVED_PEAK_SHARE:.0%} of it or fewer than {PULSE_SAMPLES} samples in the pulse): "
            + ", ".join(dec["cars_unresolved"])
            + "; run again with a shorter output_dt"
        )
    if fr:
        findings.append(f"{len(fr)} shear-bolt fracture(s)")
    return {
        "strokes": st,
        "deceleration": dec,
        "energy": energy(summary),
        "solid_contact": sol,
        "fractures": fr,
        "passed": not st["exceedances"] and not dec["cars_over_limit"] and not dec["cars_unresolved"],
        "findings": findings or ["no stroke exceedance, no car above the deceleration limit"],
    }


def decel_limit_of(summary: Mapping[str, Any]) -> float | None:
    a = summary.get("assessment")
    return None if not a else float(a["deceleration"]["limit_g"])


__all__: Sequence[str] = ["assess", "DEFAULT_DECEL_LIMIT_G", "DEFAULT_PULSE_THRESHOLD_G", "LIMIT_BASIS"]
