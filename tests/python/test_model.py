"""The Python model classes produce exactly the core's serde form and read it back."""

from __future__ import annotations

import json

import pytest

import couplersim as cs
from couplersim import _core
from couplersim import units as u


def every_kind_model() -> cs.TrainModel:
    """A model using every element kind, both compositions and every optional field."""
    rubber = cs.RubberBuffer(
        deflection=[0, 0.05, 0.1],
        loading=[0, 300e3, 1000e3],
        unloading=[0, 100e3, 500e3],
        k_eq=5e7,
        k_solid=1e9,
        k_tension=2e7,
        name="rubber",
    )
    hyd = cs.HydraulicBuffer(
        stroke=[0, 0.1, 0.2],
        velocity=[0, 1, 2],
        force=[[50e3, 60e3, 80e3], [250e3, 260e3, 280e3], [850e3, 860e3, 880e3]],
        return_damping=5e4,
        extrapolation="linear",
    )
    assembly = cs.Series(
        cs.Gap(0.01, 1e9, name="slack"),
        cs.Parallel(cs.LinearSpring(1e7), cs.LinearDamper(1e4)),
        rubber,
        hyd,
        cs.DeformationTube(k=4e8, trigger_force=1.2e6, plateau_stroke=[0, 0.2], plateau_force=[1e6, 1.1e6]),
        cs.ShearBolt(k=1e9, shear_force=2e6, free_travel=None, k_end=1e9),
        cs.ShearBolt(k=1e9, shear_force=2e6, free_travel=0.3, k_end=1e9, name="bolt2"),
        cs.Crush(force=3e6, k=1e9, category="car_body"),
        cs.CarBody(crush=[0, 0.01, 0.5], force=[0, 2e6, 2.5e6]),
    )
    return cs.TrainModel(
        cars=[
            cs.Car("a", 45 * u.tonne, velocity=10 * u.kmh, train="A"),
            cs.Car("b", 40 * u.tonne, braked=True, friction="brake", train="B"),
        ],
        interfaces=[
            cs.Interface("a-b", "a", "b", assembly),
            cs.Interface("b-wall", "b", cs.WALL, cs.QuadraticDamper(1e5)),
        ],
        friction={"brake": cs.Friction(speed=[0, 10], mu=[0.15, 0.12], static_mu=0.17), "other": cs.Friction([0, 1], [0.1, 0.1])},
        name="every kind",
        gravity=9.80665,
    )


@pytest.mark.parametrize("make", [every_kind_model, cs.three_car_example])
def test_dict_round_trip(make) -> None:
    m = make()
    assert cs.TrainModel.from_dict(m.to_dict()) == m
    assert cs.TrainModel.from_json(m.to_json()) == m


@pytest.mark.parametrize("make", [every_kind_model, cs.three_car_example])
def test_to_dict_is_exactly_the_core_serde_form(make) -> None:
    m = make()
    canonical = json.loads(_core.canonical_model_json(m.to_json()))
    assert canonical == m.to_dict()


def test_node_forms() -> None:
    d = cs.Series(cs.Gap(0, 1e9), cs.Parallel(cs.LinearSpring(1.0), cs.LinearDamper(2.0))).to_dict()
    assert d == {
        "series": [
            {"element": {"name": "gap", "category": "coupler", "model": {"kind": "gap", "gap": 0.0, "k": 1e9}}},
            {
                "parallel": [
                    {"element": {"name": "linear_spring", "category": "coupler", "model": {"kind": "linear_spring", "k": 1.0}}},
                    {"element": {"name": "linear_damper", "category": "coupler", "model": {"kind": "linear_damper", "c": 2.0}}},
                ]
            },
        ]
    }
    assert cs.CarBody(crush=[0, 1], force=[0, 1]).category == "car_body"


def test_from_dict_fills_core_defaults() -> None:
    d = {
        "cars": [{"name": "c", "mass": 1000.0}],
        "interfaces": [{"name": "i", "rear": "c", "front": "wall", "assembly": {"element": {"name": "s", "model": {"kind": "linear_spring", "k": 1e6}}}}],
    }
    m = cs.TrainModel.from_dict(d)
    assert m.gravity == 9.81 and m.friction == {} and m.cars[0].velocity == 0.0
    assert m.interfaces[0].assembly == cs.LinearSpring(1e6, name="s")
    # what the core reads equals what the Python side reads
    assert json.loads(_core.canonical_model_json(json.dumps(d))) == m.to_dict()


def test_from_dict_unknown_kind_names_path() -> None:
    d = cs.three_car_example().to_dict()
    d["interfaces"][1]["assembly"]["series"][0]["element"]["model"]["kind"] = "rubberbuffer"
    with pytest.raises(cs.ModelError) as ei:
        cs.TrainModel.from_dict(d)
    assert ei.value.path == "interfaces[1].assembly.series[0].element.model.kind"
    assert "rubber_buffer" in str(ei.value)


def test_a_value_that_is_not_finite_names_its_path() -> None:
    # JSON has no NaN: the core's reader said only "expected value at line 1 column 75"
    m = cs.three_car_example()
    m.cars[0].mass = float("nan")
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(m, t_end=0.1)
    assert ei.value.path == "cars[0].mass" and "finite" in str(ei.value) and "nan" in str(ei.value)
    m = cs.three_car_example()
    m.interfaces[1].assembly.members[0].k_eq = float("inf")
    with pytest.raises(cs.ModelError) as ei:
        m.validate()
    assert ei.value.path == "interfaces[1].assembly.series[0].element.model.k_eq" and "inf" in str(ei.value)
    # a finite speed whose energy is not: the run failed later, in a series solve
    m = cs.three_car_example()
    m.cars[0].velocity = 1e300
    with pytest.raises(cs.ModelError) as ei:
        m.validate()
    assert ei.value.path == "cars[0].velocity" and "kinetic energy" in str(ei.value)


def test_units() -> None:
    assert 60 * u.tonne == 60_000
    assert abs(36 * u.kmh - 10.0) < 1e-12
    assert 5 * u.kN == 5000 and 3 * u.mm == 0.003 and 2 * u.kJ == 2000
    assert u.to_kmh(10.0) == pytest.approx(36.0)


def test_validate_and_schema() -> None:
    cs.three_car_example().validate()
    cs.validate(cs.three_car_example().to_dict())
    assert cs.schema_version() == "1"
    names = _core.branch_names()
    assert names[0] == "elastic" and names[12] == "free" and len(names) == 13


def test_package_doctests() -> None:
    import doctest

    assert doctest.testmod(cs, raise_on_error=False).failed == 0
