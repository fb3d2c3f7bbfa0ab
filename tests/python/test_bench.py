"""``couplersim bench``: the quick suite runs and writes the JSON with the required keys; the
pieces (variants, agreement, an unavailable reference) behave."""

from __future__ import annotations

import json
import math
import types
from pathlib import Path
from typing import Any

import pytest

import couplersim as cs
from couplersim import bench, cli
from couplersim.model import DeformationTube

from conftest import wall_model


def test_quick_bench_writes_the_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tmp.json"
    # --runs 4: the quick B4 batch (20 runs) made smaller still, to keep the test short
    assert cli.main(["bench", "--quick", "--runs", "4", "--out", str(out)]) == cli.EXIT_OK
    printed = capsys.readouterr().out
    for case in ("B1 adaptive", "B1 rk4", "B2", "B3", "B4"):
        assert case in printed
    assert "<= 20.0 ms" in printed and ">= 300x" in printed and ">= 1.7x" in printed
    d = json.loads(out.read_text())

    for key in ("adaptive", "rk4"):
        case = d["B1"][key]
        for k in ("median_s", "steps", "rhs_evaluations", "balance_error"):
            assert isinstance(case[k], (int, float)), (key, k)
        assert abs(case["balance_error"]) <= 1e-4
    assert d["B1"]["adaptive"]["rtol"] in bench.DOPRI5_RTOLS
    assert d["B1"]["rk4"]["dt_s"] in bench.RK4_DTS
    # RK4's result next to the adaptive one: the same physics
    agr = d["B1"]["rk4"]["agreement_with_adaptive"]
    assert agr["peak_force"]["max_rel_diff"] < 5e-3, agr["peak_force"]
    assert agr["energy"]["max_rel_diff_of_initial"] < 5e-3, agr["energy"]

    b2 = d["B2"]
    if b2.get("available"):
        for k in ("reference_median_s", "couplersim_median_s", "ratio", "peak_force_agreement", "energy_agreement"):
            assert k in b2
    else:
        assert b2["available"] is False and b2["reason"]

    b3 = d["B3"]
    assert b3["cars"] == [10, 100]
    assert len(b3["median_s"]) == len(b3["cost_per_car_per_sim_s"]) == 2
    assert b3["cost_per_car_per_sim_s"][0] == pytest.approx(b3["median_s"][0] / (10 * b3["t_end_s"]))
    assert "growth_10_to_1000" in b3

    b4 = d["B4"]
    assert b4["runs"] == 4
    for k in ("runs_per_s_one_core", "runs_per_s_all_cores", "speedup", "threads"):
        assert b4[k] > 0
    # the two settings in turn over slices of the batch: the speed-up is that of the sums
    assert b4["rounds"] == len(b4["speedup_by_round"]) == 4
    assert min(b4["speedup_by_round"]) <= b4["speedup"] <= max(b4["speedup_by_round"])
    assert b4["failed_runs"] == 0
    assert b4["same_summaries_one_and_all_cores"] is True

    assert d["machine"]["nproc"] >= 1 and d["machine"]["python"] and d["machine"]["platform"]
    assert "commit" in d["git"]
    assert d["settings"]["quick"] is True and d["settings"]["runs"] == 4
    assert "--runs 4" in d["settings"]["command"]
    assert set(d["targets"]) == {"B1.adaptive", "B1.rk4", "B2", "B3", "B4"}


def test_bench_rejects_a_missing_out_folder(tmp_path: Path) -> None:
    assert cli.main(["bench", "--quick", "--out", str(tmp_path / "nope" / "b.json")]) == cli.EXIT_BAD_INPUT


def test_variants_vary_speed_masses_and_tubes() -> None:
    base = bench.heavy_collision(bench.repo_root()).model
    vs = bench.variants(base, 30)
    assert bench.variants(base, 30) == vs  # seeded
    base_tubes = [m for i in base.interfaces for m in _leaves(i.assembly) if isinstance(m, DeformationTube)]
    assert base_tubes
    speeds = set()
    for v in vs:
        for c, c0 in zip(v.cars, base.cars):
            assert 0.9 * c0.mass <= c.mass <= 1.1 * c0.mass
            if c0.velocity:
                assert 20 / 3.6 <= c.velocity <= 30 / 3.6
                speeds.add(c.velocity)
            else:
                assert c.velocity == 0.0
        tubes = [m for i in v.interfaces for m in _leaves(i.assembly) if isinstance(m, DeformationTube)]
        ratios = {round(t.plateau_force[0] / t0.plateau_force[0], 12) for t, t0 in zip(tubes, base_tubes)}
        assert len(ratios) == 1 and 0.9 <= ratios.pop() <= 1.1
    assert len(speeds) == 30
    assert base == bench.heavy_collision(bench.repo_root()).model  # the base is untouched


def _leaves(node: Any) -> list[Any]:
    members = getattr(node, "members", None)
    return [x for m in members for x in _leaves(m)] if members is not None else [node]


def test_uniform_train() -> None:
    m = bench.uniform_train(4)
    assert len(m.cars) == 4 and all(c.mass == 45_000.0 for c in m.cars)
    assert [i.front for i in m.interfaces][-1] == cs.WALL
    inner = m.interfaces[0].assembly
    assert [type(e).__name__ for e in inner] == ["RubberBuffer", "DeformationTube"]
    assert all(c.velocity == pytest.approx(10 / 3.6) for c in m.cars)


def test_agreement_of_identical_results() -> None:
    r = cs.simulate(wall_model(), t_end=0.2)
    s = r.summary
    ref = {
        "peak_force_n": [i["peak_force_n"] * 1.001 for i in s["interfaces"]],
        "energy": {
            "initial_j": s["initial_energy_j"],
            "final_kinetic_j": s["final_kinetic_j"],
            "absorbed_couplers_j": s["absorbed_couplers_j"],
            "absorbed_car_bodies_j": s["absorbed_car_bodies_j"],
            "friction_j": s["friction_j"],
        },
    }
    peak, energy = bench.agreement(s, ref)
    assert peak["max_rel_diff"] == pytest.approx(1e-3)
    assert peak["within_limit"] and energy["within_limit"]
    assert energy["max_rel_diff_of_initial"] == 0.0


def test_reference_missing_or_failing_is_reported(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    model = wall_model()
    quiet = lambda msg: None  # noqa: E731
    b2 = bench.bench_b2(tmp_path, model, 0.05, 1e-3, 1e-9, 1e-3, 1, quiet)
    assert b2["available"] is False and "scipy_reference.py" in b2["reason"]

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("no convergence")

    monkeypatch.setattr(bench, "load_reference", lambda root: types.SimpleNamespace(simulate_reference=boom))
    b2 = bench.bench_b2(tmp_path, model, 0.05, 1e-3, 1e-9, 1e-3, 1, quiet)
    assert b2["available"] is False and "no convergence" in b2["reason"]

    report: dict[str, Any] = {"B1": {"adaptive": {"median_s": 0.01}, "rk4": {"median_s": 0.5}}, "B2": b2,
                              "B3": {"growth_10_to_1000": 1.1}, "B4": {"speedup": 1.9}}
    t = bench.targets(report)
    assert t["B1.adaptive"]["met"] is True and t["B1.rk4"]["met"] is False
    assert t["B2"]["met"] is None and t["B3"]["met"] is True and t["B4"]["met"] is True
    assert not any(isinstance(v.get("value"), float) and math.isnan(v["value"]) for v in t.values())
