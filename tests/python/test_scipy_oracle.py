"""couplersim against an independent oracle: the plain NumPy/SciPy reference implementation of
the same physical model in ``benchmarks/scipy_reference.py`` (RK45 stepped one accepted step at
a time, history updated at step ends, series equilibrium by brentq). Peak interface forces and
the energy figures must agree within 0.5 %.

Two cases: a small model that uses every element kind (three cars into a standing braked car
in front of a wall), and a reduced heavy collision (3 + 3 cars of the reference library at
25 km/h, 1 s). Both run in a few seconds each.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path
from typing import Any

import pytest

import couplersim as cs
from couplersim import units as u

pytest.importorskip("scipy")

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "benchmarks" / "scipy_reference.py"
HEAVY = ROOT / "scenarios" / "paper" / "heavy_collision_25kmh.toml"

#: relative agreement demanded of every figure
TOL = 5e-3
RTOL, ATOL = 1e-8, 1e-9

ENERGY_KEYS = {
    "initial_j": "initial_energy_j",
    "final_kinetic_j": "final_kinetic_j",
    "absorbed_couplers_j": "absorbed_couplers_j",
    "absorbed_car_bodies_j": "absorbed_car_bodies_j",
    "friction_j": "friction_j",
}

ALL_KINDS = {
    "linear_spring",
    "gap",
    "crush",
    "linear_damper",
    "quadratic_damper",
    "rubber_buffer",
    "hydraulic_buffer",
    "deformation_tube",
    "shear_bolt",
    "car_body",
}


def _load_reference() -> Any:
    spec = importlib.util.spec_from_file_location("scipy_reference", REFERENCE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("scipy_reference", mod)
    spec.loader.exec_module(mod)
    return mod


reference = _load_reference()


# ---------------------------------------------------------------------------- models


def _rubber(name: str) -> cs.RubberBuffer:
    return cs.RubberBuffer(
        deflection=[0, 0.02, 0.04, 0.06],
        loading=[0, 200e3, 450e3, 800e3],
        unloading=[0, 60e3, 150e3, 300e3],
        k_eq=1e8,
        k_solid=1e9,
        k_tension=1e8,
        name=name,
    )


def _body(name: str) -> cs.CarBody:
    return cs.CarBody(crush=[0, 0.01, 0.05, 0.2], force=[0, 1.5e6, 1.7e6, 2.0e6], name=name, category="car_body")


def every_kind_model(speed_kmh: float = 20.0) -> cs.TrainModel:
    """Three 30 t cars at `speed_kmh` into a standing braked 40 t car in front of a wall.

    What happens in the first 0.8 s (couplersim's events): the head contact closes, the braked
    car slides, the collision rubber goes solid, its tube (hardening plateau) triggers and uses
    up its stroke, the hydraulic buffer strokes to its end, the body behind it collapses; the
    wall stops close and open, the wall crush flows; in A1-A2 the bolt without free travel
    breaks and the anti-climber gap takes over; in A2-A3 the crush flows and the bolt with
    free travel breaks onto its end stop; the braked car sticks and slides again. Parallel
    groups inside series, with and without a rate element.
    """
    hydraulic = cs.HydraulicBuffer(
        stroke=[0, 0.05, 0.1],
        velocity=[0, 0.5, 1.0, 2.0],
        force=[[50e3, 60e3, 70e3], [200e3, 230e3, 260e3], [350e3, 400e3, 450e3], [650e3, 740e3, 830e3]],
        return_damping=1e5,
        extrapolation="quadratic",
        name="hydraulic",
    )
    a1a2 = cs.Parallel(
        cs.Series(
            _rubber("rubber"),
            cs.DeformationTube(k=4e8, trigger_force=1.0e6, plateau_stroke=[0, 0.1, 0.15], plateau_force=[0.9e6, 0.95e6, 1.0e6], name="tube"),
            cs.ShearBolt(k=2e9, shear_force=0.97e6, free_travel=None, k_end=1e9, name="bolt"),
        ),
        cs.Gap(0.2, 1e9, name="anticlimber"),
    )
    a2a3 = cs.Series(
        _body("A2.end"),
        cs.Parallel(cs.LinearSpring(2e7, name="spring"), cs.Crush(force=0.8e6, k=1e9, name="crush")),
        cs.ShearBolt(k=1e9, shear_force=1.2e6, free_travel=0.03, k_end=5e8, name="bolt"),
        _body("A3.end"),
    )
    a3b = cs.Series(
        cs.Gap(0.0, 5e9, name="contact"),
        _rubber("rubber"),
        hydraulic,
        cs.Parallel(cs.LinearSpring(5e7, name="spring"), cs.LinearDamper(2e5, name="damper")),
        cs.DeformationTube(k=4e8, trigger_force=1.3e6, plateau_stroke=[0, 0.1, 0.3], plateau_force=[1.1e6, 1.15e6, 1.25e6], name="tube"),
        _body("B.end"),
    )
    b_wall = cs.Parallel(
        cs.Series(cs.Gap(0.03, 2e8, name="stop"), cs.QuadraticDamper(4e5, name="qdamper")),
        cs.Series(cs.Gap(0.08, 1e9, name="buffer_gap"), cs.Crush(force=2.5e6, k=1e9, name="crush", category="car_body")),
    )
    cars = [cs.Car(f"A{i}", 30 * u.tonne, velocity=speed_kmh * u.kmh, train="A") for i in (1, 2, 3)]
    cars.append(cs.Car("B", 40 * u.tonne, braked=True, friction="brake", train="B"))
    return cs.TrainModel(
        cars=cars,
        interfaces=[
            cs.Interface("A1-A2", "A1", "A2", a1a2),
            cs.Interface("A2-A3", "A2", "A3", a2a3),
            cs.Interface("A3-B", "A3", "B", a3b),
            cs.Interface("B-wall", "B", cs.WALL, b_wall),
        ],
        friction={"brake": cs.Friction(speed=[0, 1, 5], mu=[0.15, 0.14, 0.12], static_mu=0.17)},
        name="every_kind_into_wall",
    )


def heavy_reduced(n_moving: int = 3, n_standing: int = 3) -> dict[str, Any]:
    """The paper's 25 km/h heavy collision cut down to the first cars of each train (the
    reference library's end and intermediate couplers, car bodies and brakes)."""
    import couplersim.scenario as scenario

    d = scenario.load(HEAVY).model.to_dict()
    keep = {f"A{i}" for i in range(1, n_moving + 1)} | {f"B{i}" for i in range(1, n_standing + 1)}
    d["cars"] = [c for c in d["cars"] if c["name"] in keep]
    d["interfaces"] = [f for f in d["interfaces"] if f["rear"] in keep and f["front"] in keep]
    d["name"] = f"heavy_collision_25kmh_{n_moving}+{n_standing}"
    return d


CASES = {
    "every_kind": (lambda: every_kind_model().to_dict(), 0.8),
    "heavy_3+3": (heavy_reduced, 1.0),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request: pytest.FixtureRequest) -> dict[str, Any]:
    make, t_end = CASES[request.param]
    model = make()
    result = cs.simulate(model, solver="dopri5", rtol=RTOL, atol=ATOL, t_end=t_end)
    ref = reference.simulate_reference(model, t_end, rtol=RTOL, atol=ATOL)
    return {"name": request.param, "model": model, "result": result, "ref": ref}


def _close(a: float, b: float, scale: float) -> bool:
    return abs(a - b) <= TOL * abs(b) + 1e-12 * scale


# ---------------------------------------------------------------------------- tests


def test_energy_figures_agree(case: dict[str, Any]) -> None:
    s = case["result"].summary
    e = case["ref"]["energy"]
    e0 = s["initial_energy_j"]
    bad = {k: (e[k], s[ck]) for k, ck in ENERGY_KEYS.items() if not _close(e[k], s[ck], e0)}
    assert not bad, f"{case['name']}: reference vs couplersim (J) differ by more than {TOL:.1%}: {bad}"


def test_peak_interface_forces_agree(case: dict[str, Any]) -> None:
    s = case["result"].summary
    peaks_cs = [i["peak_force_n"] for i in s["interfaces"]]
    peaks_ref = case["ref"]["peak_force_n"]
    assert len(peaks_ref) == len(peaks_cs)
    bad = {i["name"]: (a, b) for i, a, b in zip(s["interfaces"], peaks_ref, peaks_cs) if not _close(a, b, max(peaks_cs))}
    assert not bad, f"{case['name']}: peak forces (N) differ by more than {TOL:.1%}: {bad}"


def test_both_balances_close(case: dict[str, Any]) -> None:
    assert abs(case["ref"]["energy"]["balance_error"]) < 1e-5
    assert abs(case["result"].summary["balance_error"]) < 1e-5


def test_the_small_model_exercises_every_kind_and_switch() -> None:
    model = every_kind_model()
    kinds = {e["model"]["kind"] for f in model.to_dict()["interfaces"] for e in _elements(f["assembly"])}
    assert kinds == ALL_KINDS
    result = cs.simulate(model, solver="dopri5", rtol=RTOL, atol=ATOL, t_end=CASES["every_kind"][1])
    seen = {(ev["kind"], ev["where"]) for ev in result.event_list}
    for expected in [
        ("tube_triggered", "A3-B/tube"),
        ("stroke_limit_exceeded", "A3-B/tube"),
        ("solid_contact", "A3-B/rubber"),
        ("solid_contact", "A3-B/hydraulic"),
        ("bolt_fractured", "A1-A2/bolt"),
        ("bolt_fractured", "A2-A3/bolt"),
        ("contact", "A1-A2/anticlimber"),
        ("contact", "B-wall/stop"),
        ("separation", "B-wall/stop"),
        ("car_sliding", "B"),
        ("car_stuck", "B"),
    ]:
        assert expected in seen, f"{expected} did not happen; events: {sorted(seen)}"
    work = {e["name"]: e for e in result.summary["elements"]}
    assert work["A2-A3/crush"]["dissipated_j"] > 1e3  # the crush flowed
    assert work["B-wall/crush"]["dissipated_j"] > 1e3
    assert work["A3-B/B.end"]["dissipated_j"] > 1e3  # the body collapsed


def test_the_reference_does_not_use_couplersim() -> None:
    tree = ast.parse(REFERENCE.read_text())
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert "couplersim" not in imported, imported


def _elements(node: dict[str, Any]) -> list[dict[str, Any]]:
    if "element" in node:
        return [node["element"]]
    return [e for c in node.get("series", node.get("parallel", [])) for e in _elements(c)]
