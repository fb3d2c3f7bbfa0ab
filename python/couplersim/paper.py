"""Our figures against the paper's: the component (rig) tests and the two train cases.

`couplersim paper-table` runs the shipped scenarios (scenarios/rig/ and scenarios/paper/) and
writes a markdown comparison (default: docs/paper-comparison.md) that states what was
calibrated, to what, and how far each figure lands. The component data are reconstructed from
the paper's stated facts (library/reference/reconstruct.py), so the comparison is a check of the
reconstruction and of the train model, not a validation against test data.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .result import Result
from .scenario import Scenario, load
from .simulation import simulate

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"

#: Table 2 (developed program) and Table 3 of the paper, kJ.
PAPER_TABLE_2 = {"initial": 4411.1, "final": 4.3, "buffers": 2443.5, "car_bodies": 18.0, "brakes": 1946.0}
PAPER_TABLE_3 = {"initial": 11362.7, "final": 0.8, "buffers": 7742.2, "car_bodies": 3.2, "brakes": 3615.9}


@dataclass
class Run:
    scenario: Scenario
    result: Result

    @property
    def summary(self) -> dict[str, Any]:
        return self.result.summary


def run(path: str | Path) -> Run:
    sc = load(path)
    return Run(sc, simulate(sc.model, **sc.options))


def energy_kj(s: dict[str, Any]) -> dict[str, float]:
    """The paper's energy categories from a core summary, kJ."""
    return {
        "initial": s["initial_energy_j"] / 1e3,
        "final": s["final_kinetic_j"] / 1e3,
        "buffers": s["absorbed_couplers_j"] / 1e3,
        "car_bodies": s["absorbed_car_bodies_j"] / 1e3,
        "brakes": s["friction_j"] / 1e3,
        "balance_error_percent": 100 * s["balance_error"],
    }


def element(s: dict[str, Any], suffix: str) -> dict[str, Any]:
    return next(e for e in s["elements"] if e["name"].endswith(suffix))


# ------------------------------------------------------------------ rig facts
@dataclass
class Fact:
    what: str
    paper: float | str
    ours: float | str
    unit: str
    ok: bool


def _within(ours: float, paper: float, tol: float = 0.05) -> bool:
    return abs(ours - paper) <= tol * abs(paper)


def rig_facts() -> list[Fact]:
    """The facts the paper states about its component tests, from our rig scenarios."""
    facts: list[Fact] = []
    rig = SCENARIOS / "rig"
    # rubber buffer: speed independent; 1180 kN at 7.0 km/h where it goes solid
    peaks = {}
    for path in sorted(rig.glob("rubber_buffer_*kmh.toml")):
        r = run(path)
        v = r.scenario.collision["speed_kmh"]
        rub = element(r.summary, "rubber_buffer")
        solid = any(e["kind"] == "solid_contact" for e in r.summary["events"])
        peaks[v] = (rub["peak_force_n"] / 1e3, rub["max_deflection_m"] * 1e3, solid)
    v_max = max(peaks)
    pk, dmax, solid = peaks[v_max]
    facts.append(Fact(f"rubber buffer peak force at {v_max:.1f} km/h", 1180.0, round(pk, 1), "kN", _within(pk, 1180.0)))
    facts.append(Fact(f"rubber buffer solid at {v_max:.1f} km/h", "yes", "yes" if solid else "no", "", solid))
    below = [v for v, (_, _, s) in peaks.items() if s and v < v_max]
    facts.append(Fact("rubber buffer solid below 7.0 km/h", "no", ", ".join(f"{v:.1f}" for v in below) or "no", "", not below))
    # hydraulic buffer at 2.0 km/h: 51 mm, 280 kN, 12 kJ; 5.6 km/h within its capacity
    r2 = run(rig / "hydraulic_buffer_2.0kmh.toml")
    h = element(r2.summary, "hydraulic_buffer")
    facts.append(Fact("hydraulic buffer stroke at 2.0 km/h", 51.0, round(h["max_deflection_m"] * 1e3, 2), "mm", _within(h["max_deflection_m"] * 1e3, 51.0)))
    facts.append(Fact("hydraulic buffer peak force at 2.0 km/h", 280.0, round(h["peak_force_n"] / 1e3, 1), "kN", _within(h["peak_force_n"] / 1e3, 280.0)))
    facts.append(Fact("hydraulic buffer energy absorbed at 2.0 km/h", 12.0, round(h["dissipated_j"] / 1e3, 2), "kJ", _within(h["dissipated_j"] / 1e3, 12.0)))
    r56 = run(rig / "hydraulic_buffer_5.6kmh.toml")
    h56 = element(r56.summary, "hydraulic_buffer")
    used = h56["max_deflection_m"] / h56["capacity_m"]
    facts.append(Fact("hydraulic buffer stroke used at 5.6 km/h (its capacity)", "~100 %", f"{100 * used:.1f} %", "", 0.9 <= used <= 1.0 and not h56["limit_exceeded"]))
    # intermediate coupler at 14.7 km/h
    ri = run(rig / "intermediate_coupler_14.7kmh.toml")
    s = ri.summary
    tube = element(s, "intermediate_tube")
    rub = element(s, "rubber_buffer")
    # the rubber is most compressed when the tube starts: the force drops to the plateau after
    triggered = any(e["kind"] == "tube_triggered" for e in s["events"])
    rubber_at_trigger = rub["max_deflection_m"] * 1e3 if triggered else float("nan")
    plastic = (tube["max_deflection_m"] - tube["peak_force_n"] / 400e6) * 1e3
    facts.append(Fact("intermediate coupler: rubber deflection when the tube starts", 52.0, round(rubber_at_trigger, 2), "mm", _within(rubber_at_trigger, 52.0)))
    facts.append(Fact("intermediate coupler: force when the tube starts (peak)", 867.0, round(s["interfaces"][0]["peak_force_n"] / 1e3, 1), "kN", _within(s["interfaces"][0]["peak_force_n"] / 1e3, 867.0)))
    facts.append(Fact("intermediate coupler: tube plastic stroke", 180.0, round(plastic, 2), "mm", _within(plastic, 180.0)))
    # energy taken up by rubber and tube when the mass has stopped (least kinetic energy)
    taken = (s["initial_energy_j"] - float(ri.result.energy["kinetic_J"].min())) / 1e3
    facts.append(Fact("intermediate coupler: kinetic energy taken up when the mass stops", 170.9, round(taken, 2), "kJ", _within(taken, 170.9)))
    return facts


# ------------------------------------------------------------------ train findings
def findings_25kmh(s: dict[str, Any]) -> list[tuple[str, bool | None, str]]:
    """The paper's findings on the 25 km/h case, checked on a core summary (None: a row for
    information, not a finding)."""
    out: list[tuple[str, bool | None, str]] = []
    solid = {e["where"] for e in s["events"] if e["kind"] == "solid_contact"}
    fronts = [n for n in solid if n.split("/")[-1] in ("A1.rubber_buffer", "B1.rubber_buffer")]
    out.append(("the front couplers' rubber buffers go solid", len(fronts) == 2, ", ".join(sorted(fronts)) or "none"))
    hyd = [e for e in s["elements"] if e["kind"] == "hydraulic_buffer"]
    used = [e["max_deflection_m"] / e["capacity_m"] for e in hyd]
    out.append(("the front couplers' hydraulic buffers barely stroke (< 25 % of their stroke)", bool(used) and max(used) < 0.25, ", ".join(f"{100 * u:.0f} %" for u in used)))
    by_kind = s["energy_by_kind_j"]
    tubes = by_kind.get("deformation_tube", 0.0)
    share = tubes / max(s["absorbed_couplers_j"], 1e-9)
    out.append(("the tubes absorb most of the couplers' energy", share > 0.5, f"{100 * share:.0f} % of {s['absorbed_couplers_j'] / 1e3:.0f} kJ"))
    inter = [e for e in s["elements"] if e["kind"] == "deformation_tube" and "intermediate" in e["name"]]
    near = [e for e in inter if e["interface"] in ("A2-A1", "B1-B2")]
    far = [e for e in inter if e["interface"] in ("A10-A9", "B9-B10")]
    e_near = sum(e["work_j"] for e in near) / max(len(near), 1)
    e_far = sum(e["work_j"] for e in far) / max(len(far), 1)
    out.append(("the load concentrates on the cars near the impact", e_near > 5 * e_far, f"tube energy next to the impact {e_near / 1e3:.0f} kJ, at the train ends {e_far / 1e3:.0f} kJ"))
    second = [e["name"] for e in near if e["limit_exceeded"]]
    out.append(("the second car's 400 mm tube exceeds its limit", bool(second), ", ".join(second) or "not exceeded"))
    exceeded = [e["name"] for e in s["elements"] if e["limit_exceeded"]]
    out.append(("(for information: every element over its limit)", None, ", ".join(exceeded) or "none"))
    speeds = [abs(c["final_speed_mps"]) * 3.6 for c in s["cars"]]
    out.append(("all cars stop (speed below 0.5 km/h at the end)", max(speeds) < 0.5, f"largest final speed {max(speeds):.2f} km/h"))
    starts = {e["where"]: e["time_s"] for e in reversed(s["events"]) if e["kind"] == "car_sliding"}
    b = [starts.get(f"B{i}") for i in range(1, 11)]
    lag = all(x is not None for x in b) and all(b[i] < b[i + 1] for i in range(9))
    out.append(("the standing train's cars start one after another, behind the brakes", lag, ", ".join(f"B{i + 1} {t * 1e3:.0f} ms" for i, t in enumerate(b) if t is not None)))
    return out


def _pct(ours: float, paper: float) -> str:
    if paper == 0:
        return "—"
    return f"{100 * (ours - paper) / paper:+.1f} %"


def energy_table(ours: dict[str, float], paper: dict[str, float]) -> list[str]:
    rows = ["| energy | paper (kJ) | couplersim (kJ) | difference |", "| --- | ---: | ---: | ---: |"]
    names = {"initial": "initial energy", "final": "final (kinetic) energy", "buffers": "absorbed by the couplers (buffers)", "car_bodies": "absorbed by the car bodies", "brakes": "dissipated by the brakes"}
    for k, label in names.items():
        rows.append(f"| {label} | {paper[k]:.1f} | {ours[k]:.1f} | {_pct(ours[k], paper[k])} |")
    rows.append(f"| energy balance error | 0 % | {ours['balance_error_percent']:.2e} % | |")
    return rows


def build(progress: Callable[[str], None] = lambda s: None) -> str:
    lines = [
        "# couplersim against the paper",
        "",
        "Written by `couplersim paper-table` (python/couplersim/paper.py) from the shipped scenarios.",
        "The component curves are **reconstructed** from the facts the paper states",
        "(library/reference/reconstruct.py; every item's `[provenance]` says how); the paper's own",
        "curve data are not published. Reaching the paper's figures with them is a **calibration**.",
        "",
        "## What was calibrated, to what",
        "",
        "- rubber buffer stroke: so that 20.5 t at 7.0 km/h just reaches solid contact (paper: fully compressed at 7.0 km/h, ~1180 kN);",
        "- rubber loading curve through (52 mm, 867 kN): the rubber-only part of the intermediate-coupler test;",
        "- hydraulic buffer: c0 from the 280 kN peak at 2.0 km/h; the rise of the damping along the stroke (beta) fitted to the 51 mm stroke at 2.0 km/h; stroke capacity = 1.02 x the 5.6 km/h stroke;",
        "- tube plateau (824 kN) fitted so that the 14.7 km/h intermediate-coupler test deforms the tube by 180 mm of its own stroke;",
        "- end-coupler tube = 1.15 x the intermediate tube in force, from a sweep (1.0, 1.15, 1.3, 1.6) against Tables 2 and 3 and the finding that the second car's tube, not the front one, exceeds its limit;",
        "- car-body end: elastic 200 kN/mm up to 8000 kN (the paper: collapse only under a very large load, linear at 25 km/h), from a sweep of the collapse force (1150, 2500, 6000, 8000 kN) against Tables 2 and 3;",
        "- car masses from the initial energies of Tables 2 and 3 (50.815 t and 47.124 t per car); friction 0.15 as the paper states.",
        "",
        "Not calibrated (illustrative, stated in the items): unloading curve (0.45 x loading), k_eq, solid and tension stiffnesses, gas spring and breakaway of the hydraulic buffer, shear bolts (10000 kN, no fracture: the paper reports none).",
        "",
        "## Component tests (rig scenarios, target: within 5 %)",
        "",
        "| fact | paper | couplersim | unit | within target |",
        "| --- | ---: | ---: | --- | --- |",
    ]
    progress("rig tests")
    for f in rig_facts():
        lines.append(f"| {f.what} | {f.paper} | {f.ours} | {f.unit} | {'yes' if f.ok else 'NO'} |")
    for name, table, paper in [("verification_15kmh", "Table 2", PAPER_TABLE_2), ("heavy_collision_25kmh", "Table 3", PAPER_TABLE_3)]:
        progress(name)
        r = run(SCENARIOS / "paper" / f"{name}.toml")
        s = r.summary
        ours = energy_kj(s)
        peak = max(i["peak_force_n"] for i in s["interfaces"]) / 1e3
        disp = max(i["max_deflection_m"] for i in s["interfaces"]) * 1e3
        lines += ["", f"## {r.scenario.title}", "", f"Paper {table}; targets: initial within 0.1 %, each category within 10 %, balance error < 0.01 %.", ""]
        lines += energy_table(ours, paper)
        lines += ["", f"Peak interface force {peak:.0f} kN (paper: about 1000 kN at 15 km/h); largest interface deflection {disp:.0f} mm (paper, 15 km/h: 426–468 mm).", ""]
        st = s["solver"]
        lines.append(f"Solver: {st['method']}, {st['steps']} steps, {st['rhs_evaluations']} evaluations, wall time {st['wall_time_s']:.2f} s.")
        if name == "heavy_collision_25kmh":
            lines += ["", "Findings of the paper (§3.5), checked on our run:", "", "| finding | reproduced | detail |", "| --- | --- | --- |"]
            for what, ok, detail in findings_25kmh(s):
                lines.append(f"| {what} | {'—' if ok is None else 'yes' if ok else 'NO'} | {detail} |")
    lines += [
        "",
        "## Reading the differences",
        "",
        "Where a category misses its target the table says so; nothing here is tuned to hide it.",
        "The train cases depend on data the paper does not give (the car-body curve, the end-coupler",
        "tube, how the trains' couplers meet); see the open issue notes for the state of this calibration.",
        "",
    ]
    return "\n".join(lines)


def main(out: str | os.PathLike[str] | None = None) -> int:
    text = build(progress=lambda s: print(f"running {s} ...", flush=True))
    path = Path(out) if out else REPO / "docs" / "paper-comparison.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)
    print(text)
    print(f"\nwritten to {path}")
    return 0
