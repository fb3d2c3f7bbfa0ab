"""Scenario files: consist and explicit forms, the component library, errors, warnings, the
JSON Schema and exact round trips (docs/scenario-format.md)."""

from __future__ import annotations

import json
import math
import pickle
import re
import shutil
import tomllib
from pathlib import Path
from typing import Any

import pytest

import couplersim as cs
from couplersim import units
from couplersim.scenario import (
    Library,
    Scenario,
    ScenarioError,
    dump,
    dumps,
    load,
    loads,
    reference_library_path,
    schema,
)
from couplersim.scenario._toml import TomlLines

DATA = Path(__file__).resolve().parent / "data"
LIB = DATA / "library"
SCEN = DATA / "scenarios"
REPO = Path(__file__).resolve().parents[2]
FIXTURES = sorted(SCEN.glob("*.toml"))


def fixture(name: str) -> Scenario:
    return load(SCEN / f"{name}.toml", reference=False)


def names(node: Any) -> list[str]:
    """Leaf names of a node in order."""
    if isinstance(node, (cs.Series, cs.Parallel)):
        return [n for m in node.members for n in names(m)]
    return [node.name]


def leaf(model: cs.TrainModel, iface: str, element: str) -> Any:
    def walk(node: Any) -> Any:
        if isinstance(node, (cs.Series, cs.Parallel)):
            for m in node.members:
                hit = walk(m)
                if hit is not None:
                    return hit
            return None
        return node if node.name == element else None

    found = walk(model.interface(iface).assembly)
    assert found is not None, (iface, element)
    return found


# --------------------------------------------------------------------------- consist form


def test_consist_train_to_train_cars_and_speeds() -> None:
    sc = fixture("train_to_train")
    m = sc.model
    assert sc.form == "consist" and sc.name == m.name == "three_into_three"
    assert sc.file == str((SCEN / "train_to_train.toml").resolve())
    assert [c.name for c in m.cars] == ["A1", "A2", "A3", "B1", "B2", "B3"]
    # Tc 42 t, inline override 48 t, type-less inline car 41.5 t
    assert [c.mass for c in m.cars] == [42000.0, 48000.0, 42000.0, 42000.0, 40000.0, 41500.0]
    v = 15 / 3.6
    assert [c.velocity for c in m.cars] == [v, v, v, 0.0, 0.0, 0.0]
    assert m.car("A1").velocity == pytest.approx(4.1666666666666667, rel=1e-15)
    assert [c.braked for c in m.cars] == [False] * 3 + [True] * 3
    assert {c.friction for c in m.cars} == {"wheel_rail"}
    assert [c.train for c in m.cars] == list("AAABBB")
    assert sc.trains[0] == {
        "name": "A", "cars": ["A1", "A2", "A3"], "types": ["Tc", "M", "Tc"], "braked": False,
        "friction": "wheel_rail", "moving": True, "speed_kmh": 15.0,
    }
    assert sc.trains[1]["types"] == ["Tc", "T", None] and sc.trains[1]["speed_kmh"] == 0.0
    assert sc.collision == {
        "kind": "train_to_train", "speed_kmh": 15.0, "speed_mps": v, "clearance_mm": 0.0,
        "contact_stiffness_kN_per_mm": 5000.0, "moving": "A", "standing": "B",
    }
    assert sc.options == {"solver": "dopri5", "rtol": 1e-6, "atol": 1e-9, "t_end": 0.5, "output_dt": 0.001}
    assert sc.warnings == []
    assert sc.title.startswith("3-car train")


def test_consist_train_to_train_interfaces_in_track_order() -> None:
    m = fixture("train_to_train").model
    assert [(i.name, i.rear, i.front) for i in m.interfaces] == [
        ("A3-A2", "A3", "A2"),
        ("A2-A1", "A2", "A1"),
        ("A1-B1", "A1", "B1"),
        ("B1-B2", "B1", "B2"),
        ("B2-B3", "B2", "B3"),
    ]
    assert names(m.interface("A3-A2").assembly) == ["A3.car_body_end", "rubber_buffer", "intermediate_tube", "A2.car_body_end"]
    assert names(m.interface("B1-B2").assembly) == ["B1.car_body_end", "rubber_buffer", "intermediate_tube", "B2.car_body_end"]
    # head to head: A's end coupler mirrored (mounting ... head), contact, B's as listed (head ... mounting)
    assert names(m.interface("A1-B1").assembly) == [
        "A1.car_body_end", "A1.shear_bolt", "A1.end_tube", "A1.hydraulic_buffer", "A1.rubber_buffer",
        "contact",
        "B1.rubber_buffer", "B1.hydraulic_buffer", "B1.end_tube", "B1.shear_bolt", "B1.car_body_end",
    ]
    # the override at interface 1 (between A1 and A2): nested groups, a renamed component
    a21 = m.interface("A2-A1").assembly
    assert isinstance(a21, cs.Series)
    assert names(a21) == ["A2.car_body_end", "rubber_buffer", "strong_tube", "guide", "anticlimber_gap", "anticlimber", "A1.car_body_end"]
    par = a21.members[3]
    assert isinstance(par, cs.Parallel) and isinstance(par.members[1], cs.Series)
    assert par.members[0] == cs.LinearSpring(50e6, name="guide")
    assert par.members[1].members[0] == cs.Gap(0.15, 1e9, name="anticlimber_gap")
    assert par.members[1].members[1] == cs.Crush(600e3, 1e9, name="anticlimber")
    # every interface: flat series, unique names
    for iface in m.interfaces:
        n = names(iface.assembly)
        assert len(n) == len(set(n)), iface.name


def test_consist_si_values_from_library() -> None:
    sc = fixture("train_to_train")
    m = sc.model
    rb = leaf(m, "A1-B1", "A1.rubber_buffer")
    assert isinstance(rb, cs.RubberBuffer) and rb.category == "coupler"
    assert rb.deflection == [0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12]  # mm -> m
    assert rb.loading == [0.0, 100e3, 220e3, 380e3, 620e3, 1000e3, 1600e3]  # kN -> N
    assert rb.unloading[-1] == 950e3
    assert (rb.k_eq, rb.k_solid, rb.k_tension) == (60e6, 500e6, 20e6)  # kN/mm -> N/m
    hb = leaf(m, "A1-B1", "B1.hydraulic_buffer")
    assert hb.stroke == [0.0, 0.1, 0.2, 0.3]
    assert hb.velocity == [0.0, 0.5, 1.0, 2.0, 3.0, 4.0]
    assert len(hb.force) == 6 and all(len(r) == 4 for r in hb.force)
    assert hb.force[0] == [60e3, 90e3, 130e3, 200e3]
    assert hb.force[1][1] == 240e3  # 90 kN + 600 kN/(m/s)^2 * 0.25
    assert hb.return_damping == 50e3 and hb.extrapolation == "quadratic"
    tube = leaf(m, "A1-B1", "A1.end_tube")  # inline plateau lists
    assert tube == cs.DeformationTube(400e6, 1800e3, [0.0, 0.2, 0.4], [1400e3, 1450e3, 1500e3], name="A1.end_tube")
    itube = leaf(m, "A3-A2", "intermediate_tube")  # plateau from CSV
    assert itube.plateau_stroke == [0.0, 0.1, 0.2] and itube.plateau_force == [1400e3, 1450e3, 1500e3]
    bolt = leaf(m, "A1-B1", "B1.shear_bolt")
    assert bolt == cs.ShearBolt(500e6, 2200e3, 0.15, 500e6, name="B1.shear_bolt")
    body = leaf(m, "A1-B1", "B1.car_body_end")
    assert body.category == "car_body" and body.crush == [0.0, 0.005, 0.1, 0.5] and body.force[1] == 2500e3
    assert leaf(m, "A1-B1", "contact") == cs.Gap(0.0, 5e9, name="contact")
    fr = m.friction["wheel_rail"]
    assert fr.speed == [0.0, 1.0, 5.0, 20.0]  # km/h -> m/s
    assert fr.mu == [0.15, 0.15, 0.14, 0.12] and fr.static_mu == 0.16
    assert set(m.friction) == {"wheel_rail"}
    assert sc.components["A1-B1/A1.rubber_buffer"] == str(LIB / "rubber_buffer.toml")
    assert sc.components["A2-A1/guide"] == str(LIB / "intermediate_coupler_strong.toml")
    assert "A1-B1/contact" not in sc.components


def test_consist_train_to_wall_and_rk4_options() -> None:
    sc = fixture("train_to_wall")
    m = sc.model
    assert [c.name for c in m.cars] == ["A1", "A2"]
    assert [c.mass for c in m.cars] == [45000.0, 40000.0]
    assert all(c.velocity == 10 / 3.6 and not c.braked and c.friction is None for c in m.cars)
    assert [(i.name, i.rear, i.front) for i in m.interfaces] == [("A2-A1", "A2", "A1"), ("A1-wall", "A1", "wall")]
    assert names(m.interface("A1-wall").assembly) == [
        "A1.car_body_end", "shear_bolt", "end_tube", "hydraulic_buffer", "rubber_buffer", "contact",
    ]
    assert leaf(m, "A1-wall", "contact") == cs.Gap(0.02, 2e9, name="contact")
    assert m.friction == {}
    assert sc.options == {"solver": "rk4", "dt": 2e-5, "t_end": 0.4, "output_dt": 0.002}
    assert sc.collision["standing"] is None and sc.collision["clearance_mm"] == 20.0


def test_mass_to_rig() -> None:
    sc = fixture("rig_rubber")
    m = sc.model
    assert m.cars == [cs.Car("mass", 20500.0, velocity=5 / 3.6)]
    assert [(i.name, i.rear, i.front) for i in m.interfaces] == [("mass-wall", "mass", "wall")]
    assert names(m.interfaces[0].assembly) == ["contact", "rubber_buffer"]
    assert sc.trains == [] and sc.collision["rig"] == "rubber_buffer" and sc.collision["mass_t"] == 20.5


def test_unit_conversions_are_the_decimal_values() -> None:
    sc = loads(_consist(speed="speed_kmh = 25.0", extra_car='{ type = "M", mass_t = 47.1234 }'), base_dir=SCEN)
    assert sc.model.car("A1").velocity == 25 / 3.6 == 6.944444444444445
    assert sc.model.car("A3").mass == 47123.4
    assert units.to_si(40, "t") == 40000.0
    assert units.to_si(1.5, "kN_per_mm") == 1.5e6
    assert units.to_si(0.05, "ms") == 5e-5
    assert units.to_si(12.3, "mm") == 0.0123
    assert units.split_unit("k_eq_kN_per_mm") == ("k_eq", "kN_per_mm", "stiffness")
    assert units.split_unit("return_damping_kN_s_per_m") == ("return_damping", "kN_s_per_m", "damping")
    assert units.split_unit("gravity_mps2") == ("gravity", "mps2", "acceleration")
    assert units.split_unit("mu") is None and units.split_unit("static_mu") is None


def test_doc_consist_example_loads() -> None:
    """The consist example of docs/scenario-format.md, against the fixture library (whose
    names it uses)."""
    text = _doc_blocks()[0]
    assert "[collision]" in text
    text = text.replace('library = ["../../library/reference"]', f"library = [{json.dumps(str(LIB))}]")
    sc = loads(text, reference=False)
    assert len(sc.model.cars) == 20 and sc.model.interfaces[9].name == "A1-B1"
    assert names(sc.model.interface("A2-A1").assembly)[2] == "strong_tube"


def test_doc_explicit_examples_load() -> None:
    blocks = _doc_blocks()
    explicit = next(b for b in blocks if "[[interfaces]]" in b).replace("end_tube_400", "end_tube")
    explicit = explicit.replace('name = "..."', 'name = "doc"')
    sc = loads(explicit, library=[LIB], reference=False)
    assert sc.form == "explicit"
    a = sc.model.interface("A1-B1").assembly
    assert names(a) == ["A1.rubber_buffer", "A1.tube"]
    assert a.members[1].trigger_force == 1800e3
    inline = next(b for b in blocks if b.lstrip().startswith("assembly = {"))
    doc = tomllib.loads(inline)
    assert [m.get("name") for m in doc["assembly"]["series"]] == ["contact", "A1.tube"]


def _doc_blocks() -> list[str]:
    text = (REPO / "docs" / "scenario-format.md").read_text()
    return re.findall(r"```toml\n(.*?)```", text, flags=re.S)


# --------------------------------------------------------------------------- explicit form, round trips


def every_kind_model() -> cs.TrainModel:
    rubber = cs.RubberBuffer([0, 0.05, 0.1], [0, 3e5, 1e6], [0, 1e5, 5e5], 1.5e8, 1e9, 2e8, name="rubber")
    hyd = cs.HydraulicBuffer(
        [0.0, 0.1, 0.2], [0.0, 1.0, 2.0], [[5e4, 6e4, 8e4], [2e5, 2.2e5, 2.5e5], [6e5, 6.3e5, 7e5]], 5e4,
        extrapolation="linear", name="hyd",
    )
    tube = cs.DeformationTube(4e8, 9e5, [0.0, 0.2, 0.4], [8e5, 8.2e5, 8.5e5], name="tube")
    bolt_unlimited = cs.ShearBolt(5e8, 1.2e6, None, 5e8, name="bolt")
    bolt = cs.ShearBolt(5e8, 1.2e6, 0.1 + 0.2, 5e8, name="bolt2")
    body = cs.CarBody([0.0, 0.005, 0.1], [0.0, 1.0e6, 1.1e6], name="body")
    odd = 1 / 3
    return cs.TrainModel(
        cars=[
            cs.Car("A1", 45000.0 + odd, velocity=25 / 3.6, train="A"),
            cs.Car("A2", 40000.0, velocity=25 / 3.6, train="A", friction="brake"),
            cs.Car("B1", 1e-300 + 41000.0, velocity=-0.0, braked=True, friction="brake", train="B"),
            cs.Car("X", 1000.0, velocity=1e-17, braked=True, friction="other.curve"),
        ],
        interfaces=[
            cs.Interface("A2-A1", "A2", "A1", cs.Series(rubber, tube, cs.Parallel(cs.LinearSpring(1e7), cs.Series(cs.Gap(0.05, 1e9), cs.Crush(3e5, 1e9))))),
            cs.Interface("A1-B1", "A1", "B1", cs.Series(cs.Gap(-0.001, 5e9, name="contact"), hyd, rubber, bolt_unlimited, bolt, body)),
            cs.Interface("weird name/1", "B1", "X", cs.Parallel(cs.Series(cs.LinearDamper(1e4), cs.LinearSpring(2e7, name="s")), cs.Series(cs.QuadraticDamper(3e3), cs.LinearSpring(1e8, name="s2", category="car_body")))),
            cs.Interface("X-wall", "X", cs.WALL, cs.Gap(0.0, 1e9)),
        ],
        friction={
            "brake": cs.Friction([0.0, 1.0, 5.0], [0.15, 0.15, 0.14], static_mu=0.16),
            "other.curve": cs.Friction([0.0, 10.0], [0.1, 0.1 + 0.2]),
        },
        name="every kind",
        gravity=9.80665,
    )


def test_explicit_round_trip_every_element_kind(tmp_path: Path) -> None:
    m = every_kind_model()
    kinds = set()

    def collect(node: Any) -> None:
        if isinstance(node, (cs.Series, cs.Parallel)):
            for x in node.members:
                collect(x)
        else:
            kinds.add(node.kind)

    for i in m.interfaces:
        collect(i.assembly)
    assert kinds == set(cs.model.ELEMENT_KINDS)
    m.validate()
    opts = {"solver": "rk4", "dt": 1e-5, "t_end": 0.3, "output_dt": None, "rtol": 1e-7, "atol": 1e-10,
            "max_steps": 1000, "locate_events": False, "kink_min_change": 0.02, "event_tol": 1e-8, "h_max": 1e-3, "h_min": 1e-13,
            "h_init": 1e-6}
    text = dumps(m, opts)
    tomllib.loads(text)  # valid TOML
    assert "output_every_step = true" in text
    sc = loads(text)
    assert sc.form == "explicit"
    assert sc.model == m
    assert sc.options == opts
    # through a file, twice
    p = dump(m, tmp_path / "m.toml", opts)
    again = load(p)
    assert again.model == m and again.options == opts
    assert load(dump(again, tmp_path / "m2.toml")).model == m
    assert sc.trains[0]["name"] == "A" and sc.trains[0]["cars"] == ["A1", "A2"]
    assert sc.collision["kind"] == "explicit" and sc.collision["speed_kmh"] == pytest.approx(25.0)


def test_example_model_round_trip() -> None:
    m = cs.three_car_example()
    assert loads(dumps(m)).model == m
    assert loads(dumps(m, {"t_end": 3})).options == {"t_end": 3.0}


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_consist_round_trip(path: Path, tmp_path: Path) -> None:
    sc = load(path, reference=False)
    out = dump(sc, tmp_path / f"{path.stem}.toml")
    back = load(out)
    assert back.model == sc.model
    assert back.options == sc.options
    assert back.title == sc.title and back.name == sc.name
    assert load(dump(back, tmp_path / "again.toml")).model == sc.model


def test_dump_never_overwrites_and_is_atomic(tmp_path: Path) -> None:
    m = cs.three_car_example()
    p = tmp_path / "s.toml"
    p.write_text("keep me")
    with pytest.raises(FileExistsError):
        dump(m, p)
    assert p.read_text() == "keep me"
    dump(m, p, overwrite=True)
    assert load(p).model == m
    assert [q.name for q in tmp_path.iterdir()] == ["s.toml"]  # no temporary files left
    with pytest.raises(TypeError, match="did you mean 't_end'"):
        dumps(m, {"t_ned": 1.0})


def test_explicit_form_features() -> None:
    text = f"""
name = "explicit features"
library = [{json.dumps(str(LIB))}]

[[cars]]
name = "c1"
mass_t = 20.0
speed_kmh = 7.2
braked = true
friction = "wheel_rail"

[[cars]]
name = "c2"
mass_kg = 21000
friction = "mine"

[friction.mine]
speed_kmh = [0, 36]
mu = [0.2, 0.1]

[[interfaces]]
rear = "c1"
front = "c2"
assembly = {{ series = ["rubber_buffer", {{ component = "end_tube", name = "tube" }}, {{ kind = "gap", gap_mm = 10, k_kN_per_mm = 100 }}] }}

[[interfaces]]
name = "end"
rear = "c2"
front = "wall"
assembly = "end_coupler"
"""
    sc = loads(text, reference=False)
    m = sc.model
    assert m.car("c1").velocity == 2.0 and m.car("c1").mass == 20000.0
    assert m.friction["wheel_rail"].static_mu == 0.16  # taken from the library
    assert m.friction["mine"].speed == [0.0, 10.0]
    assert m.interfaces[0].name == "c1-c2"
    assert names(m.interfaces[0].assembly) == ["rubber_buffer", "tube", "gap"]
    assert m.interfaces[0].assembly.members[2] == cs.Gap(0.01, 1e8)
    assert names(m.interface("end").assembly) == ["rubber_buffer", "hydraulic_buffer", "end_tube", "shear_bolt"]
    assert sc.name == "explicit features" and sc.options == {}


# --------------------------------------------------------------------------- errors

BASE = (SCEN / "train_to_train.toml").read_text().replace('library = ["../library"]', f"library = [{json.dumps(str(LIB))}]")


def _consist(speed: str = "speed_kmh = 15.0", extra_car: str = '"Tc"') -> str:
    return BASE.replace("speed_kmh = 15.0", speed).replace('cars = ["Tc", { type = "M", mass_t = 48.0 }, "Tc"]',
                                                           f'cars = ["Tc", {{ type = "M", mass_t = 48.0 }}, {extra_car}]')


def line_of(text: str, needle: str) -> int:
    for no, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return no
    raise AssertionError(needle)


def scenario_error(text: str, tmp_path: Path, name: str = "case.toml") -> ScenarioError:
    p = tmp_path / name
    p.write_text(text)
    before = p.read_bytes()
    with pytest.raises(ScenarioError) as ei:
        load(p, reference=False)
    assert p.read_bytes() == before  # loading never changes the file
    e = ei.value
    assert e.file is not None
    assert str(e).startswith(e.file)
    return e


ERROR_CASES = [
    # id, replace old, new, key, value, line needle, message parts
    ("unknown car type", '"Tc", "T", {', '"Tc", "Mx", {', "trains[1].cars[1]", "Mx", '"Tc", "Mx"',
     ["unknown car type", "valid names: M, T, Tc", "did you mean 'M'"]),
    ("unknown component", 'intermediate_coupler = "intermediate_coupler"\n\n[solver]',
     'intermediate_coupler = "intermediate_cupler"\n\n[solver]', "trains[1].intermediate_coupler", "intermediate_cupler",
     'intermediate_coupler = "intermediate_cupler"', ["unknown component", "did you mean 'intermediate_coupler'"]),
    ("unknown friction", 'braked = true\nfriction = "wheel_rail"', 'braked = true\nfriction = "wheel_rial"',
     "trains[1].friction", "wheel_rial", '"wheel_rial"', ["unknown friction curve", "did you mean 'wheel_rail'"]),
    ("unknown train", 'standing = "B"', 'standing = "b2"', "collision.standing", "b2", 'standing = "b2"',
     ["unknown train", "valid names: A, B"]),
    ("zero mass", "mass_t = 41.5", "mass_t = 0", "trains[1].cars[2].mass_t", 0, "mass_t = 0", ["must be positive", "> 0"]),
    ("negative mass", "mass_t = 48.0", "mass_t = -48.0", "trains[0].cars[1].mass_t", -48.0, "mass_t = -48.0", ["must be positive"]),
    ("key without unit", "mass_t = 48.0", "mass = 40", "trains[0].cars[1].mass", 40, "mass = 40", ["give mass_t or mass_kg"]),
    ("two units", "speed_kmh = 15.0", "speed_kmh = 15.0\nspeed_mps = 4.0", "collision.speed_mps", 4.0, "speed_mps = 4.0",
     ["two units for one quantity", "speed_kmh", "speed_mps"]),
    ("unknown key", "clearance_mm = 0.0", "clearence_mm = 0.0", "collision.clearence_mm", 0.0, "clearence_mm",
     ["unknown key", "did you mean 'clearance_mm'"]),
    ("wrong unit", "clearance_mm = 0.0", "clearance_kN = 0.0", "collision.clearance_kN", 0.0, "clearance_kN",
     ["'kN' is a force unit, not a length unit", "clearance_mm or clearance_m"]),
    ("wrong type", "braked = true", 'braked = "yes"', "trains[1].braked", "yes", 'braked = "yes"', ["true or false"]),
    ("wrong type list", 'cars = ["Tc", "T", { mass_t = 41.5, body_end = "car_body_end" }]', "cars = 3", "trains[1].cars", 3,
     "cars = 3", ["non-empty list"]),
    ("solver method", 'method = "dopri5"', 'method = "rk45"', "solver.method", "rk45", 'method = "rk45"', ["'rk4', 'dopri5'"]),
    ("negative kink threshold", 'method = "dopri5"', 'method = "dopri5"\nkink_min_change = -0.01', "solver.kink_min_change", -0.01,
     "kink_min_change = -0.01", ["must not be negative", ">= 0"]),
    ("bad coupler position", '{ "1" = ', '{ "3" = ', "trains[0].intermediate_coupler_at.3", "intermediate_coupler_strong",
     '{ "3" = ', ["not an interface of this 3-car train", "valid names: 1, 2"]),
    ("wrong kind", 'end_coupler = "end_coupler"\nintermediate_coupler = "intermediate_coupler"\nintermediate_coupler_at',
     'end_coupler = "wheel_rail"\nintermediate_coupler = "intermediate_coupler"\nintermediate_coupler_at',
     "trains[0].end_coupler", "wheel_rail", 'end_coupler = "wheel_rail"', ["is a friction", "element or assembly item"]),
    ("braked without friction", 'braked = true\nfriction = "wheel_rail"\n', "braked = true\n", "trains[1].braked", True,
     "braked = true", ["a braked train needs a friction curve"]),
    ("missing speed", "speed_kmh = 15.0\n", "", "collision.speed", None, "[collision]", ["give speed_kmh or speed_mps"]),
    # solver options that contradict each other (defaults: h_max 5 ms, h_min 1e-12 s)
    ("h_min above the default h_max", "rtol = 1e-6", "rtol = 1e-6\nh_min_s = 1.0", "solver.h_min_s", 1.0, "h_min_s = 1.0",
     ["the smallest step is above the largest", "h_max 0.005 s (the default)", "expected h_min at most h_max"]),
    ("h_max below h_min", "rtol = 1e-6", "rtol = 1e-6\nh_max_ms = 1e-12", "solver.h_max_ms", 1e-12, "h_max_ms",
     ["the smallest step is above the largest", "h_min 1e-12 s (the default)"]),
    ("h_init above h_max", "rtol = 1e-6", "rtol = 1e-6\nh_max_ms = 2.0\nh_init_ms = 3.0", "solver.h_init_ms", 3.0, "h_init_ms",
     ["outside [1e-12 s, 0.002 s]", "h_max_ms = 2.0", "a first step between h_min and h_max"]),
    ("h_init below h_min", "rtol = 1e-6", "rtol = 1e-6\nh_min_ms = 1.0\nh_init_ms = 0.5", "solver.h_init_ms", 0.5, "h_init_ms",
     ["outside [0.001 s, 0.005 s]"]),
    ("rtol of 1", "rtol = 1e-6", "rtol = 1.0", "solver.rtol", 1.0, "rtol = 1.0", ["a relative tolerance below 1"]),
    ("output_dt above the duration", "output_dt_ms = 1.0", "output_dt_ms = 600.0", "solver.output_dt_ms", 600.0, "output_dt_ms",
     ["the output interval is longer than the run", "duration_s = 0.5", "at most the duration"]),
    # the name is the results folder's name (results/<name>): a plain folder name only
    ("name is an absolute path", 'name = "three_into_three"', 'name = "/tmp/victim"', "name", "/tmp/victim", 'name = "/tmp/victim"',
     ["not usable as the results folder name", "holds '/'", "plain folder name"]),
    ("name climbs out of results", 'name = "three_into_three"', 'name = "../x"', "name", "../x", 'name = "../x"', ["holds '/'"]),
    ("name is the parent folder", 'name = "three_into_three"', 'name = ".."', "name", "..", 'name = ".."', ["starts with '.'"]),
    ("name with a backslash", 'name = "three_into_three"', 'name = "a\\\\b"', "name", "a\\b", 'name = "a', ["holds '\\\\'"]),
    ("name with a control character", 'name = "three_into_three"', 'name = "a\\tb"', "name", "a\tb", 'name = "a', ["holds '\\t'"]),
    ("name with a colon", 'name = "three_into_three"', 'name = "c:x"', "name", "c:x", 'name = "c:x"', ["holds ':'"]),
    ("empty name", 'name = "three_into_three"', 'name = ""', "name", "", 'name = ""', ["the name is empty"]),
    ("reserved name", 'name = "three_into_three"', 'name = "NUL"', "name", "NUL", 'name = "NUL"', ["reserved device name"]),
]


def test_solver_options_that_do_not_contradict_load(tmp_path: Path) -> None:
    # a run shorter than the default output interval (no output_dt given), and dopri5's step
    # sizes with RK4, which ignores them: nothing contradicts (both were refused at first)
    short = BASE.replace("duration_s = 0.5\noutput_dt_ms = 1.0", "duration_ms = 0.5")
    assert short != BASE and loads(short, file=tmp_path / "s.toml", reference=False).options["t_end"] == 0.0005
    rk4 = BASE.replace('method = "dopri5"', 'method = "rk4"\ndt_ms = 0.1\nh_min_s = 1.0')
    assert rk4 != BASE and loads(rk4, file=tmp_path / "r.toml", reference=False).options["solver"] == "rk4"


@pytest.mark.parametrize("case", ERROR_CASES, ids=[c[0] for c in ERROR_CASES])
def test_scenario_errors(case: tuple[Any, ...], tmp_path: Path) -> None:
    _id, old, new, key, value, needle, parts = case
    assert old in BASE, old
    text = BASE.replace(old, new, 1)
    e = scenario_error(text, tmp_path)
    msg = str(e)
    assert e.key == key, msg
    assert e.value == value and type(e.value) is type(value), msg
    assert e.line == line_of(text, needle), msg
    assert e.file == str(tmp_path / "case.toml")
    assert f", line {e.line}" in msg and key in msg
    if value is not None:
        assert repr(value) in msg or str(value).lower() in msg
    for part in parts:
        assert part in msg, (part, msg)
    assert e.expected


def test_plain_names_are_accepted_and_a_bad_file_stem_is_refused(tmp_path: Path) -> None:
    for name in ("rig_rubber_buffer_7.0kmh", "explicit features", "Zug-A (25 kmh)", "größe"):
        assert loads(BASE.replace('"three_into_three"', json.dumps(name)), reference=False).name == name
    # without a name the file stem names the folder; a stem like '.' is refused, pointing to `name`
    e = scenario_error(BASE.replace('name = "three_into_three"\n', ""), tmp_path, name="..toml")
    assert e.key == "name" and e.missing and "the file stem '.'" in str(e) and 'give name = "..."' in str(e)


def test_toml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    text = BASE.replace("braked = true", "braked = ")
    e = scenario_error(text, tmp_path)
    assert e.line == line_of(text, "braked = \n") if False else e.line == text.splitlines().index("braked = ") + 1
    assert "TOML syntax error" in str(e) and f"line {e.line}" in str(e)
    assert e.value == "braked ="


def test_mixed_forms_and_no_model(tmp_path: Path) -> None:
    e = scenario_error(BASE + '\n[[cars]]\nname = "x"\nmass_t = 1\n', tmp_path)
    assert e.key == "cars" and "mixed" in str(e)
    e = scenario_error('name = "nothing"\n', tmp_path)
    assert "describes no model" in str(e)


def copy_data(tmp_path: Path) -> Path:
    d = tmp_path / "data"
    shutil.copytree(DATA, d)
    return d


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, 1))


def load_error(d: Path) -> ScenarioError:
    snapshot = {p: p.read_bytes() for p in d.rglob("*") if p.is_file()}
    with pytest.raises(ScenarioError) as ei:
        load(d / "scenarios" / "train_to_train.toml", reference=False)
    assert {p: p.read_bytes() for p in d.rglob("*") if p.is_file()} == snapshot  # nothing changed on disk
    return ei.value


CSV_CASES = [
    # id, file, old, new, key (column), value, data row, parts
    ("unsorted deflection", "curves/rubber_buffer.csv", "60,380,190", "30,380,190", "deflection_mm", 30, 4,
     ["must increase strictly", "not sorted"]),
    ("non-monotonic loading", "curves/rubber_buffer.csv", "60,380,190", "60,200,190", "loading_kN", 200, 4,
     ["loading curve must increase strictly"]),
    ("unloading above loading", "curves/rubber_buffer.csv", "60,380,190", "60,380,400", "unloading_kN", 400, 4,
     ["unloading curve lies above the loading curve", "380"]),
    ("not a number", "curves/rubber_buffer.csv", "60,380,190", "60,38o,190", "loading_kN", "38o", 4, ["not a number"]),
    ("unsorted friction speed", "curves/wheel_rail.csv", "18,0.14", "2,0.14", "speed_kmh", 2, 3, ["must increase strictly"]),
    ("tube plateau unsorted", "curves/intermediate_tube.csv", "100,1450", "250,1450", "stroke_mm", 200, 3, ["must increase strictly"]),
    ("hydraulic force falls with velocity", "curves/hydraulic_buffer.csv", "100,0.5,240\n", "100,0.5,80\n", "force_kN", 80, 6,
     ["force must increase with velocity"]),
    ("car body steeper than elastic", "curves/car_body_end.csv", "100,2600", "6,3600", "force_kN", 3600, 3,
     ["no steeper than the first (elastic) one"]),
]


@pytest.mark.parametrize("case", CSV_CASES, ids=[c[0] for c in CSV_CASES])
def test_csv_curve_errors_name_file_column_and_row(case: tuple[Any, ...], tmp_path: Path) -> None:
    _id, rel, old, new, column, value, row, parts = case
    d = copy_data(tmp_path)
    csv_path = d / "library" / rel
    edit(csv_path, old, new)
    e = load_error(d)
    msg = str(e)
    assert e.file == str(csv_path.resolve()), msg
    assert e.key == column and e.value == value and e.row == row, msg
    header = next(no for no, line in enumerate(csv_path.read_text().splitlines(), 1) if not line.startswith("#"))
    assert e.line == header + row
    assert f"{csv_path.name}, line {e.line} (data row {row})" in msg and column in msg
    for part in parts:
        assert part in msg, (part, msg)


HEADER_CASES = [
    ("column without unit", "deflection_mm,", "deflection,", "deflection", ["names no unit", "deflection_mm or deflection_m"]),
    ("column with a wrong unit", "deflection_mm,", "deflection_kN,", "deflection_kN", ["'kN' is not a unit of deflection"]),
    ("unknown column", "deflection_mm,", "deflexion_mm,", "deflexion_mm", ["unknown column", "did you mean 'deflection_mm'"]),
    ("two units", "loading_kN,", "deflection_m,", "deflection_m", ["two units for one quantity"]),
]


@pytest.mark.parametrize("case", HEADER_CASES, ids=[c[0] for c in HEADER_CASES])
def test_csv_header_errors(case: tuple[Any, ...], tmp_path: Path) -> None:
    _id, old, new, key, parts = case
    d = copy_data(tmp_path)
    csv_path = d / "library" / "curves" / "rubber_buffer.csv"
    edit(csv_path, old, new)
    e = load_error(d)
    assert e.file == str(csv_path.resolve()) and e.key == key and e.line == 2
    assert f"column '{key}'" in str(e)
    for part in parts:
        assert part in str(e), (part, str(e))


def test_hydraulic_map_needs_full_grid(tmp_path: Path) -> None:
    d = copy_data(tmp_path)
    edit(d / "library" / "curves" / "hydraulic_buffer.csv", "200,1.0,730\n", "")
    e = load_error(d)
    assert "stroke_mm = 200.0, velocity_mps = 1.0 is missing" in str(e) and e.file.endswith("hydraulic_buffer.csv")
    d = copy_data(tmp_path / "b")
    edit(d / "library" / "curves" / "hydraulic_buffer.csv", "200,1.0,730\n", "200,1.0,730\n200,1.0,731\n")
    e = load_error(d)
    assert "given twice" in str(e) and e.key == "force_kN"


def test_library_item_errors(tmp_path: Path) -> None:
    d = copy_data(tmp_path)
    item = d / "library" / "rubber_buffer.toml"
    edit(item, "k_eq_kN_per_mm = 60.0", "k_eq_kN_per_mm = 10.0")
    e = load_error(d)
    assert e.file == str(item.resolve()) and e.key == "k_eq_kN_per_mm" and e.value == 10.0
    assert e.line == line_of(item.read_text(), "k_eq_kN_per_mm") and "at least 30 kN/mm" in str(e)

    d = copy_data(tmp_path / "b")
    item = d / "library" / "rubber_buffer.toml"
    edit(item, "k_solid_kN_per_mm", "k_sold_kN_per_mm")
    e = load_error(d)
    assert e.key == "k_sold_kN_per_mm" and "did you mean 'k_solid_kN_per_mm'" in str(e) and e.line == 6

    d = copy_data(tmp_path / "c")
    item = d / "library" / "end_tube.toml"
    edit(item, "trigger_force_kN = 1800.0", "trigger_force_kN = 1000.0")
    e = load_error(d)
    assert e.key == "trigger_force_kN" and "below the plateau force" in str(e)

    d = copy_data(tmp_path / "d")
    item = d / "library" / "end_tube.toml"
    edit(item, "[0.0, 200.0, 400.0]", "[0.0, 400.0, 200.0]")
    e = load_error(d)
    assert e.key == "plateau_stroke_mm[2]" and e.value == 200.0 and e.line == line_of(item.read_text(), "plateau_stroke_mm")

    d = copy_data(tmp_path / "e")
    edit(d / "library" / "intermediate_coupler.toml", '"intermediate_tube"]', '"intermediate_tube", "intermediate_coupler"]')
    e = load_error(d)
    assert "circular reference" in str(e)

    d = copy_data(tmp_path / "f")
    edit(d / "library" / "intermediate_coupler.toml", '"intermediate_tube"]', '"intermediate_tube", "rubber_buffer"]')
    e = load_error(d)
    assert "element name 'rubber_buffer' is used twice" in str(e)

    d = copy_data(tmp_path / "g")
    edit(d / "library" / "rubber_buffer.toml", "curves/rubber_buffer.csv", "curves/rubber.csv")
    e = load_error(d)
    assert e.key == "curve" and "does not exist" in str(e)

    d = copy_data(tmp_path / "h")
    edit(d / "library" / "T.toml", "mass_t = 40.0", "mass = 40.0")
    e = load_error(d)
    assert e.file.endswith("T.toml") and "give mass_t or mass_kg" in str(e)

    # static friction below the sliding friction at rest (a stopping car would chatter)
    d = copy_data(tmp_path / "i")
    item = d / "library" / "wheel_rail.toml"
    edit(item, "static_mu = 0.16", "static_mu = 0.05")
    e = load_error(d)
    assert e.file == str(item.resolve()) and e.key == "static_mu" and e.value == 0.05 and e.line == 4
    assert "at least the sliding friction at rest" in str(e)


def test_core_model_error_becomes_scenario_error(tmp_path: Path) -> None:
    # a hydraulic buffer alone (no elastic element in series): only the core knows
    text = """
[[cars]]
name = "c"
mass_t = 10

[[interfaces]]
rear = "c"
front = "wall"

[interfaces.assembly]
kind = "hydraulic_buffer"
stroke_mm = [0, 100]
velocity_mps = [0, 1]
force_kN = [[10, 20], [30, 40]]
return_damping_kN_s_per_m = 10
"""
    e = scenario_error(text, tmp_path)
    assert isinstance(e, cs.ModelError)
    assert e.key == "interfaces[0].assembly[hydraulic_buffer]" and e.value == "hydraulic_buffer"
    assert "in series with at least one elastic element" in str(e) and "interface 'c-wall'" in str(e)
    assert e.line == line_of(text, "[[interfaces]]")


def test_explicit_errors(tmp_path: Path) -> None:
    text = dumps(cs.three_car_example())
    bad = text.replace('rear = "A2"', 'rear = "A22"', 1)
    e = scenario_error(bad, tmp_path)
    assert e.key == "interfaces[1].rear" and e.value == "A22" and "did you mean 'A2'" in str(e)
    assert e.line == line_of(bad, 'rear = "A22"')
    lines = text.splitlines()
    k = [i for i, l in enumerate(lines) if l.startswith("k_eq_N_per_m")][2]
    lines[k] = "k_eq_N_per_m = -1.0"
    e = scenario_error("\n".join(lines), tmp_path)
    assert e.line == k + 1 and e.key.startswith("interfaces[2].assembly.series[") and e.key.endswith("k_eq_N_per_m")
    e = scenario_error(text.replace('kind = "gap"', 'kind = "gapp"', 1), tmp_path)
    assert "did you mean 'gap'" in str(e) and e.key.endswith(".kind")
    e = scenario_error(text.replace('friction = "brake"', 'friction = "brakes"', 1), tmp_path)
    assert "unknown friction curve" in str(e) and "did you mean 'brake'" in str(e)


def test_scenario_error_attributes_and_pickle() -> None:
    with pytest.raises(ScenarioError) as ei:
        loads(BASE.replace('"Tc", "T", {', '"Tc", "Mx", {'), file="/x/y.toml", reference=False)
    e = ei.value
    assert (e.file, e.key, e.value, e.line) == ("/x/y.toml", "trains[1].cars[1]", "Mx", line_of(BASE, '"Tc", "T", {'))
    assert e.names == ["M", "T", "Tc"] and e.matches[0] == "M" and e.path == e.key
    assert e.expected and e.reason == "unknown car type"
    e2 = pickle.loads(pickle.dumps(e))
    assert str(e2) == str(e) and e2.line == e.line


# --------------------------------------------------------------------------- warnings


def test_warnings_for_implausible_values(tmp_path: Path) -> None:
    text = _consist(speed="speed_kmh = 250.0", extra_car='{ type = "M", mass_t = 160.0 }').replace("duration_s = 0.5", "duration_s = 61")
    sc = loads(text, file=tmp_path / "w.toml", reference=False)
    w = "\n".join(sc.warnings)
    assert len(sc.warnings) == 3, sc.warnings
    assert f"line {line_of(text, 'speed_kmh = 250.0')}: collision.speed_kmh = 250.0: implausible speed" in w
    assert "trains[0].cars[2].mass_t = 160.0: implausible mass of car A3: 160 t (outside 5-150 t)" in w
    assert "solver.duration_s = 61: implausible duration" in w
    d = copy_data(tmp_path)
    edit(d / "library" / "curves" / "wheel_rail.csv", "0,0.15", "0,0.6")
    edit(d / "library" / "wheel_rail.toml", "static_mu = 0.16", "static_mu = 0.6")
    edit(d / "library" / "T.toml", "mass_t = 40.0", "mass_t = 4.0")
    sc = load(d / "scenarios" / "train_to_train.toml", reference=False)
    w = "\n".join(sc.warnings)
    assert "implausible friction coefficient 0.6 in curve 'wheel_rail'" in w
    assert "T.toml, line 2: mass_t = 4.0: implausible mass of car B2: 4 t" in w
    assert fixture("train_to_train").warnings == []


# --------------------------------------------------------------------------- library


def test_library_api(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    lib = Library([LIB], env=False, reference=False)
    assert lib.names("car") == ["M", "T", "Tc"]
    assert lib.names("friction") == ["wheel_rail"]
    assert "end_coupler" in lib and lib.kind("end_coupler") == "assembly"
    assert lib.file("rubber_buffer") == (LIB / "rubber_buffer.toml").resolve()
    node = lib.node("end_coupler")
    assert isinstance(node, cs.Series) and names(node) == ["rubber_buffer", "hydraulic_buffer", "end_tube", "shear_bolt"]
    assert lib.node("end_coupler") is not node and lib.node("end_coupler") == node  # fresh copies
    assert lib.car("M").mass == 45000.0 and lib.car("M").body_end == "car_body_end"
    assert lib.friction("wheel_rail").static_mu == 0.16
    with pytest.raises(ScenarioError, match="did you mean 'rubber_buffer'"):
        lib.node("rubber_bufer")
    assert reference_library_path() == REPO / "library" / "reference"
    # COUPLERSIM_LIBRARY adds folders (searched before the reference library)
    extra = tmp_path / "extra"
    extra.mkdir()
    (extra / "heavy.toml").write_text('kind = "car"\nmass_t = 60\nbody_end = "car_body_end"\n')
    monkeypatch.setenv("COUPLERSIM_LIBRARY", str(extra))
    sc = loads(BASE.replace('"Tc", "T", {', '"Tc", "heavy", {'), reference=False)
    assert sc.model.car("B2").mass == 60000.0 and str(extra) in sc.library
    # the scenario's own folders come first
    assert Library([LIB]).folders[:2] == [LIB.resolve(), extra.resolve()]


def test_relative_paths_of_text_scenarios() -> None:
    text = (SCEN / "train_to_wall.toml").read_text()
    assert loads(text, base_dir=SCEN, reference=False).model == fixture("train_to_wall").model
    with pytest.raises(ScenarioError, match="is not a folder"):
        loads(text, base_dir=DATA, reference=False)


def test_toml_line_index() -> None:
    text = """a = 1
[t]
b = [
  [1, 2],
  [3],
]
c = { d = 1,
      e = 2 }
[[arr]]
x = 1
[[arr]]
x = 2
[[arr.sub]]
y = "[not a header]"
[arr.tbl]
"quoted.key" = 3
"""
    tl = TomlLines(text)
    assert tl.line(("a",)) == 1 and tl.line(("t",)) == 2 and tl.line(("t", "b")) == 3
    assert tl.line(("t", "c")) == 7 and tl.line(("t", "c", "e")) == 8
    assert tl.line(("arr", 0, "x")) == 10 and tl.line(("arr", 1, "x")) == 12
    assert tl.line(("arr", 1, "sub", 0, "y")) == 14 and tl.line(("arr", 1, "tbl", "quoted.key")) == 16
    assert tl.line(("t", "b", 1)) == 3 and tl.line(("nothing",)) is None


# --------------------------------------------------------------------------- schema


def _validator() -> Any:
    try:
        import jsonschema  # noqa: F401 - optional; not a dependency
    except ImportError:
        return None
    return jsonschema


def test_schema_is_valid_json_schema() -> None:
    for which in ("scenario", "library_item"):
        s = schema(which)
        json.dumps(s)  # plain JSON
        assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        js = _validator()
        if js is not None:
            js.Draft202012Validator.check_schema(s)
        else:
            _check_keywords(s)
    with pytest.raises(ValueError):
        schema("nope")


def _documents() -> list[tuple[str, str, Any]]:
    docs = []
    for p in FIXTURES:
        docs.append(("scenario", p.name, tomllib.loads(p.read_text())))
        docs.append(("scenario", p.name + " (explicit)", tomllib.loads(dumps(load(p, reference=False)))))
    docs.append(("scenario", "every kind", tomllib.loads(dumps(every_kind_model(), {"output_dt": None, "t_end": 1.0}))))
    for p in sorted(LIB.glob("*.toml")):
        docs.append(("library_item", p.name, tomllib.loads(p.read_text())))
    ref = reference_library_path()
    for p in sorted(ref.glob("**/*.toml")) if ref.is_dir() else []:
        docs.append(("library_item", "reference/" + p.name, tomllib.loads(p.read_text())))
    for p in sorted((REPO / "scenarios").glob("**/*.toml")):
        docs.append(("scenario", "scenarios/" + p.name, tomllib.loads(p.read_text())))
    return docs


def test_fixtures_validate_against_the_schema() -> None:
    js = _validator()
    for which, name, doc in _documents():
        s = schema(which)
        if js is not None:
            errors = [e.message for e in js.Draft202012Validator(s).iter_errors(doc)]
            assert not errors, (name, errors[:3])
        else:
            assert _valid(doc, s, s), name


def test_schema_rejects_bad_documents() -> None:
    js = _validator()
    s = schema()
    good = tomllib.loads((SCEN / "train_to_train.toml").read_text())

    def valid(doc: Any) -> bool:
        return js.Draft202012Validator(s).is_valid(doc) if js is not None else _valid(doc, s, s)

    assert valid(good)
    for mutate in (
        lambda d: d["collision"].update(speed=3),  # no unit
        lambda d: d["collision"].update(speed_mps=3),  # two units
        lambda d: d["collision"].pop("speed_kmh"),  # missing
        lambda d: d["collision"].update(kind="train_to_moon"),
        lambda d: d["collision"].update(rig="rubber_buffer"),  # only for mass_to_rig
        lambda d: d["trains"][0]["cars"].append({"mass": 40}),
        lambda d: d["trains"][0].update(intermediate_coupler_at={"x": "y"}),
        lambda d: d["solver"].update(dt_ms=-1),
        lambda d: d.update(cars=[{"name": "x", "mass_kg": 1.0}]),  # mixed forms
        lambda d: d.update(schema_version=2),
    ):
        import copy

        doc = copy.deepcopy(good)
        mutate(doc)
        assert not valid(doc), doc
    item = schema("library_item")
    rb = tomllib.loads((LIB / "rubber_buffer.toml").read_text())
    ok = js.Draft202012Validator(item).is_valid if js is not None else (lambda d: _valid(d, item, item))
    assert ok(rb)
    assert not ok({**rb, "deflection_mm": [0, 1]})  # curve and inline lists
    assert not ok({k: v for k, v in rb.items() if k != "curve"})  # no curve at all
    assert not ok({**rb, "kind": "rubber"})


# A small validator for the keywords the schema uses, for when jsonschema is not installed.
_KNOWN = {
    "$schema", "$defs", "$ref", "title", "description", "type", "properties", "additionalProperties",
    "patternProperties", "required", "items", "minItems", "enum", "const", "anyOf", "oneOf", "allOf", "not",
    "if", "then", "else", "minimum", "exclusiveMinimum", "pattern",
}


def _check_keywords(s: Any) -> None:
    if isinstance(s, dict):
        unknown = set(s) - _KNOWN
        assert not unknown, unknown
        for k, v in s.items():
            if k in ("properties", "patternProperties", "$defs"):
                for sub in v.values():
                    _check_keywords(sub)
            elif k in ("anyOf", "oneOf", "allOf"):
                assert isinstance(v, list) and v
                for sub in v:
                    _check_keywords(sub)
            elif k in ("items", "not", "if", "then", "else", "additionalProperties") and isinstance(v, dict):
                _check_keywords(v)
            elif k == "$ref":
                assert v.startswith("#/$defs/")
    else:
        assert isinstance(s, bool)


def _valid(doc: Any, s: Any, root: dict[str, Any]) -> bool:
    if s is True or s == {}:
        return True
    if s is False:
        return False
    if "$ref" in s:
        target = root["$defs"][s["$ref"].split("/")[-1]]
        if not _valid(doc, target, root):
            return False
    types = {"object": dict, "array": list, "string": str, "boolean": bool}
    t = s.get("type")
    if t is not None:
        if t == "number":
            if not isinstance(doc, (int, float)) or isinstance(doc, bool):
                return False
        elif t == "integer":
            if not isinstance(doc, int) or isinstance(doc, bool):
                return False
        elif not isinstance(doc, types[t]):
            return False
    if "const" in s and doc != s["const"]:
        return False
    if "enum" in s and doc not in s["enum"]:
        return False
    if isinstance(doc, (int, float)) and not isinstance(doc, bool):
        if "minimum" in s and not doc >= s["minimum"]:
            return False
        if "exclusiveMinimum" in s and not doc > s["exclusiveMinimum"]:
            return False
    if isinstance(doc, str) and "pattern" in s and not re.search(s["pattern"], doc):
        return False
    if isinstance(doc, list):
        if len(doc) < s.get("minItems", 0):
            return False
        if "items" in s and not all(_valid(x, s["items"], root) for x in doc):
            return False
    if isinstance(doc, dict):
        if any(k not in doc for k in s.get("required", [])):
            return False
        props = s.get("properties", {})
        pats = s.get("patternProperties", {})
        for k, v in doc.items():
            matched = False
            if k in props:
                matched = True
                if not _valid(v, props[k], root):
                    return False
            for p, sub in pats.items():
                if re.search(p, k):
                    matched = True
                    if not _valid(v, sub, root):
                        return False
            if not matched and "additionalProperties" in s and not _valid(v, s["additionalProperties"], root):
                return False
    if "allOf" in s and not all(_valid(doc, x, root) for x in s["allOf"]):
        return False
    if "anyOf" in s and not any(_valid(doc, x, root) for x in s["anyOf"]):
        return False
    if "oneOf" in s and sum(_valid(doc, x, root) for x in s["oneOf"]) != 1:
        return False
    if "not" in s and _valid(doc, s["not"], root):
        return False
    if "if" in s:
        branch = s.get("then") if _valid(doc, s["if"], root) else s.get("else")
        if branch is not None and not _valid(doc, branch, root):
            return False
    return True


# --------------------------------------------------------------------------- simulation


@pytest.mark.parametrize("name,t_end", [("train_to_train", 0.25), ("train_to_wall", 0.4), ("rig_rubber", 0.3)])
def test_loaded_fixture_simulates_with_closed_energy_balance(name: str, t_end: float) -> None:
    sc = fixture(name)
    r = sc.simulate(t_end=t_end)
    s = r.summary
    assert s["initial_energy_j"] == pytest.approx(sc.model.initial_energy_j)
    assert abs(s["balance_error"]) < 1e-4
    assert math.isfinite(s["final_kinetic_j"])
    # something happened: the collision interface carried force
    peak = max(i["peak_force_n"] for i in s["interfaces"])
    assert peak > 100e3
    # same result through the explicit form
    r2 = cs.simulate(loads(dumps(sc)).model, **{**sc.options, "t_end": t_end})
    assert r2.summary["balance_error"] == s["balance_error"]
