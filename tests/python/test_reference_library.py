"""The reconstructed reference library reproduces the paper's component tests (within 5 %)
and the train scenarios close their energy balance and show the paper's findings that the
model reproduces (docs/paper-comparison.md lists all of them, reproduced or not)."""

from __future__ import annotations

from pathlib import Path

import pytest

import couplersim as cs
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


def test_verification_case_matches_table_2_where_calibrated() -> None:
    r = paper.run(REPO / "scenarios" / "paper" / "verification_15kmh.toml")
    e = paper.energy_kj(r.summary)
    assert e["initial"] == pytest.approx(paper.PAPER_TABLE_2["initial"], rel=1e-3)
    assert abs(e["balance_error_percent"]) < 0.01
    # calibrated (tube second stage, end-tube factor): within the 10 % target; the
    # car-body figure is not reached (docs/paper-comparison.md says why)
    for k in ("buffers", "brakes", "final"):
        assert e[k] == pytest.approx(paper.PAPER_TABLE_2[k], rel=0.10), k
    b = paper.brake_bound(r.scenario.model, r.summary)
    assert e["brakes"] * 1e3 >= b.least_brakes_j(b.closure_run_m)


def test_brake_bound_is_exact_for_two_cars_and_a_rigid_plastic_coupler() -> None:
    # a car at v0 into a braked car of the same mass through a constant-force crush F > friction:
    # the crush runs until the speeds meet, then the pair slides to rest; the coupler takes
    # E0 F / (2 F - Ff) and the brakes E0 (F - Ff) / (2 F - Ff), which is the bound at D
    m, v0, crush, mu, g = 40e3, 5.0, 400e3, 0.15, 9.81
    model = cs.TrainModel(
        cars=[cs.Car("A1", m, velocity=v0), cs.Car("B1", m, braked=True, friction="f")],
        interfaces=[cs.Interface("A1-B1", "A1", "B1", cs.Series(cs.Crush(crush, 1e11, name="crush")))],
        friction={"f": cs.Friction(speed=[0.0, 10.0], mu=[mu, mu])},
        gravity=g,
    )
    r = cs.simulate(model, t_end=6.0, rtol=1e-9, atol=1e-12)
    s = r.summary
    e0, ff = 0.5 * m * v0**2, mu * m * g
    assert s["friction_j"] == pytest.approx(e0 * (crush - ff) / (2 * crush - ff), rel=1e-4)
    closure = m * v0**2 / (2 * (2 * crush - ff))
    assert s["elements"][0]["max_deflection_m"] == pytest.approx(closure, rel=1e-4)
    b = paper.brake_bound(model, s)
    assert b.inelastic_j == pytest.approx(e0 / 2)
    assert s["friction_j"] == pytest.approx(b.least_brakes_j(closure), rel=1e-4)
    # at rest, the crush element's elastic compression (under friction / 2) lets the unbraked
    # car drift back at about 1 mm/s, which the final positions see
    assert b.closure_run_m == pytest.approx(closure, rel=1e-2)
    assert b.closure_max_m == 0.0  # a crush element has no stroke limit


def test_table_3_brakes_need_more_closure_than_the_couplers_have(heavy: paper.Run) -> None:
    # why the 25 km/h brake figure is out of reach (docs/paper-comparison.md): even within 10 %
    # of it, the trains' centres of mass must close by more than 90 % of what every coupler
    # element fully used allows, against the paper's finding that only the second car's tube
    # exceeds its limit; our run respects the bound
    b = paper.brake_bound(heavy.scenario.model, heavy.summary)
    assert b.closure_needed_m(1.1 * paper.PAPER_TABLE_3["brakes"] * 1e3) > 0.9 * b.closure_max_m
    assert b.least_brakes_j(b.closure_max_m) > paper.PAPER_TABLE_3["brakes"] * 1e3
    assert heavy.summary["friction_j"] >= b.least_brakes_j(b.closure_run_m)
