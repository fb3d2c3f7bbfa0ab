"""The reconstructed reference library reproduces the paper's component tests (within 5 %)
and the train scenarios close their energy balance and show the paper's findings that the
model reproduces (docs/paper-comparison.md lists all of them, reproduced or not)."""

from __future__ import annotations

from pathlib import Path

import pytest

from couplersim import paper
from couplersim.scenario import load

REPO = Path(__file__).resolve().parents[2]
RIG = REPO / "scenarios" / "rig"


@pytest.fixture(scope="module")
def facts() -> list[paper.Fact]:
    return paper.rig_facts()


def test_every_component_test_of_the_paper_has_a_rig_scenario() -> None:
    names = sorted(p.stem for p in RIG.glob("*.toml"))
    rubber = [n for n in names if n.startswith("rubber_buffer_")]
    hydraulic = [n for n in names if n.startswith("hydraulic_buffer_")]
    assert len(rubber) == 6 and len(hydraulic) == 6 and "intermediate_coupler_14.7kmh" in names
    for n in rubber:
        sc = load(RIG / f"{n}.toml")
        assert sc.model.cars[0].mass == pytest.approx(20.5e3)
        assert 2.3 <= sc.collision["speed_kmh"] <= 7.0
    for n in hydraulic:
        sc = load(RIG / f"{n}.toml")
        assert sc.model.cars[0].mass == pytest.approx(81.1e3)
        assert 2.0 <= sc.collision["speed_kmh"] <= 5.6


def test_rig_facts_within_five_percent(facts: list[paper.Fact]) -> None:
    failed = [f"{f.what}: paper {f.paper} {f.unit}, ours {f.ours} {f.unit}" for f in facts if not f.ok]
    assert not failed, failed
    assert len(facts) >= 10


def test_rubber_is_speed_independent_and_only_7kmh_goes_solid() -> None:
    peaks = []
    for p in sorted(RIG.glob("rubber_buffer_*.toml")):
        r = paper.run(p)
        v = r.scenario.collision["speed_kmh"]
        rub = paper.element(r.summary, "rubber_buffer")
        solid = any(e["kind"] == "solid_contact" for e in r.summary["events"])
        assert solid == (v == 7.0), (v, solid)
        peaks.append((v, rub["peak_force_n"]))
        assert abs(r.summary["balance_error"]) < 1e-6
    # the peak force grows with the impact speed on one loading curve
    assert [f for _, f in sorted(peaks)] == sorted(f for _, f in peaks)


@pytest.fixture(scope="module")
def heavy() -> paper.Run:
    return paper.run(REPO / "scenarios" / "paper" / "heavy_collision_25kmh.toml")


def test_heavy_collision_energy_and_findings(heavy: paper.Run) -> None:
    s = heavy.summary
    e = paper.energy_kj(s)
    assert e["initial"] == pytest.approx(paper.PAPER_TABLE_3["initial"], rel=1e-3)
    assert abs(e["balance_error_percent"]) < 0.01
    found = {what: ok for what, ok, _ in paper.findings_25kmh(s)}
    assert found["the front couplers' rubber buffers go solid"]
    assert found["the second car's 400 mm tube exceeds its limit"]
    assert found["the tubes absorb most of the couplers' energy"]
    assert found["the load concentrates on the cars near the impact"]
    assert found["the standing train's cars start one after another, behind the brakes"]


def test_verification_case_initial_energy_and_balance() -> None:
    r = paper.run(REPO / "scenarios" / "paper" / "verification_15kmh.toml")
    e = paper.energy_kj(r.summary)
    assert e["initial"] == pytest.approx(paper.PAPER_TABLE_2["initial"], rel=1e-3)
    assert abs(e["balance_error_percent"]) < 0.01
    # the trains end (nearly) at rest, as in the paper (4.3 kJ left)
    assert e["final"] < 0.01 * e["initial"]
