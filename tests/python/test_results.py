"""The results folder writer and the summary builder (couplersim.results), on models built in
Python."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
import pytest

import couplersim as cs
from couplersim import results as R
from couplersim import units as u

#: 3 moving cars of 45 t at 10 km/h: ½ m v², kJ
E0_EXAMPLE_KJ = 3 * 0.5 * 45_000.0 * (10.0 / 3.6) ** 2 / 1e3


def scenario(**kw: Any) -> SimpleNamespace:
    base: dict[str, Any] = {"name": "demo", "title": "a demo", "file": None, "warnings": []}
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.fixture(scope="module")
def short_result() -> cs.Result:
    return cs.simulate(cs.three_car_example(), t_end=0.5)


def crushing_model(force_kN: float = 220.0) -> cs.TrainModel:
    """One 30 t car at 5 km/h (28.9 kJ) into the wall through a car-body end that collapses
    at 200..``force_kN`` kN over 200 mm."""
    body = cs.CarBody(crush=[0.0, 0.001, 0.2], force=[0.0, 200 * u.kN, force_kN * u.kN], name="A1.car_body_end")
    return cs.TrainModel(
        cars=[cs.Car("A1", 30 * u.tonne, velocity=5 * u.kmh, train="A")],
        interfaces=[cs.Interface("A1-wall", "A1", cs.WALL, cs.Series(cs.Gap(0.0, 1e9, name="contact"), body))],
        name="crush",
    )


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


# --------------------------------------------------------------------------- summary


def test_summary_energy_in_kJ(short_result: cs.Result) -> None:
    s = R.build_summary(short_result, scenario())
    core = short_result.summary
    e = s["energy_kJ"]
    assert e["initial"] == pytest.approx(E0_EXAMPLE_KJ, rel=1e-12)  # 520.833 kJ by hand
    assert e["final_kinetic"] == pytest.approx(core["final_kinetic_j"] / 1e3)
    assert e["absorbed_couplers"] == pytest.approx(core["absorbed_couplers_j"] / 1e3)
    assert e["absorbed_car_bodies"] == pytest.approx(core["absorbed_car_bodies_j"] / 1e3)
    assert e["friction"] == pytest.approx(core["friction_j"] / 1e3) and e["friction"] > 0
    assert e["stored_elastic_final"] == pytest.approx(core["stored_elastic_final_j"] / 1e3)
    assert e["balance_error_percent"] == pytest.approx(100 * core["balance_error"])
    assert abs(e["balance_error_percent"]) < 0.01
    by_kind = s["energy_by_element_kind_kJ"]
    assert sum(by_kind.values()) == pytest.approx(e["absorbed_couplers"] + e["absorbed_car_bodies"], rel=1e-9)
    assert by_kind["car_body"] == pytest.approx(e["absorbed_car_bodies"], rel=1e-9)


def test_summary_structure(short_result: cs.Result) -> None:
    s = R.build_summary(short_result, scenario(file=Path("x/demo.toml")))
    assert s["schema_version"] == R.RESULTS_SCHEMA_VERSION == 1
    assert s["scenario"] == {"name": "demo", "file": str(Path("x/demo.toml")), "title": "a demo"}
    assert s["duration_s"] == pytest.approx(0.5)
    assert s["solver"]["method"] == "dopri5"
    assert s["solver"]["rtol"] == 1e-6 and s["solver"]["atol"] == 1e-9 and "dt_s" not in s["solver"]
    assert s["solver"]["rejected_steps"] == short_result.summary["solver"]["rejected"]
    assert [i["name"] for i in s["interfaces"]] == short_result.interface_names
    coll = next(i for i in s["interfaces"] if i["name"] == "A3-B1")
    assert coll["cars"] == ["A3", "B1"]
    assert [el["name"] for el in coll["elements"]] == ["contact", "rubber_A3", "hydraulic", "rubber_B1", "end_A3", "end_B1"]
    core_peak = max(i["peak_force_n"] for i in short_result.summary["interfaces"]) / 1e3
    assert max(i["peak_force_kN"] for i in s["interfaces"]) == pytest.approx(core_peak)
    hyd = next(el for el in coll["elements"] if el["name"] == "hydraulic")
    assert hyd["kind"] == "hydraulic_buffer" and hyd["capacity_mm"] == pytest.approx(300.0)
    assert 0 < hyd["max_deflection_mm"] < 301.0  # the solid end stop overshoots a little
    cars = {c["name"]: c for c in s["cars"]}
    assert list(cars) == ["A1", "A2", "A3", "B1", "B2", "B3"]
    assert cars["B1"]["train"] == "B"
    a1 = short_result.summary["cars"][0]
    assert cars["A1"]["peak_acceleration_g"] == pytest.approx(a1["peak_acceleration_mps2"] / 9.81)
    assert cars["A1"]["final_speed_kmh"] == pytest.approx(a1["final_speed_mps"] * 3.6)
    # the example's car ends are not named "<car>.<item>": no body crush attributed
    assert all(c["max_body_crush_mm"] == 0.0 for c in cars.values())
    assert s["events"][0] == {"time_s": pytest.approx(short_result.event_list[0]["time_s"]), "kind": "contact", "where": "A3-B1/contact"}
    json.dumps(s, allow_nan=False)  # strict JSON


def test_summary_without_scenario_uses_the_model_name(short_result: cs.Result) -> None:
    s = R.build_summary(short_result, None)
    assert s["scenario"] == {"name": "three_car_example", "file": None, "title": ""}
    assert s["warnings"] == []


def test_rk4_summary_has_dt() -> None:
    r = cs.simulate(cs.three_car_example(), solver="rk4", dt=1e-4, t_end=0.05)
    sv = R.build_summary(r)["solver"]
    assert sv["method"] == "rk4" and sv["dt_s"] == pytest.approx(1e-4) and "rtol" not in sv


def test_body_crush_and_limit_warnings() -> None:
    r = cs.simulate(crushing_model(), t_end=0.5)
    s = R.build_summary(r, scenario(warnings=["car mass 200 t is outside 5–150 t"]))
    el = s["interfaces"][0]["elements"][1]
    assert el["name"] == "A1.car_body_end"
    assert s["cars"][0]["max_body_crush_mm"] == pytest.approx(el["max_deflection_mm"])
    # 28.9 kJ at 200..220 kN: 130..145 mm of crush
    assert 130 < el["max_deflection_mm"] < 145
    assert el["capacity_mm"] is None and el["limit_exceeded"] is False
    assert s["warnings"] == ["car mass 200 t is outside 5–150 t"]  # the scenario's warnings


def test_limit_exceeded_becomes_a_warning() -> None:
    # at 25 km/h a deformation tube of the example runs through its 200 mm stroke
    r = cs.simulate(cs.three_car_example(speed_kmh=25.0), t_end=1.0)
    s = R.build_summary(r)
    exceeded = [(i["name"], el) for i in s["interfaces"] for el in i["elements"] if el["limit_exceeded"]]
    assert exceeded
    for iface, el in exceeded:
        assert el["capacity_mm"] is not None and el["max_deflection_mm"] >= el["capacity_mm"]
        msg = next(w for w in s["warnings"] if w.startswith(f"element '{iface}/{el['name']}'"))
        assert "exceeded its capacity" in msg and f"capacity {el['capacity_mm']:.1f} mm" in msg


def damper_against(k: float) -> cs.TrainModel:
    """80 t at 1.5 m/s into the wall through a hydraulic buffer (50 kN + 200 kN·s/m) in series
    with a spring of stiffness ``k``: against 2e9 N/m it relaxes in c/k = 0.1 ms."""
    f = [[50e3, 50e3], [250e3, 250e3], [450e3, 450e3]]
    hyd = cs.HydraulicBuffer(stroke=[0.0, 0.5], velocity=[0.0, 1.0, 2.0], force=f, return_damping=1e5,
                             extrapolation="linear", name="hyd")
    return cs.TrainModel(
        cars=[cs.Car("m", 80 * u.tonne, velocity=1.5)],
        interfaces=[cs.Interface("m-wall", "m", cs.WALL, cs.Series(hyd, cs.LinearSpring(k, name="spring")))],
        name="damper",
    )


def test_a_balance_error_where_steps_were_held_by_stability_becomes_a_warning() -> None:
    # known issue 1: balance 3.2e-4 at rtol 1e-3, above the 1e-4 target
    s = R.build_summary(cs.simulate(damper_against(2e9), rtol=1e-3, atol=1e-6, t_end=1.0))
    sv = s["solver"]
    assert sv["stiff_from_s"] < 0.05 and sv["stiff_steps"] > sv["steps"] / 3 and sv["stiff_at"] == "interface 'm-wall'"
    assert 1e-4 < abs(s["energy_kJ"]["balance_error_percent"] / 100) < 1e-3
    (w,) = s["warnings"]
    assert "above the 0.01 % target" in w and f"from {sv['stiff_from_s']:.4g} s on" in w
    assert "the force swung most at interface 'm-wall'" in w
    # stiff at rtol 1e-6 too, but the balance holds (1.6e-8): no warning
    tight = R.build_summary(cs.simulate(damper_against(2e9), rtol=1e-6, atol=1e-9, t_end=1.0))
    assert tight["solver"]["stiff_from_s"] is not None and tight["warnings"] == []
    soft = R.build_summary(cs.simulate(damper_against(1e7), rtol=1e-3, atol=1e-6, t_end=1.0))
    assert (soft["solver"]["stiff_steps"], soft["solver"]["stiff_from_s"], soft["warnings"]) == (0, None, [])


def test_json_safe_floats() -> None:
    assert R._float(float("nan")) is None and R._float(float("inf")) is None and R._float(None) is None
    assert R._float(1.5) == 1.5


# --------------------------------------------------------------------------- tables


def test_tables_long_form(short_result: cs.Result) -> None:
    r = short_result
    t = R.tables(r)
    n = r.n_samples
    assert list(t["cars"].columns) == ["time_s", "car", "train", "displacement_mm", "speed_kmh", "acceleration_mps2", "friction_kN"]
    assert list(t["interfaces"].columns) == ["time_s", "interface", "force_kN", "stroke_mm"]
    assert list(t["elements"].columns) == ["time_s", "interface", "element", "kind", "deflection_mm", "force_kN", "work_kJ", "stored_kJ", "dissipated_kJ", "state"]
    assert list(t["energy"].columns) == ["time_s", "kinetic_kJ", "couplers_kJ", "car_bodies_kJ", "friction_kJ", "stored_elastic_kJ", "balance_error"]
    assert len(t["cars"]) == n * len(r.car_names)
    assert len(t["interfaces"]) == n * len(r.interface_names)
    assert len(t["elements"]) == n * len(r.element_names)
    assert len(t["energy"]) == n

    b2 = t["cars"][t["cars"]["car"] == "B2"]
    assert (b2["train"] == "B").all()
    np.testing.assert_allclose(b2["time_s"], r.time)
    np.testing.assert_allclose(b2["speed_kmh"], r.cars["B2"]["speed_mps"] * 3.6, rtol=1e-12)
    np.testing.assert_allclose(b2["displacement_mm"], r.cars["B2"]["displacement_m"] * 1e3, rtol=1e-12)
    np.testing.assert_allclose(b2["friction_kN"], r.cars["B2"]["friction_N"] / 1e3, rtol=1e-12)

    hyd = t["elements"][(t["elements"]["interface"] == "A3-B1") & (t["elements"]["element"] == "hydraulic")]
    assert (hyd["kind"] == "hydraulic_buffer").all()
    src = r.elements["A3-B1/hydraulic"]
    np.testing.assert_allclose(hyd["force_kN"], src["force_N"] / 1e3, rtol=1e-12)
    np.testing.assert_allclose(hyd["deflection_mm"], src["deflection_m"] * 1e3, rtol=1e-12)
    np.testing.assert_allclose(hyd["dissipated_kJ"], src["dissipated_J"] / 1e3, rtol=1e-12, atol=1e-15)
    assert list(hyd["state"]) == list(src["state"])

    f = t["interfaces"][t["interfaces"]["interface"] == "A1-A2"]
    np.testing.assert_allclose(f["stroke_mm"], r.interfaces["A1-A2"]["deflection_m"] * 1e3, rtol=1e-12)

    en = t["energy"]
    np.testing.assert_allclose(en["kinetic_kJ"], r.energy["kinetic_J"] / 1e3, rtol=1e-12)
    assert en["kinetic_kJ"].iloc[0] == pytest.approx(E0_EXAMPLE_KJ)
    assert np.abs(en["balance_error"]).max() < 1e-4


# --------------------------------------------------------------------------- the folder


def test_write_results_complete_folder(tmp_path: Path, short_result: cs.Result) -> None:
    src = tmp_path / "in.toml"
    src.write_text("name = 'changed since'\n")  # scenario.toml holds the text that was read, not the file now
    out = R.write_results(short_result, scenario(file=src, source="name = 'demo'\n"), tmp_path / "a" / "b")
    assert out == tmp_path / "a" / "b"
    names = sorted(p.name for p in out.iterdir())
    expected = [f"{t}.{x}" for t in R.TABLES for x in ("csv", "parquet")] + ["summary.json", "events.csv", "scenario.toml", "model.json"]
    assert set(names) - set(expected) <= {"scenario_explicit.toml"} and set(expected) <= set(names)
    assert (out / "scenario.toml").read_text() == "name = 'demo'\n"
    assert cs.TrainModel.from_json((out / "model.json").read_text()) == short_result.model
    s = json.loads((out / "summary.json").read_text())
    assert s == json.loads(json.dumps(R.build_summary(short_result, scenario(file=src)))) | {"wall_time_s": s["wall_time_s"]}
    ev = pd.read_csv(out / "events.csv")
    assert list(ev.columns) == ["time_s", "kind", "where"] and len(ev) == len(short_result.event_list)
    assert leftovers(tmp_path / "a") == []


def test_csv_is_readable_and_matches_parquet(tmp_path: Path, short_result: cs.Result) -> None:
    out = R.write_results(short_result, None, tmp_path / "r")
    header = (out / "elements.csv").read_text().splitlines()[0]
    assert header == "time_s,interface,element,kind,deflection_mm,force_kN,work_kJ,stored_kJ,dissipated_kJ,state"
    for stem in R.TABLES:
        c = pd.read_csv(out / f"{stem}.csv")
        p = pd.read_parquet(out / f"{stem}.parquet")
        assert list(c.columns) == list(p.columns)
        for col in p.columns:
            if pd.api.types.is_numeric_dtype(p[col]):
                np.testing.assert_allclose(c[col].to_numpy(float), p[col].to_numpy(float), rtol=1e-8, atol=1e-12)
            else:
                assert list(c[col].astype(str)) == list(p[col].astype(str))
    # Parquet keeps full precision
    p = pd.read_parquet(out / "cars.parquet")
    np.testing.assert_array_equal(p[p["car"] == "A1"]["speed_kmh"].to_numpy(), short_result.array("car_v")[:, 0] / u.kmh)


def test_existing_folder_untouched_without_force(tmp_path: Path, short_result: cs.Result) -> None:
    out = R.write_results(short_result, None, tmp_path / "r")
    (out / "old.txt").write_text("old")
    with pytest.raises(R.ResultsExistError) as ei:
        R.write_results(short_result, None, out)
    assert isinstance(ei.value, FileExistsError) and "--force" in str(ei.value)
    assert "old.txt" in os.listdir(out) and leftovers(tmp_path) == []
    R.write_results(short_result, None, out, force=True)  # a results folder: replaced
    assert not (out / "old.txt").exists() and (out / "summary.json").exists()
    assert leftovers(tmp_path) == []


def test_force_replaces_only_a_results_folder_or_an_empty_one(tmp_path: Path, short_result: cs.Result) -> None:
    """--force replaced any folder (repro/f2: run --out mydir --force deleted mydir/notes.txt)."""
    mine = tmp_path / "mydir"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    with pytest.raises(FileExistsError) as ei:
        R.write_results(short_result, None, mine, force=True)
    assert not isinstance(ei.value, R.ResultsExistError)
    assert f"'{mine}' is not a results folder (it holds no summary.json)" in str(ei.value) and "left untouched" in str(ei.value)
    assert os.listdir(mine) == ["notes.txt"] and (mine / "notes.txt").read_text() == "precious"
    # a comparison folder is not a results folder either, nor a results folder a comparison one
    (mine / "comparison.json").write_text("{}")
    with pytest.raises(FileExistsError, match="holds no summary.json"):
        R.write_results(short_result, None, mine, force=True)
    res = R.write_results(short_result, None, tmp_path / "res")
    with pytest.raises(FileExistsError, match="holds no comparison.json"):
        R.check_target(res, True, "comparison")
    # what a command reads is never replaced, nor a folder holding it
    with pytest.raises(FileExistsError, match="is the input"):
        R.check_target(res, True, "results", inputs=[res])
    with pytest.raises(FileExistsError, match="holds the input"):
        R.check_target(tmp_path, True, "results", inputs=[res / "." / ".." / "res"])
    assert leftovers(tmp_path) == []
    empty = tmp_path / "empty"
    empty.mkdir()
    assert R.write_results(short_result, None, empty, force=True) == empty and (empty / "summary.json").is_file()


def test_a_file_in_the_way_is_an_error(tmp_path: Path, short_result: cs.Result) -> None:
    f = tmp_path / "r"
    f.write_text("x")
    with pytest.raises(FileExistsError):
        R.write_results(short_result, None, f, force=True)
    assert f.read_text() == "x"


def test_failure_while_writing_leaves_nothing(tmp_path: Path, short_result: cs.Result, monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*a: Any, **k: Any) -> None:
        raise KeyboardInterrupt  # even an interrupt cleans up

    monkeypatch.setattr(R, "_write_table", boom)
    with pytest.raises(KeyboardInterrupt):
        R.write_results(short_result, None, tmp_path / "new" / "deeper" / "r")
    assert list(tmp_path.iterdir()) == []

    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "summary.json").write_text("{}")
    with pytest.raises(KeyboardInterrupt):
        R.write_results(short_result, None, keep, force=True)
    assert sorted(os.listdir(keep)) == ["summary.json"] and (keep / "summary.json").read_text() == "{}"
    assert leftovers(tmp_path) == []


def test_failed_swap_puts_the_old_folder_back(tmp_path: Path, short_result: cs.Result, monkeypatch: pytest.MonkeyPatch) -> None:
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "summary.json").write_text("{}")
    real_rename = os.rename
    calls: list[tuple[str, str]] = []

    def rename(a: Any, b: Any) -> None:
        calls.append((str(a), str(b)))
        if len(calls) == 2:  # the new folder into place
            raise OSError("disk went away")
        real_rename(a, b)

    monkeypatch.setattr(R.os, "rename", rename)
    with pytest.raises(OSError, match="disk went away"):
        R.write_results(short_result, None, keep, force=True)
    assert sorted(os.listdir(keep)) == ["summary.json"] and (keep / "summary.json").read_text() == "{}"
    assert leftovers(tmp_path) == []


def test_temp_path_is_a_hidden_sibling(tmp_path: Path) -> None:
    p = R.temp_path(tmp_path / "res")
    assert p.parent == tmp_path and p.name == f".res.tmp-{os.getpid()}"


def test_write_csv_matches_pandas(tmp_path: Path) -> None:
    df = pd.DataFrame(
        {
            "time_s": [0.0, 0.1 + 0.2, 1e-12, float("nan")],
            "name": ["a", "b,c", 'q"r', "line\nbreak"],
            "n": [1, 2, 3, 4],
            "flag": [True, False, True, False],
            "x": [1.0 / 3.0, -2.5e300, 123456789.123, 0.0],
        }
    )
    R.write_csv(df, tmp_path / "t.csv", chunk=3)
    assert (tmp_path / "t.csv").read_text() == df.to_csv(index=False, float_format="%.9g", lineterminator="\n")
    back = pd.read_csv(tmp_path / "t.csv")
    assert list(back["name"]) == list(df["name"])
    np.testing.assert_allclose(back["x"], df["x"], rtol=1e-8)


def test_explicit_scenario_holds_the_options_used(tmp_path: Path) -> None:
    scen_mod = pytest.importorskip("couplersim.scenario")
    if not hasattr(scen_mod, "loads"):
        pytest.skip("couplersim.scenario has no loads()")
    r = cs.simulate(cs.three_car_example(), solver="rk4", dt=2e-4, t_end=0.1, output_dt=2e-3)
    out = R.write_results(r, scenario(name="demo_rk4"), tmp_path / "r")
    sc = scen_mod.loads((out / "scenario_explicit.toml").read_text())
    assert sc.name == "demo_rk4"
    assert (sc.model.cars, sc.model.interfaces, sc.model.friction) == (r.model.cars, r.model.interfaces, r.model.friction)
    r2 = cs.simulate(sc.model, **sc.options)
    assert r2.options == r.options
    np.testing.assert_array_equal(r2.array("car_v"), r.array("car_v"))


def test_stale_temp_folders_of_killed_writers_are_removed(tmp_path: Path, short_result: cs.Result) -> None:
    dead = tmp_path / ".r.tmp-999999999"  # beyond any pid: its writer is gone
    dead.mkdir()
    (dead / "cars.csv").write_text("half")
    mine = tmp_path / f".r.tmp-{os.getppid()}"  # a live process's: left alone
    mine.mkdir()
    other = tmp_path / ".other.tmp-999999999"  # another folder's: left alone
    other.mkdir()
    R.write_results(short_result, None, tmp_path / "r")
    assert not dead.exists() and mine.exists() and other.exists()
    assert (tmp_path / "r" / "summary.json").exists()
