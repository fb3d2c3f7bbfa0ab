"""The crashworthiness assessment (couplersim.assessment) in summary.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from couplersim import assessment, cli

REPO = Path(__file__).resolve().parents[2]
EXCEEDS = REPO / "scenarios" / "examples" / "rig_tube_exceeds_30kmh.toml"
WITHIN = REPO / "scenarios" / "examples" / "rig_tube_within_10kmh.toml"


def _run(scenario: Path, out: Path, *extra: str) -> dict:
    assert cli.main(["run", str(scenario), "--out", str(out), "--quiet", "--no-report", *extra]) == 0
    return json.loads((out / "summary.json").read_text())


def test_a_scenario_built_to_exceed_the_tube_is_flagged(tmp_path: Path) -> None:
    s = _run(EXCEEDS, tmp_path / "x")
    a = s["assessment"]
    (x,) = a["strokes"]["exceedances"]
    assert (x["interface"], x["element"], x["kind"]) == ("mass-wall", "intermediate_tube", "deformation_tube")
    ev = next(e for e in s["events"] if e["kind"] == "stroke_limit_exceeded")
    assert x["time_s"] == ev["time_s"] and 0 < x["time_s"] < 0.6
    row = next(r for r in a["strokes"]["elements"] if r["element"] == "intermediate_tube")
    assert row["exceeded"] and row["used_percent"] > 100.0 and row["capacity_mm"] == 400.0
    assert row["used_percent"] == pytest.approx(100 * row["max_deflection_mm"] / row["capacity_mm"])
    assert not a["passed"] and any("beyond their stroke capacity" in f for f in a["findings"])
    assert any(c["interface"] == "mass-wall" for c in a["solid_contact"])


def test_a_scenario_built_not_to_exceed_is_not_flagged(tmp_path: Path) -> None:
    a = _run(WITHIN, tmp_path / "w")["assessment"]
    assert a["strokes"]["exceedances"] == []
    assert all(not r["exceeded"] and r["used_percent"] < 100 for r in a["strokes"]["elements"])
    assert {r["kind"] for r in a["strokes"]["elements"]} == {"rubber_buffer", "deformation_tube"}
    assert a["fractures"] == [] and a["solid_contact"] == []


def test_deceleration_limit_is_configurable(tmp_path: Path) -> None:
    s5 = _run(WITHIN, tmp_path / "a")
    car = s5["assessment"]["deceleration"]["cars"][0]
    assert s5["assessment"]["deceleration"]["limit_g"] == 5.0
    assert 0 < car["mean_g"] < car["peak_g"] and not car["exceeds_limit"]  # about 2.9 g mean
    s2 = _run(WITHIN, tmp_path / "b", "--decel-limit-g", "2")
    d2 = s2["assessment"]["deceleration"]
    assert d2["limit_g"] == 2.0 and d2["cars_over_limit"] == ["mass"] and not s2["assessment"]["passed"]
    assert d2["cars"][0]["mean_g"] == car["mean_g"]


def test_mean_deceleration_is_the_pulse_average() -> None:
    # a half-sine pulse of 10 g over 0.1 s: mean = 2/pi * 10 g
    t = np.linspace(0, 0.3, 3001)
    a = np.where((t > 0.1) & (t < 0.2), -10 * assessment.G * np.sin(np.pi * (t - 0.1) / 0.1), 0.0)
    cars = pd.DataFrame({"time_s": t, "car": "c", "acceleration_mps2": a})
    d = assessment.deceleration(cars, {"cars": [{"name": "c", "train": "T"}]}, limit_g=6.0, pulse_threshold_g=0.01)
    (r,) = d["cars"]
    assert r["peak_g"] == pytest.approx(10.0, rel=1e-4) and r["peak_time_s"] == pytest.approx(0.15, abs=1e-3)
    assert r["mean_g"] == pytest.approx(20 / np.pi, rel=2e-3) and r["exceeds_limit"]


def test_a_pulse_the_samples_do_not_resolve_does_not_pass() -> None:
    # the 10 g half-sine pulse of 0.1 s again, its peak over every step known to the core: at
    # 1 ms samples it is resolved; at 90 ms the samples miss its peak (they read a mean of
    # 1.6 g, below the limit) and the verdict is unresolved, not a pass
    summary = {"cars": [{"name": "c", "train": "T", "peak_acceleration_g": 10.0}]}

    def at(dt: float, limit_g: float = 6.0) -> dict:
        t = np.arange(0.0, 0.3 + dt / 2, dt) + 0.013
        a = np.where((t > 0.1) & (t < 0.2), -10 * assessment.G * np.sin(np.pi * (t - 0.1) / 0.1), 0.0)
        return assessment.assess(summary, pd.DataFrame({"time_s": t, "car": "c", "acceleration_mps2": a}), decel_limit_g=limit_g)

    fine = at(1e-3)
    assert fine["deceleration"]["cars"][0]["resolved"] and fine["deceleration"]["cars_over_limit"] == ["c"]
    coarse = at(0.09)
    (r,) = coarse["deceleration"]["cars"]
    assert r["mean_g"] < 6.0 and not r["exceeds_limit"] and not r["resolved"] and r["pulse_samples"] < 10
    assert coarse["deceleration"]["cars_unresolved"] == ["c"] and not coarse["passed"]
    assert any("not resolved by the output samples" in f and "c;" in f for f in coarse["findings"])
    # a pulse whose peak over every step is below the limit cannot exceed it, however sampled
    assert at(0.09, limit_g=12.0)["passed"]


def test_energy_shares_add_up(tmp_path: Path) -> None:
    s = _run(EXCEEDS, tmp_path / "e")
    e = s["assessment"]["energy"]
    assert sum(r["share_percent"] for r in e["by_interface"]) == pytest.approx(100.0)
    assert sum(r["share_percent"] for r in e["by_kind"]) == pytest.approx(100.0)
    assert e["total_absorbed_kJ"] == pytest.approx(s["energy_kJ"]["absorbed_couplers"] + s["energy_kJ"]["absorbed_car_bodies"], rel=1e-6)
    assert {r["kind"]: r["energy_kJ"] for r in e["by_kind"]} == s["energy_by_element_kind_kJ"]
