"""Running models: closed-form checks, result tables, the example."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import couplersim as cs
from couplersim import result as res

from conftest import wall_model

M, K, V0 = 20_000.0, 2.0e7, 2.0


@pytest.mark.parametrize("solver", ["dopri5", "rk4"])
@pytest.mark.parametrize("through", ["gap", "series"])
def test_mass_into_wall_peak_force_and_energy(solver: str, through: str) -> None:
    if through == "gap":
        assembly: cs.model.Node = cs.Gap(0.0, K)
        k_eff = K
    else:
        # a stiff contact in series with the spring: the series stiffness applies
        k_gap = 1e10
        assembly = cs.Series(cs.Gap(0.0, k_gap, name="contact"), cs.LinearSpring(K, name="spring"))
        k_eff = 1.0 / (1.0 / K + 1.0 / k_gap)
    r = cs.simulate(wall_model(M, V0, assembly), solver=solver, t_end=0.2, dt=1e-5, output_dt=1e-4)
    expect = V0 * math.sqrt(k_eff * M)
    peak = r.interfaces["buffer"]["force_N"].max()
    assert abs(peak - expect) / expect < 1e-3
    assert abs(r.summary["balance_error"]) < 1e-6
    # over the run, too (samples inside dopri5 steps are interpolated: a bit looser)
    assert r.summary["max_abs_balance_error"] < 1e-5
    assert np.max(np.abs(r.energy["balance_error"])) < 1e-5
    # contact is over after half a period: the car rebounds at -v0, the energy is kinetic again
    assert r.cars["car"]["speed_mps"].iloc[-1] == pytest.approx(-V0, rel=1e-4)
    assert r.energy["kinetic_J"].iloc[-1] == pytest.approx(0.5 * M * V0**2, rel=1e-4)
    assert list(r.events["kind"]) == ["contact", "separation"]
    assert r.events["time_s"].iloc[1] == pytest.approx(math.pi * math.sqrt(M / k_eff), rel=1e-3)


def test_time_series_layout() -> None:
    r = cs.simulate(wall_model(), t_end=0.05, output_dt=1e-3)
    assert isinstance(r.time, np.ndarray)
    assert r.time[0] == 0.0 and r.time[-1] == pytest.approx(0.05)
    assert len(r.time) == 51
    assert r.array("car_v").shape == (51, 1)
    assert r.array("e_kinetic").shape == (51,)
    # every accepted step when output_dt is None
    r2 = cs.simulate(wall_model(), t_end=0.05, output_dt=None)
    assert r2.n_samples == r2.summary["solver"]["steps"] + 1


def test_series_come_without_a_copy_read_only_and_pickle_as_bytes() -> None:
    import pickle

    r = cs.simulate(wall_model(), t_end=0.05, output_dt=1e-3)
    raw = r._raw["car_v"]
    view = memoryview(raw)
    assert view.readonly and view.nbytes == len(raw) == 51 * 8
    v = r.array("car_v")
    # the array reads the core's memory: no copy, and it cannot be written
    assert not v.flags.writeable and not v.flags.owndata
    with pytest.raises(ValueError, match="read-only"):
        v[0, 0] = 1.0
    back = pickle.loads(pickle.dumps(raw))
    assert isinstance(back, bytes) and np.array_equal(np.frombuffer(back, dtype="<f8"), v.ravel())
    again = pickle.loads(pickle.dumps(r))
    assert np.array_equal(again.array("elem_force"), r.array("elem_force"))
    assert again.summary == r.summary


def test_dataframe_columns(example_result: cs.Result) -> None:
    r = example_result
    cars = ["A1", "A2", "A3", "B1", "B2", "B3"]
    for df in (r.cars, r.interfaces, r.elements, r.energy):
        assert df.index.name == "time_s"
        assert np.array_equal(df.index.to_numpy(), r.time)

    assert r.cars.columns.names == ["car", "quantity"]
    assert list(r.cars.columns) == [(c, q) for c in cars for q in ("displacement_m", "speed_mps", "acceleration_mps2", "friction_N")]
    assert list(r.cars["A1"].columns) == list(res.CAR_QUANTITIES)

    ifaces = ["A1-A2", "A2-A3", "A3-B1", "B1-B2", "B2-B3"]
    assert r.interfaces.columns.names == ["interface", "quantity"]
    assert list(r.interfaces.columns) == [(i, q) for i in ifaces for q in ("force_N", "deflection_m")]

    assert r.elements.columns.names == ["element", "quantity"]
    names = r.elements.columns.get_level_values(0).unique().tolist()
    assert "A3-B1/hydraulic" in names and "A1-A2/rubber" in names and len(names) == 4 * 2 + 6
    for name in names:
        assert list(r.elements[name].columns) == ["deflection_m", "force_N", "work_J", "stored_J", "dissipated_J", "state"]
    states = set(r.elements.xs("state", axis=1, level="quantity").stack().unique())
    assert states <= set(cs._core.branch_names().values())
    assert {"loading", "stroking"} <= states
    el = r.elements["A3-B1/rubber_A3"]
    assert np.allclose(el["dissipated_J"], el["work_J"] - el["stored_J"])

    assert list(r.energy.columns) == ["kinetic_J", "couplers_J", "car_bodies_J", "friction_J", "stored_elastic_J", "interfaces_J", "balance_error"]
    assert list(r.events.columns) == ["time_s", "kind", "where"]
    assert (r.events["kind"] == "contact").any()

    s = r.summary
    for key in ("initial_energy_j", "final_kinetic_j", "absorbed_couplers_j", "friction_j", "balance_error", "elements", "interfaces", "cars"):
        assert key in s
    assert s["solver"]["method"] == "dopri5"
    assert s["events"] == r.event_list
    # tables are built once
    assert r.cars is r.cars


def test_example_energy_balance(example_result: cs.Result) -> None:
    s = example_result.summary
    e0 = 0.5 * 3 * 45_000 * (10 / 3.6) ** 2
    assert s["initial_energy_j"] == pytest.approx(e0)
    assert abs(s["balance_error"]) < 1e-4
    # everything but a little is absorbed by the end of the run
    assert s["final_kinetic_j"] < 0.01 * e0
    parts = s["final_kinetic_j"] + s["absorbed_couplers_j"] + s["absorbed_car_bodies_j"] + s["friction_j"]
    assert parts == pytest.approx(e0, rel=1e-4)
    # the energy table agrees with the summary
    e = example_result.energy.iloc[-1]
    assert e["couplers_J"] == pytest.approx(s["absorbed_couplers_j"])


@pytest.mark.parametrize("solver", ["dopri5", "rk4"])
def test_a_flat_stretch_of_a_rubber_curve_keeps_the_balance(solver: str) -> None:
    # the unloading curve holds 30 kN from 20 to 40 mm: its inverse jumps there, and the
    # rubber (in series with a spring) must take the deflection the spring leaves it
    d = [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]
    rubber = cs.RubberBuffer(d, [0.0, 100e3, 220e3, 380e3, 620e3, 1000e3], [0.0, 30e3, 30e3, 120e3, 200e3, 300e3], k_eq=2e8, k_solid=5e9, k_tension=5e8)
    m = cs.TrainModel(
        cars=[cs.Car("a", 40e3, velocity=2.0), cs.Car("b", 40e3)],
        interfaces=[cs.Interface("a-b", "a", "b", cs.Series(rubber, cs.LinearSpring(5e7)))],
    )
    r = cs.simulate(m, solver=solver, dt=1e-5, t_end=1.0)
    s = r.summary
    assert abs(s["balance_error"]) < 1e-5 and s["max_abs_balance_error"] < 1e-5, s["balance_error"]
    # it did unload along the flat stretch (at 30 kN), after loading to 95 mm
    x, f = r.array("elem_defl")[:, 0], r.array("elem_force")[:, 0]
    on_flat = (np.arange(len(x)) > np.argmax(x)) & (x > 0.021) & (x < 0.039)
    assert x.max() > 0.09 and np.isclose(f[on_flat], 30e3).sum() > 50


def test_rk4_and_dopri5_agree_on_the_example() -> None:
    m = cs.three_car_example()
    a = cs.simulate(m, t_end=0.5).summary
    b = cs.simulate(m, t_end=0.5, solver="rk4", dt=2e-5).summary
    assert b["solver"]["method"] == "rk4"
    assert a["absorbed_couplers_j"] == pytest.approx(b["absorbed_couplers_j"], rel=1e-3)


def test_accepts_dict_and_json() -> None:
    m = wall_model()
    a = cs.simulate(m, t_end=0.05)
    b = cs.simulate(m.to_dict(), t_end=0.05)
    c = cs.simulate(m.to_json(), t_end=0.05)
    assert np.array_equal(a.time, b.time) and np.array_equal(a.array("car_u"), c.array("car_u"))
    assert isinstance(repr(a), str) and "samples" in repr(a)
    assert isinstance(a.cars, pd.DataFrame)
