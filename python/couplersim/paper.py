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


@dataclass
class BrakeBound:
    """The least brake energy a train-to-train collision can end with, from momentum alone.

    The standing train's friction is at most ``mu_max`` x its weight (``friction_n``), so the
    momentum P0 of the moving train takes at least P0 / friction_n to remove and the centre of
    mass of both trains (mass M) travels at least P0^2 / (2 M friction_n). The brakes work on the
    standing train's travel, which is the centre of mass's travel less m_moving / M times the
    closure D of the two trains' centres of mass (the couplers' compression, weighted by the
    mass behind each interface). With constant friction and cars that slide only forward:

        W_brakes >= P0^2 / (2 M) - friction_n * (m_moving / M) * D.

    D cannot exceed ``closure_max_m``: every coupler element with a stroke limit (rubber,
    hydraulic buffer, tube) fully used, which is generous (the rubber and hydraulic buffers
    recover).
    """

    inelastic_j: float  # P0^2 / (2 M): the trains' kinetic energy at a common speed
    friction_n: float
    moving_share: float  # m_moving / M
    closure_max_m: float
    closure_run_m: float  # D at the end of the run

    def least_brakes_j(self, closure_m: float) -> float:
        return self.inelastic_j - self.friction_n * self.moving_share * closure_m

    def closure_needed_m(self, brakes_j: float) -> float:
        return (self.inelastic_j - brakes_j) / (self.friction_n * self.moving_share)


def brake_bound(model: Any, s: dict[str, Any]) -> BrakeBound:
    """The bound for a train-to-train model and its core summary (the moving train is the one
    whose cars move at the start; the standing one is braked)."""
    cars = {c.name: c for c in model.cars}
    moving = {c.name for c in model.cars if c.velocity != 0.0}
    standing = [c for c in model.cars if c.name not in moving]
    m_a = sum(cars[n].mass for n in moving)
    m_b = sum(c.mass for c in standing)
    p0 = sum(cars[n].mass * cars[n].velocity for n in moving)
    mu_max = max(
        max(list(f.mu) + ([f.static_mu] if f.static_mu is not None else []))
        for f in (model.friction[c.friction] for c in standing if c.braked)
    )
    friction_n = mu_max * model.gravity * sum(c.mass for c in standing if c.braked)
    x = {c["name"]: c["final_displacement_m"] for c in s["cars"]}
    closure_run = sum(cars[n].mass * x[n] for n in moving) / m_a - sum(c.mass * x[c.name] for c in standing) / m_b
    # track order from rear to front: each interface joins `rear` to `front`
    ahead = {i["rear"]: i["front"] for i in s["interfaces"]}
    order = [next(n for n in cars if n not in ahead.values())]
    while order[-1] in ahead:
        order.append(ahead[order[-1]])
    capacity: dict[str, float] = {}
    for e in s["elements"]:
        capacity[e["interface"]] = capacity.get(e["interface"], 0.0) + (e["capacity_m"] or 0.0)
    closure_max = 0.0
    behind_a = behind_b = 0.0
    for name in order[:-1]:
        behind_a += cars[name].mass if name in moving else 0.0
        behind_b += cars[name].mass if name not in moving else 0.0
        iface = f"{name}-{ahead[name]}"
        closure_max += (behind_a / m_a - behind_b / m_b) * capacity.get(iface, 0.0)
    total = m_a + m_b
    return BrakeBound(p0 * p0 / (2 * total), friction_n, m_a / total, closure_max, closure_run)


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
        "- tube force beyond the tested 180 mm: rising linearly to 2 x the plateau at the end of the 400 mm stroke (the paper: the characteristic \"can be doubled\" by the outer tube's design), from a sweep (1.0 to 3.0) against Table 2; a flat 400 mm plateau puts the whole 15 km/h crush on four interfaces, which go solid (about 3000 kN, 1157 mm) where the paper stays near 1000 kN and 426-468 mm;",
        "- end-coupler tube = 1.45 x the intermediate tube in force, from a sweep (1.0 to 2.0) against Table 2 (it sets the 15 km/h final energy) and the finding that the front rubber buffers go solid (so the end tube must hold more than the rubber's solid force, about 1180 kN);",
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
    heavy: Run | None = None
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
            heavy = r
            lines += ["", "Findings of the paper (§3.5), checked on our run:", "", "| finding | reproduced | detail |", "| --- | --- | --- |"]
            for what, ok, detail in findings_25kmh(s):
                lines.append(f"| {what} | {'—' if ok is None else 'yes' if ok else 'NO'} | {detail} |")
    assert heavy is not None
    lines += ["", "## Reading the differences", ""] + _reading(heavy)
    return "\n".join(lines)


def _least_mean_friction(heavy: Run) -> float:
    m = heavy.scenario.model
    return sum(c.mass * c.velocity for c in m.cars) / heavy.scenario.options["t_end"]


def _reading(heavy: Run) -> list[str]:
    s = heavy.summary
    b = brake_bound(heavy.scenario.model, s)
    paper_w = PAPER_TABLE_3["brakes"] * 1e3
    need, need10 = b.closure_needed_m(paper_w), b.closure_needed_m(1.1 * paper_w)
    return [
        "Where a category misses its target the table says so; nothing here is tuned to hide it.",
        "",
        "**The 15 km/h case** (Table 2) meets the 10 % target for the couplers, the brakes and the",
        "final energy after the calibration above. Its car-body figure (18 kJ) is not reached: our",
        "bodies stay elastic. A body that yields at 15 km/h would yield more at 25 km/h, where every",
        "interface force is higher, yet the paper's bodies take less there (3.2 kJ); no single",
        "body curve gives both, and the calibration keeps the bodies elastic as the paper describes",
        "them at 25 km/h (\"small and linear except in the cab\").",
        "",
        "**The 25 km/h case** (Table 3) misses on the couplers and the brakes, and no choice of",
        "component data within the paper's facts can fix that. Momentum alone bounds the brakes'",
        "share (`paper.BrakeBound`, tested exact on two cars with a rigid-plastic coupler): the",
        f"standing train's friction (at most {b.friction_n / 1e3:.0f} kN at mu = 0.15) needs at least P0 / F",
        "to take the moving train's momentum, the trains' centre of mass travels at least",
        "P0^2 / (2 M F) meanwhile, and the brakes work on that travel less half the closure D of the",
        "two trains' centres of mass (the couplers' compression weighted by the mass behind each",
        "interface). So W_brakes >= P0^2 / (2 M) - F D / 2 for a constant coefficient (a coefficient",
        "falling with speed changes little: the paper's trains are all but stopped at 5 s, so the",
        f"friction must average at least P0 / 5 s = {_least_mean_friction(heavy) / 1e3:.0f} kN over the run):",
        "",
        "| | value |",
        "| --- | ---: |",
        f"| P0^2 / (2 M): kinetic energy at a common speed | {b.inelastic_j / 1e3:.1f} kJ |",
        f"| D with every rubber, hydraulic buffer and tube used to its limit | {b.closure_max_m:.2f} m |",
        f"| least brake energy at that D | {b.least_brakes_j(b.closure_max_m) / 1e3:.1f} kJ |",
        f"| D the paper's {PAPER_TABLE_3['brakes']:.1f} kJ needs | {need:.2f} m ({100 * need / b.closure_max_m:.0f} % of the limit) |",
        f"| D needed to come within 10 % of it ({1.1 * PAPER_TABLE_3['brakes']:.1f} kJ) | {need10:.2f} m ({100 * need10 / b.closure_max_m:.0f} % of the limit) |",
        f"| our run: D, brakes, bound at our D | {b.closure_run_m:.2f} m, {s['friction_j'] / 1e3:.1f} kJ, {b.least_brakes_j(b.closure_run_m) / 1e3:.1f} kJ |",
        "",
        "The paper's brake figure needs more compression than every coupler of both trains can give,",
        "and even 10 % above it needs nearly every tube of both trains crushed to its end, against",
        "the paper's own findings that the load concentrates near the impact and only the second",
        "car's tube exceeds its limit. With the trains' masses from the initial energies and the",
        "friction coefficient the paper states, Table 3's split between couplers and brakes is out",
        "of reach of any reconstruction; we report it as not reproduced rather than bend a",
        "component to it.",
        "",
        "**The front hydraulic buffers** stroke fully in our 25 km/h run, where the paper's barely",
        "move. In series with the rubber and the tube, the hydraulic buffer carries the coupler's",
        "force at whatever stroke speed its map gives for that force; the 5.6 km/h rig test (81.1 t",
        "stopped within its stroke, about 1 MN on average) shows it gives way at forces below those",
        "the front couplers carry at 25 km/h. It could only stay still if its force were read at the",
        "coupler's total closing speed rather than its own stroke speed, which would break the",
        "series equilibrium the engine solves.",
        "",
        "**At 5 s** our standing train still slides at up to "
        + f"{max(c['final_speed_mps'] for c in s['cars']) * 3.6:.2f} km/h and the moving train's cars drift back at up to "
        + f"{-min(c['final_speed_mps'] for c in s['cars']) * 3.6:.2f} km/h after rebounding (unbraked, they",
        "keep their rebound speed), so the final energy is above the paper's 0.8 kJ and the \"all cars",
        "stop\" row reads NO; the paper notes its collision was not complete at 5 s either. The flat-",
        "plateau tubes of the previous calibration ended at 0.2 kJ but put 2752 kJ (+13 %) into the",
        "15 km/h couplers; the second stage trades the one for the other.",
        "",
    ]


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
