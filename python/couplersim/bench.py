"""The benchmark suite behind ``couplersim bench`` (issue 5).

Cases (all timings are wall times of in-process runs, ``time.perf_counter`` around
:func:`couplersim.simulate` / :func:`couplersim.simulate_many`, model building excluded; the
median of ``repeat`` runs):

* **B1** — the paper's 25 km/h heavy collision (``scenarios/paper/heavy_collision_25kmh.toml``,
  10 + 10 cars, 5 s) with RK4 at the largest step of :data:`RK4_DTS` and with the adaptive
  Dormand–Prince solver at the loosest ``rtol`` of :data:`DOPRI5_RTOLS` that keep
  ``|balance error| <= 1e-4``.
* **B2** — the same model through the SciPy reference implementation
  (``benchmarks/scipy_reference.py``, ``simulate_reference(model_dict, t_end, rtol, atol)``)
  and through couplersim at the same tolerances, side by side in one run: speed ratio and
  agreement of peak forces and energies. Reported as not available (with the reason) when
  the reference is missing or fails.
* **B3** — a uniform train of 10, 100 and 1000 cars (45 t, intermediate couplers rubber
  buffer + deformation tube of the reference library, front end coupler) at 10 km/h into a
  rigid wall, 1 s, dopri5 rtol 1e-5: cost per car per simulated second.
* **B4** — a batch of ``runs`` variants of the heavy collision (speed 20–30 km/h, car masses
  ±10 %, tube force levels ±10 %) through :func:`couplersim.simulate_many` on one thread and
  on all cores, in turn over four slices of the batch: runs per second and the speed-up.

``quick=True`` makes everything small (one run each; the heavy collision of B1, B2 and B4 over
its first impact only, 0.05 s; B3 with 10 and 100 cars over 0.2 s; B4 20 runs) so that a test
can run it in seconds. Its figures are not comparable with the targets.

B1 runs every dopri5 tolerance once (the loosest that passes is the one timed and used for B2
and B4, as the issue asks; ``fastest_passing`` records the fastest that passes, which with
event location need not be the loosest) and the RK4 steps from the largest down to the first
that passes.

>>> from couplersim import bench
>>> report = bench.run(quick=True)          # doctest: +SKIP
>>> bench.write_json(report, "bench.json")  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import importlib.util
import json
import math
import os
import platform
import random
import statistics
import subprocess
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._io import write_text_atomic

#: balance-error criterion of B1 (relative to the initial energy)
BALANCE_LIMIT = 1e-4
#: RK4 steps tried in B1 (s), largest first. Steps end on located switches, so RK4 stays
#: stable and accurate well beyond the stability limit of the stiffest elastic contact;
#: ``agreement_with_adaptive`` in the report shows how close it stays to the adaptive run.
RK4_DTS = (8e-3, 4e-3, 2e-3, 1e-3, 4e-4, 2e-4, 1e-4, 5e-5)
#: dopri5 relative tolerances tried in B1, loosest first
DOPRI5_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6)
#: absolute tolerance of the adaptive runs (m, m/s); couplersim's default
ATOL = 1e-9
#: B2 agreement limit (relative)
AGREEMENT_LIMIT = 5e-3
#: B3 train lengths
B3_CARS = (10, 100, 1000)
B3_CARS_QUICK = (10, 100)
B3_T_END = 1.0
B3_RTOL = 1e-5
B3_CAR_MASS_T = 45.0
B3_SPEED_KMH = 10.0
#: B4 defaults
B4_RUNS = 1000
B4_RUNS_QUICK = 20
B4_SEED = 5
#: B4 times one thread and all cores in turn over this many slices of its batch
B4_ROUNDS = 4
#: the repetitions of each timing (default; quick: 1)
REPEAT = 3
#: a timing stops repeating once it has spent this long (s); it always makes one run
TIME_BUDGET_S = 60.0
#: simulated time of the heavy collision in B1, B2 and B4 with quick (s): the first impact
QUICK_T_END = 0.05
QUICK_B2_T_END = 0.05
#: simulated time of B3 with quick (s)
QUICK_B3_T_END = 0.2

HEAVY_SCENARIO = Path("scenarios") / "paper" / "heavy_collision_25kmh.toml"
REFERENCE_FILE = Path("benchmarks") / "scipy_reference.py"

#: the targets of issue 5 (on a 2-core machine)
TARGETS: dict[str, dict[str, Any]] = {
    "B1.adaptive": {"what": "median wall time, dopri5", "op": "<=", "value": 0.020, "unit": "s"},
    "B1.rk4": {"what": "median wall time, RK4", "op": "<=", "value": 0.200, "unit": "s"},
    "B2": {"what": "speed ratio reference / couplersim", "op": ">=", "value": 300.0, "unit": "x"},
    "B3": {"what": "cost growth 10 -> 1000 cars", "op": "<", "value": 1.5, "unit": "x"},
    "B4": {"what": "speed-up all cores / 1 core", "op": ">=", "value": 1.7, "unit": "x"},
}

Printer = Callable[[str], None]


def _print(msg: str) -> None:
    print(msg, flush=True)


# --------------------------------------------------------------------------- helpers


def repo_root() -> Path:
    """The couplersim checkout: the first of the package's parents and the working directory
    (and its parents) that holds the shipped heavy-collision scenario."""
    here = Path(__file__).resolve()
    candidates = [*here.parents, Path.cwd().resolve(), *Path.cwd().resolve().parents]
    for c in candidates:
        if (c / HEAVY_SCENARIO).is_file():
            return c
    raise FileNotFoundError(
        f"cannot find {HEAVY_SCENARIO} (run couplersim bench from a couplersim checkout)"
    )


@dataclass
class Timing:
    """Wall times of repeated runs and the outcome of the last one."""

    samples: list[float]
    last: Any

    @property
    def median_s(self) -> float:
        return float(statistics.median(self.samples))


def _timed(fn: Callable[[], Any], repeat: int, budget_s: float = TIME_BUDGET_S, first: tuple[float, Any] | None = None) -> Timing:
    """Run ``fn`` up to ``repeat`` times (at least once; no new run once ``budget_s`` is
    spent), timing each with ``perf_counter``. ``first``: an already measured run (time,
    outcome) counted as the first sample."""
    samples: list[float] = []
    last: Any = None
    if first is not None:
        samples.append(first[0])
        last = first[1]
    while len(samples) < max(1, repeat) and (not samples or sum(samples) < budget_s):
        t0 = time.perf_counter()
        last = fn()
        samples.append(time.perf_counter() - t0)
    return Timing(samples, last)


def _git_commit(root: Path) -> dict[str, Any]:
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=20, check=True).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        # porcelain lines are "XY path": two status letters, a space, the path
        changed = [line[3:] for line in git("status", "--porcelain", "--untracked-files=no").splitlines() if line.strip()]
        return {"commit": commit, "dirty": bool(changed), "modified_files": changed}
    except Exception as e:  # no git, not a checkout
        return {"commit": None, "dirty": None, "reason": f"{type(e).__name__}: {e}"}


def build_info(root: Path) -> dict[str, Any]:
    """The compiled core in use: its file, when it was built, and whether a Rust source of the
    checkout is newer (then the figures are not those of the checked-out code)."""
    from . import _core

    ext = Path(getattr(_core, "__file__", "") or "")
    if not ext.is_file():
        return {"extension": None, "built": None, "stale": None}
    built = ext.stat().st_mtime
    newer = sorted(
        str(p.relative_to(root))
        for p in (root / "crates").rglob("*")
        if p.is_file() and p.suffix in (".rs", ".toml") and p.stat().st_mtime > built
    ) if (root / "crates").is_dir() else []
    return {
        "extension": str(ext),
        "built": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(built)),
        "stale": bool(newer),
        "newer_sources": newer[:20],
    }


def machine() -> dict[str, Any]:
    """nproc, Python, platform of this machine."""
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count() or 1
    try:
        load = list(os.getloadavg())
    except (AttributeError, OSError):
        load = None
    return {
        "nproc": usable,
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "load_average_at_start": load,
    }


def _fmt_s(s: float | None) -> str:
    if s is None or not math.isfinite(s):
        return "-"
    if s < 1e-3:
        return f"{s * 1e6:.0f} us"
    if s < 1.0:
        return f"{s * 1e3:.1f} ms"
    return f"{s:.2f} s"


def _met(key: str, value: float | None) -> bool | None:
    if value is None or not math.isfinite(value):
        return None
    t = TARGETS[key]
    return {"<=": value <= t["value"], ">=": value >= t["value"], "<": value < t["value"]}[t["op"]]


def _target_text(key: str) -> str:
    t = TARGETS[key]
    v = t["value"]
    shown = _fmt_s(v) if t["unit"] == "s" else f"{v:g}x"
    return f"{t['op']} {shown}"


# --------------------------------------------------------------------------- models


def heavy_collision(root: Path) -> Any:
    """The shipped 25 km/h heavy-collision scenario."""
    from .scenario import load

    return load(root / HEAVY_SCENARIO)


def uniform_train(cars: int) -> Any:
    """A uniform train of ``cars`` cars of 45 t (no body-end elements) at 10 km/h into a rigid
    wall: intermediate couplers = rubber buffer + deformation tube in series, the front end
    coupler (rubber, hydraulic buffer, tube, shear bolts) of the reference library meets the
    wall through a contact."""
    from .scenario import loads

    consist = ", ".join([f"{{ mass_t = {B3_CAR_MASS_T} }}"] * cars)
    text = f"""
schema_version = 1
name = "uniform_{cars}_wall"
title = "uniform train of {cars} cars at {B3_SPEED_KMH:g} km/h into a rigid wall"

[collision]
kind = "train_to_wall"
speed_kmh = {B3_SPEED_KMH}

[[trains]]
name = "A"
cars = [{consist}]
end_coupler = "end_coupler"
intermediate_coupler = "intermediate_coupler"
"""
    return loads(text).model


def variants(base: Any, n: int, seed: int = B4_SEED) -> list[Any]:
    """``n`` variants of ``base`` (a :class:`~couplersim.TrainModel`): the moving cars' speed
    drawn in 20–30 km/h (one per variant), every car's mass scaled by its own factor in
    0.9–1.1, every deformation tube's force levels (trigger and plateau together) by one
    factor in 0.9–1.1."""
    from .model import DeformationTube, Parallel, Series

    rng = random.Random(seed)
    out = []

    def tubes(node: Any) -> list[Any]:
        if isinstance(node, (Series, Parallel)):
            return [t for m in node.members for t in tubes(m)]
        return [node] if isinstance(node, DeformationTube) else []

    for _ in range(n):
        m = copy.deepcopy(base)
        speed = rng.uniform(20.0, 30.0) / 3.6
        for c in m.cars:
            c.mass *= rng.uniform(0.9, 1.1)
            if c.velocity != 0.0:
                c.velocity = math.copysign(speed, c.velocity)
        f = rng.uniform(0.9, 1.1)
        for i in m.interfaces:
            for t in tubes(i.assembly):
                t.trigger_force *= f
                t.plateau_force = [p * f for p in t.plateau_force]
        out.append(m)
    return out


def _stats(result: Any) -> dict[str, Any]:
    st = result.summary["solver"]
    return {
        "steps": int(st["steps"]),
        "rhs_evaluations": int(st["rhs_evaluations"]),
        "balance_error": float(result.summary["balance_error"]),
    }


# --------------------------------------------------------------------------- cases


def bench_b1(model: Any, t_end: float, output_dt: float | None, repeat: int, say: Printer, on_first: Callable[[float], None] | None = None) -> dict[str, Any]:
    import couplersim as cs

    out: dict[str, Any] = {"t_end_s": t_end, "balance_limit": BALANCE_LIMIT}
    first_pending = [True]  # on_first is called once, after the first run
    timed_runs: dict[str, Any] = {}  # kind -> the result of the timed setting

    def search(kind: str, values: tuple[float, ...], make: Callable[[float], dict[str, Any]], label: Callable[[float], str],
               try_all: bool) -> dict[str, Any]:
        """Run the candidates in order (once each) and time the first that keeps the balance
        error within the limit; with ``try_all`` the rest run once too (recorded in
        ``tried``, the fastest that passes in ``fastest_passing``)."""
        tried: list[dict[str, Any]] = []
        chosen: tuple[float, dict[str, Any], float, Any] | None = None
        for v in values:
            if chosen is not None and not try_all:
                break
            opts = make(v)
            t0 = time.perf_counter()
            try:
                r = cs.simulate(model, **opts)
            except cs.CouplerSimError as e:
                tried.append({"value": v, "error": f"{type(e).__name__}: {e}"})
                say(f"  {kind} {label(v)}: failed ({type(e).__name__}: {e})")
                continue
            w = time.perf_counter() - t0
            if first_pending:
                first_pending.clear()
                if on_first is not None:
                    on_first(w)
            err = float(r.summary["balance_error"])
            ok = abs(err) <= BALANCE_LIMIT
            tried.append({"value": v, "wall_s": w, "passes": ok, **_stats(r)})
            say(f"  {kind} {label(v)}: balance error {err:.2e} ({'ok' if ok else 'too large'}), "
                f"{_fmt_s(w)}, {r.summary['solver']['steps']} steps")
            if ok and chosen is None:
                chosen = (v, opts, w, r)
        passing = [t for t in tried if t.get("passes")]
        fastest = min(passing, key=lambda t: t["wall_s"]) if passing else None
        if chosen is None:
            return {"median_s": None, "steps": None, "rhs_evaluations": None, "balance_error": None, "tried": tried,
                    "reason": f"no candidate kept |balance error| <= {BALANCE_LIMIT:g}"}
        v, opts, w, r = chosen
        timing = _timed(lambda: cs.simulate(model, **opts), repeat, first=(w, r))
        timed_runs[kind] = timing.last
        res = {"median_s": timing.median_s, **_stats(timing.last), "samples_s": timing.samples, "options": opts, "tried": tried}
        # the same run keeping only its summary, as a batch of a design study does (no output
        # samples are evaluated): not the issue's figure, which is of a run with time series
        lean = _timed(lambda: cs.simulate_many([model], threads=1, **opts)[0], repeat)
        if isinstance(lean.last, cs.batch.BatchRun):
            res["summary_only"] = {"median_s": lean.median_s, **_stats(lean.last)}
            say(f"  {kind} {label(v)}, summary only (as simulate_many without full): {_fmt_s(lean.median_s)}, "
                f"{lean.last.summary['solver']['rhs_evaluations']} rhs")
        if try_all and fastest is not None:
            res["fastest_passing"] = {"value": fastest["value"], "wall_s": fastest["wall_s"], "steps": fastest["steps"],
                                      "rhs_evaluations": fastest["rhs_evaluations"], "balance_error": fastest["balance_error"]}
            if fastest["value"] != v:
                say(f"  note: {label(fastest['value'])} also passes and was faster ({_fmt_s(fastest['wall_s'])} against "
                    f"{_fmt_s(w)} for {label(v)}, the loosest that passes)")
        return res

    say(f"B1: heavy collision, {t_end:g} s simulated")
    adaptive = search(
        "dopri5",
        DOPRI5_RTOLS,
        lambda rt: {"solver": "dopri5", "t_end": t_end, "rtol": rt, "atol": ATOL, "output_dt": output_dt},
        lambda rt: f"rtol {rt:g}",
        try_all=True,
    )
    adaptive["rtol"] = adaptive.get("options", {}).get("rtol")
    adaptive["atol"] = ATOL
    rk4 = search(
        "rk4",
        RK4_DTS,
        lambda dt: {"solver": "rk4", "t_end": t_end, "dt": dt, "output_dt": output_dt},
        lambda dt: f"dt {dt * 1e3:g} ms",
        try_all=False,
    )
    rk4["dt_s"] = rk4.get("options", {}).get("dt")
    if "dopri5" in timed_runs and "rk4" in timed_runs:
        peak, energy = agreement(timed_runs["rk4"].summary, summary_as_reference(timed_runs["dopri5"].summary))
        rk4["agreement_with_adaptive"] = {"peak_force": peak, "energy": energy}
        say(f"  rk4 against dopri5: peak forces within {peak['max_rel_diff']:.2e}, energies within "
            f"{energy['max_rel_diff_of_initial']:.2e} of the initial energy")
    out["adaptive"] = adaptive
    out["rk4"] = rk4
    return out


def load_reference(root: Path) -> Any:
    """``benchmarks/scipy_reference.py`` of the checkout as a module (raises when missing)."""
    path = root / REFERENCE_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{REFERENCE_FILE} is not in the checkout ({path})")
    spec = importlib.util.spec_from_file_location("couplersim_scipy_reference", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not callable(getattr(module, "simulate_reference", None)):
        raise AttributeError(f"{REFERENCE_FILE} has no function simulate_reference")
    return module


def _peaks(ref: Any, names: list[str]) -> list[float]:
    """The reference's peak forces in the order of ``names`` (a list of numbers in model
    order, a list of dicts with ``name`` / ``peak_force_n``, or a dict by name)."""
    if isinstance(ref, dict):
        return [float(ref[n]) for n in names]
    vals = list(ref)
    if vals and isinstance(vals[0], dict):
        by_name = {v.get("name"): v for v in vals}
        if all(n in by_name for n in names):
            return [float(by_name[n]["peak_force_n"]) for n in names]
        return [float(v["peak_force_n"]) for v in vals]
    return [float(v) for v in vals]


def agreement(summary: dict[str, Any], ref: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Agreement of a couplersim summary with a reference result: peak interface forces
    (relative to each peak, for peaks above 1 % of the largest) and energies (relative to the
    initial energy)."""
    names = [i["name"] for i in summary["interfaces"]]
    ours = [float(i["peak_force_n"]) for i in summary["interfaces"]]
    theirs = _peaks(ref["peak_force_n"], names)
    if len(theirs) != len(ours):
        raise ValueError(f"the reference gives {len(theirs)} peak forces for {len(ours)} interfaces")
    top = max((abs(x) for x in ours), default=0.0)
    per_iface = {}
    for n, a, b in zip(names, ours, theirs):
        if abs(a) >= 0.01 * top and a != 0.0:
            per_iface[n] = abs(b - a) / abs(a)
    worst = max(per_iface.values(), default=0.0)
    worst_at = max(per_iface, key=lambda k: per_iface[k]) if per_iface else None
    peak = {
        "max_rel_diff": worst,
        "at": worst_at,
        "rel_diff": per_iface,
        "limit": AGREEMENT_LIMIT,
        "within_limit": worst <= AGREEMENT_LIMIT,
    }
    e = ref["energy"]
    e0 = float(summary["initial_energy_j"])
    pairs = {
        "initial_j": "initial_energy_j",
        "final_kinetic_j": "final_kinetic_j",
        "absorbed_couplers_j": "absorbed_couplers_j",
        "absorbed_car_bodies_j": "absorbed_car_bodies_j",
        "friction_j": "friction_j",
    }
    diffs = {k: abs(float(e[k]) - float(summary[s])) / e0 for k, s in pairs.items() if k in e}
    worst_e = max(diffs.values(), default=float("nan"))
    energy = {
        "max_rel_diff_of_initial": worst_e,
        "rel_diff_of_initial": diffs,
        "couplersim_j": {k: float(summary[s]) for k, s in pairs.items()},
        "reference_j": {k: float(e[k]) for k in pairs if k in e},
        "limit": AGREEMENT_LIMIT,
        "within_limit": bool(worst_e <= AGREEMENT_LIMIT),
    }
    return peak, energy


def summary_as_reference(summary: dict[str, Any]) -> dict[str, Any]:
    """A couplersim summary in the form :func:`agreement` takes as the reference."""
    keys = ("initial_energy_j", "final_kinetic_j", "absorbed_couplers_j", "absorbed_car_bodies_j", "friction_j")
    energy = {("initial_j" if k == "initial_energy_j" else k): float(summary[k]) for k in keys}
    return {"peak_force_n": {i["name"]: float(i["peak_force_n"]) for i in summary["interfaces"]}, "energy": energy}


def bench_b2(root: Path, model: Any, t_end: float, rtol: float, atol: float, output_dt: float | None, repeat: int, say: Printer) -> dict[str, Any]:
    import couplersim as cs

    say(f"B2: heavy collision through benchmarks/scipy_reference.py and couplersim, {t_end:g} s simulated, rtol {rtol:g}, atol {atol:g}")
    try:
        ref_mod = load_reference(root)
    except Exception as e:
        reason = f"{type(e).__name__}: {e}"
        say(f"  not available: {reason}")
        return {"available": False, "reason": reason}
    model_dict = model.to_dict()
    try:
        ref_timing = _timed(lambda: ref_mod.simulate_reference(copy.deepcopy(model_dict), t_end, rtol, atol), repeat)
        ref = ref_timing.last
        say(f"  reference: {_fmt_s(ref_timing.median_s)} ({len(ref_timing.samples)} run(s))")
    except Exception as e:
        reason = f"the reference failed: {type(e).__name__}: {e}"
        say(f"  not available: {reason}")
        return {"available": False, "reason": reason, "traceback": traceback.format_exc(limit=5)}
    opts = {"solver": "dopri5", "t_end": t_end, "rtol": rtol, "atol": atol, "output_dt": output_dt}
    ours = _timed(lambda: cs.simulate(model, **opts), repeat)
    say(f"  couplersim: {_fmt_s(ours.median_s)} ({len(ours.samples)} run(s))")
    out: dict[str, Any] = {
        "available": True,
        "t_end_s": t_end,
        "rtol": rtol,
        "atol": atol,
        "reference_median_s": ref_timing.median_s,
        "reference_samples_s": ref_timing.samples,
        "reference_reported_wall_time_s": _float_or_none(ref.get("wall_time_s")) if isinstance(ref, dict) else None,
        "reference": {k: ref.get(k) for k in ("steps", "nfev", "restarts", "events")} | {
            "balance_error": _float_or_none((ref.get("energy") or {}).get("balance_error"))} if isinstance(ref, dict) else None,
        "couplersim_median_s": ours.median_s,
        "couplersim_samples_s": ours.samples,
        "ratio": ref_timing.median_s / ours.median_s if ours.median_s > 0 else None,
        "couplersim": {**_stats(ours.last), "options": opts},
    }
    try:
        peak, energy = agreement(ours.last.summary, ref)
        out["peak_force_agreement"] = peak
        out["energy_agreement"] = energy
    except Exception as e:
        out["peak_force_agreement"] = None
        out["energy_agreement"] = None
        out["agreement_error"] = f"cannot compare the results: {type(e).__name__}: {e}"
        say(f"  {out['agreement_error']}")
    return out


def _float_or_none(x: Any) -> float | None:
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def bench_b3(cars: tuple[int, ...], repeat: int, say: Printer, t_end: float = B3_T_END) -> dict[str, Any]:
    import couplersim as cs

    say(f"B3: uniform train into a wall at {B3_SPEED_KMH:g} km/h, {t_end:g} s, dopri5 rtol {B3_RTOL:g}")
    opts = {"solver": "dopri5", "t_end": t_end, "rtol": B3_RTOL, "atol": ATOL}
    med, cost, per = [], [], []
    for n in cars:
        model = uniform_train(n)
        t = _timed(lambda: cs.simulate(model, **opts), repeat)
        med.append(t.median_s)
        c = t.median_s / (n * t_end)
        cost.append(c)
        per.append({"cars": n, "samples_s": t.samples, **_stats(t.last)})
        say(f"  {n:>5} cars: {_fmt_s(t.median_s)}, {c * 1e3:.3f} ms per car per simulated s, {per[-1]['steps']} steps")
    growth = cost[-1] / cost[0] if cost and cost[0] > 0 else None
    return {
        "cars": list(cars),
        "median_s": med,
        "cost_per_car_per_sim_s": cost,
        "growth_10_to_1000": growth if (cars and cars[0] == 10 and cars[-1] == 1000) else None,
        "growth_first_to_last": growth,
        "runs": per,
        "t_end_s": t_end,
        "options": opts,
        "car_mass_t": B3_CAR_MASS_T,
        "speed_kmh": B3_SPEED_KMH,
    }


def _comparable(summary: dict[str, Any]) -> dict[str, Any]:
    s = dict(summary)
    s["solver"] = {k: v for k, v in s.get("solver", {}).items() if k != "wall_time_s"}
    return s


def bench_b4(base: Any, runs: int, opts: dict[str, Any], threads: int, say: Printer) -> dict[str, Any]:
    import couplersim as cs

    say(f"B4: batch of {runs} heavy-collision variants (speed 20-30 km/h, masses and tube forces +-10 %), "
        f"{opts['t_end']:g} s simulated each, {opts['solver']} rtol {opts.get('rtol', '-')}")
    models = variants(base, runs)
    # the two settings side by side: over B4_ROUNDS slices of the batch, in turn one thread
    # first and all cores first, so that a change of the machine's speed during the case (seen
    # here: by tens of percent within minutes) falls on both alike
    rounds = max(1, min(B4_ROUNDS, runs))
    bounds = [runs * k // rounds for k in range(rounds + 1)]
    one: list[Any] = []
    allc: list[Any] = []
    t_one = t_all = 0.0
    round_speedups = []
    for k in range(rounds):
        part = models[bounds[k]:bounds[k + 1]]
        wall = {}
        for n_threads in ((1, None) if k % 2 == 0 else (None, 1)):
            t0 = time.perf_counter()
            entries = cs.simulate_many(part, threads=n_threads, **opts)
            wall[n_threads] = time.perf_counter() - t0
            (one if n_threads == 1 else allc).extend(entries)
        t_one += wall[1]
        t_all += wall[None]
        round_speedups.append(wall[1] / wall[None])
    say(f"  1 thread: {_fmt_s(t_one)}, {runs / t_one:.2f} runs/s")
    say(f"  all cores ({threads} threads): {_fmt_s(t_all)}, {runs / t_all:.2f} runs/s "
        f"(speed-up by round of {runs // rounds} runs: {', '.join(f'{x:.2f}' for x in round_speedups)})")
    failed = [e for e in allc if isinstance(e, cs.batch.BatchError)]
    identical = all(
        type(a) is type(b) and (not isinstance(a, cs.batch.BatchRun) or _comparable(a.summary) == _comparable(b.summary))  # type: ignore[union-attr]
        for a, b in zip(one, allc)
    )
    errs = [abs(e.summary["balance_error"]) for e in allc if isinstance(e, cs.batch.BatchRun)]

    def per_run(entries: list[Any]) -> dict[str, Any] | None:
        # the core's own wall time of each run: their sum against the batch's wall time shows
        # how busy the threads were (and whether other processes slowed them)
        w = [float(e.summary["solver"]["wall_time_s"]) for e in entries if isinstance(e, cs.batch.BatchRun)]
        if not w:
            return None
        return {"min": min(w), "median": statistics.median(w), "max": max(w), "sum": sum(w)}

    runs_one, runs_all = per_run(one), per_run(allc)
    if runs_one and runs_all:
        say(f"  per run (core wall time): median {_fmt_s(runs_one['median'])}, max {_fmt_s(runs_one['max'])} on 1 thread; "
            f"sum {_fmt_s(runs_all['sum'])} in {_fmt_s(t_all)} on {threads} threads "
            f"(concurrency {runs_all['sum'] / t_all:.2f})")
    return {
        "runs": runs,
        "runs_per_s_one_core": runs / t_one,
        "runs_per_s_all_cores": runs / t_all,
        "speedup": t_one / t_all,
        "threads": threads,
        "rounds": rounds,
        "speedup_by_round": round_speedups,
        "wall_s_one_core": t_one,
        "wall_s_all_cores": t_all,
        "failed_runs": len(failed),
        "failures": [{"index": e.index, "error": e.error, "message": e.message} for e in failed[:10]],
        "same_summaries_one_and_all_cores": identical,
        "max_abs_balance_error": max(errs, default=None),
        "per_run_wall_s_one_core": runs_one,
        "per_run_wall_s_all_cores": runs_all,
        "concurrency_all_cores": (runs_all["sum"] / t_all) if runs_all and t_all > 0 else None,
        "options": opts,
        "seed": B4_SEED,
    }


# --------------------------------------------------------------------------- the suite


def run(
    *,
    quick: bool = False,
    repeat: int | None = None,
    runs: int | None = None,
    say: Printer = _print,
    argv: list[str] | None = None,
) -> dict[str, Any]:
    """Run B1–B4 and return the report (the JSON content). ``repeat``: timed runs per case
    (default 3, quick 1); ``runs``: the B4 batch size (default 1000, quick 20)."""
    import couplersim as cs

    root = repo_root()
    repeat = (1 if quick else REPEAT) if repeat is None else int(repeat)
    runs = (B4_RUNS_QUICK if quick else B4_RUNS) if runs is None else int(runs)
    if repeat < 1 or runs < 1:
        raise ValueError("repeat and runs must be at least 1")
    mach = machine()
    threads = int(mach["nproc"])
    started = time.perf_counter()

    scenario = heavy_collision(root)
    model = scenario.model
    t_end = QUICK_T_END if quick else float(scenario.options.get("t_end", 5.0))
    output_dt = scenario.options.get("output_dt", 1e-3)
    b2_t_end = QUICK_B2_T_END if quick else t_end
    b3_t_end = QUICK_B3_T_END if quick else B3_T_END
    b4_t_end = QUICK_T_END if quick else t_end
    cars = B3_CARS_QUICK if quick else B3_CARS

    say(f"couplersim bench{' --quick' if quick else ''}: repeat {repeat}, B4 {runs} runs, {threads} cores, "
        f"couplersim {cs.__version__}")
    build = build_info(root)
    if build.get("stale"):
        say(f"  warning: the compiled core ({build['built']}) is older than {', '.join(build['newer_sources'][:3])}: "
            f"run scripts/setup.sh to measure the checked-out code")

    def estimate(first_run_s: float) -> None:
        per_run = first_run_s * b4_t_end / t_end
        b1 = first_run_s * (len(DOPRI5_RTOLS) + 2 * repeat - 1)
        b2 = first_run_s * b2_t_end / t_end * repeat
        # B3: per car and simulated second about like the heavy collision's
        per_car_s = first_run_s / (len(model.cars) * t_end)
        b3 = sum(per_car_s * n * b3_t_end for n in cars) * repeat
        b4 = per_run * runs * (1.0 + 1.0 / max(1, min(threads, runs)))
        total = b1 + b2 + b3 + b4
        say(f"  one heavy-collision run takes {_fmt_s(first_run_s)}: the whole bench will take about "
            f"{_fmt_s(total)} plus the reference runs of B2 (B4 alone about {_fmt_s(b4)} for {runs} runs; "
            f"--runs N reduces it)")

    report: dict[str, Any] = {
        "couplersim_version": cs.__version__,
        "git": _git_commit(root),
        "build": build_info(root),
        "machine": mach,
        "settings": {
            "quick": quick,
            "repeat": repeat,
            "runs": runs,
            "command": "couplersim bench " + " ".join(argv if argv is not None else []),
            "time_budget_per_case_s": TIME_BUDGET_S,
            "scenario": str(HEAVY_SCENARIO),
            "heavy_collision_t_end_s": t_end,
            "solver_defaults": cs.solver_options(),
        },
        "targets": {},
    }
    b1 = bench_b1(model, t_end, output_dt, repeat, say, on_first=estimate)
    report["B1"] = b1

    b2_rtol = b1["adaptive"].get("rtol") or DOPRI5_RTOLS[-1]
    report["B2"] = bench_b2(root, model, b2_t_end, b2_rtol, ATOL, output_dt, repeat, say)
    report["B3"] = bench_b3(cars, repeat, say, t_end=b3_t_end)

    b4_opts: dict[str, Any] = {"solver": "dopri5", "t_end": b4_t_end, "rtol": b2_rtol, "atol": ATOL, "output_dt": output_dt}
    per_run = b1["adaptive"].get("median_s")
    if per_run:
        per_run *= b4_t_end / t_end
        say(f"  B4 estimate: about {_fmt_s(per_run * runs)} on one thread + {_fmt_s(per_run * runs / max(1, threads))} "
            f"on all cores (--runs N reduces it)")
    report["B4"] = bench_b4(model, runs, b4_opts, threads, say)
    report["total_wall_s"] = time.perf_counter() - started
    try:
        report["machine"]["load_average_at_end"] = list(os.getloadavg())
    except (AttributeError, OSError):
        report["machine"]["load_average_at_end"] = None
    report["targets"] = targets(report)
    return report


def targets(report: dict[str, Any]) -> dict[str, Any]:
    """Each target of issue 5 with the measured figure and whether it holds (None: not
    measured)."""
    b1, b2, b3, b4 = (report.get(k, {}) for k in ("B1", "B2", "B3", "B4"))
    values: dict[str, float | None] = {
        "B1.adaptive": b1.get("adaptive", {}).get("median_s"),
        "B1.rk4": b1.get("rk4", {}).get("median_s"),
        "B2": b2.get("ratio") if b2.get("available", True) else None,
        "B3": b3.get("growth_10_to_1000"),
        "B4": b4.get("speedup"),
    }
    quick = bool(report.get("settings", {}).get("quick"))
    out = {}
    for k, v in values.items():
        t = TARGETS[k]
        out[k] = {"what": t["what"], "target": f"{t['op']} {t['value']:g} {t['unit']}", "value": v,
                  "met": None if quick else _met(k, v)}
        if quick:
            out[k]["note"] = "--quick: the figures are not comparable with the target"
    return out


def table(report: dict[str, Any]) -> str:
    """The report as a text table: figures, targets and whether they hold."""
    rows: list[tuple[str, str, str, str, str, str]] = []
    tg = report.get("targets") or targets(report)

    def ok(k: str) -> str:
        m = tg[k]["met"]
        return "n/a" if m is None else ("yes" if m else "NO")

    def be(x: Any) -> str:
        return "-" if x is None else f"{x:.1e}"

    b1 = report["B1"]
    a, r = b1["adaptive"], b1["rk4"]
    rows.append(("B1 adaptive", f"dopri5 rtol {a.get('rtol'):g}" if a.get("rtol") else "dopri5 (none passed)",
                 f"{_fmt_s(a.get('median_s'))}, {a.get('steps') or '-'} steps, {a.get('rhs_evaluations') or '-'} rhs, bal {be(a.get('balance_error'))}",
                 "", _target_text("B1.adaptive"), ok("B1.adaptive")))
    rows.append(("B1 rk4", f"rk4 dt {r['dt_s'] * 1e3:g} ms" if r.get("dt_s") else "rk4 (none passed)",
                 f"{_fmt_s(r.get('median_s'))}, {r.get('steps') or '-'} steps, {r.get('rhs_evaluations') or '-'} rhs, bal {be(r.get('balance_error'))}",
                 "", _target_text("B1.rk4"), ok("B1.rk4")))
    b2 = report["B2"]
    if b2.get("available"):
        pa = b2.get("peak_force_agreement") or {}
        ea = b2.get("energy_agreement") or {}
        agree = (f"peak F {100 * pa['max_rel_diff']:.2f} %, energy {100 * ea['max_rel_diff_of_initial']:.2f} % of E0"
                 if pa and ea else "agreement n/a")
        ratio = b2.get("ratio")
        rows.append(("B2", f"ref / couplersim, rtol {b2['rtol']:g}",
                     f"{_fmt_s(b2['reference_median_s'])} / {_fmt_s(b2['couplersim_median_s'])} = {ratio:.1f}x" if ratio else "-",
                     agree, _target_text("B2"), ok("B2")))
    else:
        rows.append(("B2", "not available", str(b2.get("reason", ""))[:70], "", _target_text("B2"), "n/a"))
    b3 = report["B3"]
    cost = ", ".join(f"{n}: {c * 1e3:.3f}" for n, c in zip(b3["cars"], b3["cost_per_car_per_sim_s"]))
    g = b3.get("growth_10_to_1000")
    gl = b3.get("growth_first_to_last")
    rows.append(("B3", "ms per car per sim s", cost,
                 f"growth {g:.2f}x" if g is not None else (f"growth {b3['cars'][0]}->{b3['cars'][-1]}: {gl:.2f}x" if gl else ""),
                 _target_text("B3"), ok("B3")))
    b4 = report["B4"]
    rows.append(("B4", f"{b4['runs']} runs, 1 vs {b4['threads']} threads",
                 f"{b4['runs_per_s_one_core']:.2f} / {b4['runs_per_s_all_cores']:.2f} runs/s",
                 f"speed-up {b4['speedup']:.2f}x" + (f", {b4['failed_runs']} failed" if b4.get("failed_runs") else ""),
                 _target_text("B4"), ok("B4")))
    head = ("case", "setting", "figures", "", "target", "met")
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(6)]
    line = lambda x: "  ".join(c.ljust(w) for c, w in zip(x, widths)).rstrip()  # noqa: E731
    return "\n".join([line(head), "-" * (sum(widths) + 10), *(line(x) for x in rows)])


def write_json(report: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write ``report`` to ``path`` atomically (a temporary sibling renamed into place)."""
    return write_text_atomic(path, json.dumps(report, indent=2, allow_nan=False, default=_json_default) + "\n")


def _json_default(x: Any) -> Any:
    tolist = getattr(x, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return _finite(tolist())
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    return str(x)


def _finite(x: Any) -> Any:
    """NaN/inf -> None, recursively (JSON has no NaN)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def main(*, out: str | os.PathLike[str] = "bench.json", quick: bool = False, repeat: int | None = None,
         runs: int | None = None, argv: list[str] | None = None) -> int:
    """``couplersim bench``: run the suite, print the table, write the JSON to ``out``."""
    outp = Path(out)
    if outp.parent != Path("") and not outp.parent.is_dir():
        raise FileNotFoundError(f"folder '{outp.parent}' of --out does not exist")
    report = _finite(run(quick=quick, repeat=repeat, runs=runs, argv=argv))
    print()
    print(table(report))
    print()
    write_json(report, outp)
    print(f"benchmark written to {outp} ({_fmt_s(report['total_wall_s'])} in all)")
    return 0


__all__ = ["run", "main", "table", "targets", "write_json", "variants", "uniform_train", "heavy_collision", "agreement", "TARGETS"]
