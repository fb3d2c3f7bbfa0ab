"""``couplersim run / validate / schema / paper-table`` on real scenario files.

The scenario files are in tests/python/data/cli/ (explicit form of docs/scenario-format.md).
They are read by ``couplersim.scenario``; while that module is not installed, a small stand-in
for the explicit form (below, tests only) takes its place.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import tomllib
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

import couplersim as cs
from couplersim import cli
from couplersim import results as R
from couplersim.progress import ProgressBar

DATA = Path(__file__).parent / "data" / "cli"
GOOD = DATA / "two_cars_wall.toml"
BLOWUP = DATA / "blowup.toml"
BAD_MASS = DATA / "bad_mass.toml"
BAD_SYNTAX = DATA / "bad_syntax.toml"
TOO_MANY_STEPS = DATA / "too_many_steps.toml"
#: a consist-form scenario on the test library (tests/python/data/library)
CONSIST = Path(__file__).parent / "data" / "scenarios" / "train_to_train.toml"

#: ½ m v² of the two cars of two_cars_wall.toml (30 t + 40 t at 5 km/h), kJ
E0_TWO_CARS_KJ = 0.5 * (30_000.0 + 40_000.0) * (5.0 / 3.6) ** 2 / 1e3

TABLE_FILES = [f"{t}.{ext}" for t in R.TABLES for ext in ("csv", "parquet")]


# --------------------------------------------------------------------------- stand-in loader


def _standin_module() -> types.ModuleType:
    """A minimal reader of the explicit scenario form (SI keys only), shaped like the API of
    couplersim.scenario, for use until the real one exists."""
    mod = types.ModuleType("couplersim.scenario")

    class ScenarioError(ValueError):
        def __init__(self, file: Any, key: str | None, msg: str, value: Any = None, expected: str | None = None) -> None:
            super().__init__(f"{file}: {key or ''}: {msg}")
            self.file, self.key, self.line, self.value, self.expected = file, key, None, value, expected

    params = {"k_N_per_m": "k", "gap_m": "gap", "crush_m": "crush", "force_N": "force"}
    kinds = {"linear_spring": cs.LinearSpring, "gap": cs.Gap, "car_body": cs.CarBody}

    def node(d: dict[str, Any]) -> Any:
        if "series" in d:
            return cs.Series(*[node(m) for m in d["series"]])
        if "parallel" in d:
            return cs.Parallel(*[node(m) for m in d["parallel"]])
        kw = {params[k]: v for k, v in d.items() if k in params}
        return kinds[d["kind"]](**kw, name=d["name"])

    def load(path: Any) -> Any:
        path = Path(path)
        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as e:
            raise ScenarioError(path, None, f"not valid TOML: {e}") from None
        cars = [
            cs.Car(c["name"], c["mass_kg"], velocity=c.get("speed_mps", 0.0), braked=c.get("braked", False), train=c.get("train", ""))
            for c in doc.get("cars", [])
        ]
        ifaces = [cs.Interface(i["name"], i["rear"], i["front"], node(i["assembly"])) for i in doc.get("interfaces", [])]
        model = cs.TrainModel(cars=cars, interfaces=ifaces, name=doc.get("name", ""), gravity=doc.get("gravity_mps2", 9.81))
        sv = doc.get("solver", {})
        opts: dict[str, Any] = {"solver": sv.get("method", "dopri5"), "t_end": sv.get("duration_s", 1.0)}
        if "dt_ms" in sv:
            opts["dt"] = sv["dt_ms"] * 1e-3
        for k in ("rtol", "atol"):
            if k in sv:
                opts[k] = sv[k]
        if "output_dt_ms" in sv:
            opts["output_dt"] = sv["output_dt_ms"] * 1e-3
        trains: dict[str, list[str]] = {}
        for c in cars:
            trains.setdefault(c.train, []).append(c.name)
        return types.SimpleNamespace(
            model=model,
            options=opts,
            name=doc.get("name", path.stem),
            title=doc.get("title", ""),
            file=path,
            warnings=[],
            collision={},
            trains=[{"name": t, "cars": n, "braked": False} for t, n in trains.items()],
            description="",
        )

    def schema() -> dict[str, Any]:
        return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "couplersim scenario", "type": "object"}

    mod.ScenarioError = ScenarioError  # type: ignore[attr-defined]
    mod.load = load  # type: ignore[attr-defined]
    mod.schema = schema  # type: ignore[attr-defined]
    return mod


def _real_scenario_available() -> bool:
    try:
        from couplersim import scenario
    except ImportError:
        return False
    return all(hasattr(scenario, k) for k in ("load", "schema", "ScenarioError"))


REAL_SCENARIO = _real_scenario_available()


@pytest.fixture(autouse=True)
def scenario_module(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    if not REAL_SCENARIO:
        mod = _standin_module()
        monkeypatch.setitem(sys.modules, "couplersim.scenario", mod)
        monkeypatch.setattr(cs, "scenario", mod, raising=False)
    yield


# --------------------------------------------------------------------------- helpers


def leftovers(parent: Path) -> list[str]:
    """Temporary folders of the writer left in ``parent``."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(".") and (".tmp-" in p.name or ".old-" in p.name))


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def good_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One run of two_cars_wall.toml (module-wide; tests must not modify it)."""
    if not REAL_SCENARIO:
        mp = pytest.MonkeyPatch()
        mod = _standin_module()
        mp.setitem(sys.modules, "couplersim.scenario", mod)
        mp.setattr(cs, "scenario", mod, raising=False)
    try:
        out = tmp_path_factory.mktemp("good") / "res"
        assert cli.main(["run", str(GOOD), "--out", str(out), "--quiet"]) == 0
    finally:
        if not REAL_SCENARIO:
            mp.undo()
    return out


# --------------------------------------------------------------------------- run


def test_run_writes_all_files(good_run: Path) -> None:
    names = sorted(p.name for p in good_run.iterdir())
    for f in TABLE_FILES + ["summary.json", "events.csv", "scenario.toml", "model.json"]:
        assert f in names, f
    if REAL_SCENARIO:
        assert "scenario_explicit.toml" in names
    assert (good_run / "scenario.toml").read_bytes() == GOOD.read_bytes()
    assert leftovers(good_run.parent) == []
    # model.json is the resolved model and runs on its own
    model = cs.TrainModel.from_json((good_run / "model.json").read_text())
    assert [c.name for c in model.cars] == ["A1", "A2"]


def test_summary_has_every_key_with_sane_values(good_run: Path) -> None:
    s = json.loads((good_run / "summary.json").read_text())
    for k in ("schema_version", "scenario", "duration_s", "wall_time_s", "solver", "energy_kJ",
              "energy_by_element_kind_kJ", "interfaces", "cars", "events", "warnings"):
        assert k in s, k
    assert s["schema_version"] == 1
    assert s["scenario"]["name"] == "two_cars_wall"
    assert s["scenario"]["title"] == "Two cars at 5 km/h into a rigid wall"
    assert Path(s["scenario"]["file"]).name == "two_cars_wall.toml"
    assert s["duration_s"] == pytest.approx(0.4)
    assert s["wall_time_s"] > 0
    sv = s["solver"]
    for k in ("method", "steps", "rejected_steps", "rhs_evaluations", "events_located", "free_turns"):
        assert k in sv, k
    assert sv["method"] == "dopri5" and sv["rtol"] == pytest.approx(1e-8) and sv["atol"] == pytest.approx(1e-11)
    assert sv["steps"] > 0 and sv["rhs_evaluations"] >= 6 * sv["steps"]

    e = s["energy_kJ"]
    for k in ("initial", "final_kinetic", "absorbed_couplers", "absorbed_car_bodies", "friction",
              "stored_elastic_final", "balance_error_percent"):
        assert k in e, k
    assert e["initial"] == pytest.approx(E0_TWO_CARS_KJ, rel=1e-12)  # 67.515 kJ by hand
    assert abs(e["balance_error_percent"]) < 0.01
    assert e["friction"] == pytest.approx(0.0, abs=1e-9)  # no braked car
    total = e["final_kinetic"] + e["absorbed_couplers"] + e["absorbed_car_bodies"] + e["friction"]
    assert total == pytest.approx(e["initial"], rel=1e-4)
    assert e["absorbed_car_bodies"] > 0.5 * e["initial"]  # the crush zone takes most of it
    kinds = s["energy_by_element_kind_kJ"]
    assert set(kinds) == {"linear_spring", "gap", "car_body"}
    assert kinds["car_body"] == pytest.approx(e["absorbed_car_bodies"], rel=1e-9)

    ifaces = {i["name"]: i for i in s["interfaces"]}
    assert set(ifaces) == {"A2-A1", "A1-wall"}
    wall = ifaces["A1-wall"]
    assert wall["cars"] == ["A1", "wall"] and ifaces["A2-A1"]["cars"] == ["A2", "A1"]
    # the crush plateau is 300..500 kN, so the peak force lies there
    assert 300 < wall["peak_force_kN"] < 500
    assert wall["max_stroke_mm"] > 0
    els = {el["name"]: el for el in wall["elements"]}
    assert set(els) == {"contact", "buffer", "A1.car_body_end"}
    body = els["A1.car_body_end"]
    assert body["kind"] == "car_body" and body["capacity_mm"] is None  # a car body has no stroke limit
    assert 0 < body["max_deflection_mm"] < 200 and body["limit_exceeded"] is False
    for el in wall["elements"]:
        for k in ("name", "kind", "max_deflection_mm", "capacity_mm", "energy_kJ", "limit_exceeded"):
            assert k in el, k

    cars = {c["name"]: c for c in s["cars"]}
    assert set(cars) == {"A1", "A2"}
    for c in cars.values():
        for k in ("name", "train", "peak_acceleration_g", "final_speed_kmh", "max_body_crush_mm"):
            assert k in c, k
        assert c["train"] == "A"
        assert c["peak_acceleration_g"] > 0
        assert abs(c["final_speed_kmh"]) < 5.0
    assert cars["A1"]["max_body_crush_mm"] == pytest.approx(body["max_deflection_mm"])
    assert cars["A2"]["max_body_crush_mm"] == 0.0
    assert any(ev["kind"] == "contact" and ev["where"].startswith("A1-wall") for ev in s["events"])
    for ev in s["events"]:
        assert set(ev) == {"time_s", "kind", "where"}
    assert isinstance(s["warnings"], list)


def test_csv_and_parquet_hold_the_same_numbers(good_run: Path) -> None:
    summary = json.loads((good_run / "summary.json").read_text())
    for stem in R.TABLES:
        c = pd.read_csv(good_run / f"{stem}.csv")
        p = pd.read_parquet(good_run / f"{stem}.parquet")
        assert list(c.columns) == list(p.columns), stem
        assert len(c) == len(p) > 0, stem
        for col in c.columns:
            if not pd.api.types.is_numeric_dtype(p[col]):
                assert list(c[col].astype(str)) == list(p[col].astype(str)), (stem, col)
            else:
                pd.testing.assert_series_equal(c[col].astype(float), p[col].astype(float), rtol=1e-8, atol=1e-12, check_names=False)
    energy = pd.read_parquet(good_run / "energy.parquet")
    assert energy["kinetic_kJ"].iloc[0] == pytest.approx(E0_TWO_CARS_KJ)
    assert energy["time_s"].iloc[-1] == pytest.approx(summary["duration_s"])
    cars = pd.read_parquet(good_run / "cars.parquet")
    assert list(cars.columns) == ["time_s", "car", "train", "displacement_mm", "speed_kmh", "acceleration_mps2", "friction_kN"]
    a1 = cars[cars["car"] == "A1"]
    assert a1["speed_kmh"].iloc[0] == pytest.approx(5.0)
    assert a1["speed_kmh"].iloc[-1] == pytest.approx(summary["cars"][0]["final_speed_kmh"])
    elements = pd.read_parquet(good_run / "elements.parquet")
    body = elements[elements["element"] == "A1.car_body_end"]
    assert set(body["interface"]) == {"A1-wall"} and set(body["kind"]) == {"car_body"}
    # the summary's peak is tracked between the samples too
    peak = summary["cars"][0]["max_body_crush_mm"]
    assert peak * (1 - 1e-3) <= body["deflection_mm"].max() <= peak * (1 + 1e-12)


def test_default_folder_and_message(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["run", str(GOOD), "--duration", "0.05"], capsys)
    assert code == 0, err
    target = Path("results") / "two_cars_wall"
    assert (target / "summary.json").is_file()
    assert f"results written to {target}" in out
    assert "initial kinetic energy" in out
    assert leftovers(tmp_path / "results") == []
    # stderr is not a terminal here: no redrawn bar, one final progress line
    lines = [ln for ln in err.splitlines() if ln.startswith("simulating")]
    assert len(lines) == 1 and "100.0 %" in lines[0] and "\r" not in err


def test_existing_folder_kept_without_force_replaced_with_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "res"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    code, _, err = run(["run", str(GOOD), "--out", str(out), "--duration", "0.05", "--quiet"], capsys)
    assert code == 2
    assert "exists" in err and "--force" in err and str(out) in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert (out / "notes.txt").read_text() == "keep me"

    # --force replaces a results folder only, not a folder of the user's (repro/f2)
    code, stdout, err = run(["run", str(GOOD), "--out", str(out), "--duration", "0.05", "--quiet", "--force"], capsys)
    assert code == 2
    assert f"'{out}' is not a results folder (it holds no summary.json)" in err and "left untouched" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"] and (out / "notes.txt").read_text() == "keep me"

    res = tmp_path / "res2"
    assert run(["run", str(GOOD), "--out", str(res), "--duration", "0.05", "--quiet"], capsys)[0] == 0
    (res / "cars.csv").write_text("stale")
    code, stdout, err = run(["run", str(GOOD), "--out", str(res), "--duration", "0.05", "--quiet", "--force"], capsys)
    assert code == 0, err
    assert (res / "cars.csv").read_text() != "stale"
    assert (res / "summary.json").is_file()
    assert stdout.strip() == f"results written to {res}"
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize(("scenario", "reason"), [(BLOWUP, "non-finite"), (TOO_MANY_STEPS, "max_steps")])
def test_failed_run_exits_1_and_leaves_nothing(
    scenario: Path, reason: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    if scenario == TOO_MANY_STEPS and not REAL_SCENARIO:
        pytest.skip("the stand-in loader does not read max_steps")
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["run", str(scenario)], capsys)
    assert code == 1
    assert "run failed" in err and reason in err
    assert "results written" not in out
    assert list(tmp_path.iterdir()) == []  # not even results/

    # with --force an existing folder survives a failed run untouched
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "summary.json").write_text("{}")
    code, _, _ = run(["run", str(scenario), "--out", str(keep), "--force", "--quiet"], capsys)
    assert code == 1
    assert sorted(p.name for p in keep.iterdir()) == ["summary.json"]
    assert (keep / "summary.json").read_text() == "{}"
    assert leftovers(tmp_path) == []


def test_cancelled_run_exits_1_and_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(ProgressBar, "__call__", lambda self, t: False)  # cancel at the first report
    out = tmp_path / "res"
    code, _, err = run(["run", str(GOOD), "--out", str(out)], capsys)
    assert code == 1 and "cancel" in err.lower()
    assert list(tmp_path.iterdir()) == []


def test_write_failure_exits_1_and_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    calls: list[str] = []
    real = R._write_table

    def flaky(df: pd.DataFrame, folder: Path, stem: str) -> None:
        calls.append(stem)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        real(df, folder, stem)

    monkeypatch.setattr(R, "_write_table", flaky)
    out = tmp_path / "deep" / "res"
    code, _, err = run(["run", str(GOOD), "--out", str(out), "--duration", "0.05", "--quiet"], capsys)
    assert code == 1 and "No space left" in err
    assert list(tmp_path.iterdir()) == []  # the parent folders it made are gone too


def test_solver_and_duration_override(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rk4"
    code, _, err = run(["run", str(GOOD), "--out", str(out), "--solver", "rk4", "--duration", "0.1", "--quiet"], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["method"] == "rk4" and s["solver"]["dt_s"] > 0
    assert "rtol" not in s["solver"]
    assert s["duration_s"] == pytest.approx(0.1)
    assert pd.read_parquet(out / "energy.parquet")["time_s"].iloc[-1] == pytest.approx(0.1)
    assert s["energy_kJ"]["initial"] == pytest.approx(E0_TWO_CARS_KJ)


def test_run_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for f in (BAD_MASS, BAD_SYNTAX, tmp_path / "missing.toml"):
        out = tmp_path / "res"
        code, _, err = run(["run", str(f), "--out", str(out)], capsys)
        assert code == 2, (f, err)
        assert f.name in err
        assert not out.exists()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(SystemExit) as ei:
        cli.main(["run", str(GOOD), "--duration", "-1"])
    assert ei.value.code == 2
    with pytest.raises(SystemExit) as ei:
        cli.main(["run", str(GOOD), "--solver", "euler"])
    assert ei.value.code == 2


@pytest.mark.skipif(not REAL_SCENARIO, reason="needs couplersim.scenario")
@pytest.mark.parametrize("name", ["{victim}", "../escaped"])
def test_a_scenario_name_that_is_a_path_is_refused(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """The name names the default results folder (results/<name>): an absolute or climbing
    name wrote outside results/ (and with --force replaced that folder)."""
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "thesis.txt").write_text("precious")
    work = tmp_path / "work"
    work.mkdir()
    name = name.format(victim=victim)
    scen = tmp_path / "s.toml"
    scen.write_text(GOOD.read_text().replace('name = "two_cars_wall"', f"name = {json.dumps(name)}"))
    monkeypatch.chdir(work)
    code, _, err = run(["run", str(scen), "--force", "--quiet", "--no-report", "--duration", "0.05"], capsys)
    assert code == 2
    assert f"{scen}, line 4: name = {name!r}" in err and "plain folder name" in err
    assert (victim / "thesis.txt").read_text() == "precious" and sorted(os.listdir(victim)) == ["thesis.txt"]
    assert sorted(os.listdir(tmp_path)) == ["s.toml", "victim", "work"] and list(work.iterdir()) == []


@pytest.mark.skipif(not REAL_SCENARIO, reason="needs couplersim.scenario")
def test_contradictory_solver_options_fail_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """h_min above the default h_max passed validate, then the run failed at t = 0.054 s with
    'the step size fell ... below the minimum' (repro/f8)."""
    scen = tmp_path / "s.toml"
    text = GOOD.read_text().replace("[solver]\n", "[solver]\nh_min_s = 1.0\n")
    assert text != GOOD.read_text()
    scen.write_text(text)
    line = text.splitlines().index("h_min_s = 1.0") + 1
    for argv in (["validate", str(scen)], ["run", str(scen), "--out", str(tmp_path / "out"), "--quiet"]):
        code, out, err = run(argv, capsys)
        assert code == 2 and "ok:" not in out
        assert f"{scen}, line {line}: solver.h_min_s = 1.0: the smallest step is above the largest" in err
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


@pytest.mark.skipif(not (REAL_SCENARIO and CONSIST.exists()), reason="needs couplersim.scenario and the test library")
def test_folder_keeps_the_scenario_that_was_simulated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """scenario.toml was copied from the file after the run: a file edited during the run
    (repro/f3: 25 km/h simulated, 15 km/h in scenario.toml and the report)."""
    lib = json.dumps(str(CONSIST.parent.parent / "library"))
    text = CONSIST.read_text().replace('library = ["../library"]', f"library = [{lib}]").replace("\n", "\r\n")
    scen = tmp_path / "c.toml"
    scen.write_bytes(text.encode())
    real = cs.simulate

    def edit_during_the_run(*a: Any, **k: Any) -> Any:
        scen.write_bytes(scen.read_bytes().replace(b"speed_kmh = 15.0", b"speed_kmh = 25.0"))
        return real(*a, **k)

    monkeypatch.setattr(cs, "simulate", edit_during_the_run)
    out = tmp_path / "out"
    code, _, err = run(["run", str(scen), "--out", str(out), "--duration", "0.05", "--quiet"], capsys)
    assert code == 0, err
    assert b"speed_kmh = 25.0" in scen.read_bytes()
    assert (out / "scenario.toml").read_bytes() == text.encode()  # byte for byte, CRLF kept
    assert "speed_kmh = 15.0" in (out / "report.html").read_text()
    s = json.loads((out / "summary.json").read_text())
    cars = {c["name"]: c for c in s["cars"]}
    assert cars["A3"]["final_speed_kmh"] == pytest.approx(15.0, abs=0.5)  # the run was at 15 km/h, as recorded


@pytest.mark.skipif(not (REAL_SCENARIO and CONSIST.exists()), reason="needs couplersim.scenario and the test library")
def test_consist_scenario_and_its_explicit_rerun(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "consist"
    code, _, err = run(["run", str(CONSIST), "--out", str(out), "--duration", "0.2", "--quiet"], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    from couplersim.scenario import load

    sc = load(CONSIST)
    e0 = sum(0.5 * c.mass * c.velocity**2 for c in sc.model.cars) / 1e3
    assert s["energy_kJ"]["initial"] == pytest.approx(e0, rel=1e-12)
    assert abs(s["energy_kJ"]["balance_error_percent"]) < 0.01
    assert s["energy_kJ"]["friction"] > 0  # train B is braked
    assert {c["train"] for c in s["cars"]} == {"A", "B"}
    # body crush: the largest deflection of the car's "<car>.<item>" car-body elements
    for car in s["cars"]:
        bodies = [
            el["max_deflection_mm"]
            for i in s["interfaces"]
            for el in i["elements"]
            if el["kind"] == "car_body" and el["name"].startswith(car["name"] + ".")
        ]
        assert car["max_body_crush_mm"] == pytest.approx(max(bodies, default=0.0))
    assert s["cars"][0]["max_body_crush_mm"] > 0
    assert (out / "scenario.toml").read_bytes() == CONSIST.read_bytes()

    # the explicit scenario in the folder is self-contained and repeats the run exactly
    explicit = out / "scenario_explicit.toml"
    rerun = tmp_path / "rerun"
    code, _, err = run(["run", str(explicit), "--out", str(rerun), "--quiet"], capsys)
    assert code == 0, err
    s2 = json.loads((rerun / "summary.json").read_text())
    assert s2["energy_kJ"] == s["energy_kJ"]
    assert s2["duration_s"] == s["duration_s"] and s2["solver"]["steps"] == s["solver"]["steps"]
    assert pd.read_parquet(rerun / "elements.parquet").equals(pd.read_parquet(out / "elements.parquet"))


# --------------------------------------------------------------------------- validate, schema


def test_validate_good(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["validate", str(GOOD)], capsys)
    assert code == 0, err
    assert "two_cars_wall" in out
    assert "train A: 2 cars" in out
    assert "cars: 2 (70 t in all)" in out
    assert "interfaces: 2 (4 elements)" in out and "A1-wall" in out
    assert "solver: dopri5" in out and "duration 0.4 s" in out
    assert "warnings" in out
    assert f"{E0_TWO_CARS_KJ:.2f} kJ" in out


def test_validate_bad_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for f in (BAD_MASS, BAD_SYNTAX, tmp_path / "missing.toml"):
        code, out, err = run(["validate", str(f)], capsys)
        assert code == 2, f
        assert f.name in err
        assert "ok:" not in out


def test_validate_changes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert run(["validate", str(GOOD)], capsys)[0] == 0
    assert list(tmp_path.iterdir()) == []


def test_schema_prints_valid_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["schema"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert isinstance(doc, dict) and doc
    target = tmp_path / "scenario.schema.json"
    code, out, err = run(["schema", "--out", str(target)], capsys)
    assert code == 0 and out == ""
    assert json.loads(target.read_text()) == doc
    assert leftovers(tmp_path) == []
    code, _, err = run(["schema", "--out", str(tmp_path / "nope" / "s.json")], capsys)
    assert code == 2 and "does not exist" in err


# --------------------------------------------------------------------------- help, paper-table


@pytest.mark.parametrize("command", ["run", "validate", "schema", "example", "paper-table"])
def test_help_on_every_subcommand(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ei:
        cli.main([command, "--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    assert f"couplersim {command}" in out
    assert "examples:" in out and "Exit codes" in out


def test_top_level_help_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    for command in ("run", "validate", "schema", "example", "paper-table"):
        assert command in out


def test_paper_table_missing_module(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "couplersim.paper", None)  # as if the module were absent
    code, _, err = run(["paper-table"], capsys)
    assert code == 1 and "couplersim.paper" in err


def test_paper_table_calls_main(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    seen: list[Any] = []
    fake = types.ModuleType("couplersim.paper")

    def fake_main(out: str | None = None) -> int:
        seen.append(out)
        return 0

    fake.main = fake_main  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "couplersim.paper", fake)
    monkeypatch.setattr(cs, "paper", fake, raising=False)
    assert run(["paper-table", "--out", str(tmp_path / "t.md")], capsys)[0] == 0
    assert run(["paper-table"], capsys)[0] == 0
    assert seen == [str(tmp_path / "t.md"), None]


def test_console_script(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("couplersim")
    if not exe.exists():
        pytest.skip("the couplersim console script is not installed in this environment")
    for command in ("run", "validate", "schema", "paper-table"):
        p = subprocess.run([str(exe), command, "--help"], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0 and "examples:" in p.stdout, command
    if not REAL_SCENARIO:
        return  # the stand-in loader lives in this process only
    out = tmp_path / "res"
    p = subprocess.run([str(exe), "run", str(GOOD), "--out", str(out), "--duration", "0.05"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert (out / "summary.json").is_file() and f"results written to {out}" in p.stdout
    p = subprocess.run([str(exe), "run", str(GOOD), "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    p = subprocess.run([str(exe), "run", str(BLOWUP), "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1 and not (tmp_path / "x").exists()
    p = subprocess.run([str(exe), "validate", str(BAD_MASS)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "bad_mass.toml" in p.stderr
    p = subprocess.run([str(exe), "schema"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and isinstance(json.loads(p.stdout), dict)


# --------------------------------------------------------------------------- progress bar


def test_progress_bar_on_a_terminal_redraws_one_line() -> None:
    buf = io.StringIO()
    bar = ProgressBar(2.0, stream=buf, tty=True, interval=0.0)
    assert bar(0.5) is None  # type: ignore[func-returns-value]  # never cancels
    bar(1.0)
    bar.finish(2.0)
    text = buf.getvalue()
    assert text.count("\r") == 3 and text.endswith("\n") and text.count("\n") == 1
    assert " 25.0 %" in text and " 50.0 %" in text and "100.0 %" in text
    assert "2.000 / 2.000 s" in text and "elapsed" in text


def test_progress_bar_elsewhere_prints_one_final_line_and_quiet_nothing() -> None:
    buf = io.StringIO()
    bar = ProgressBar(2.0, stream=buf, tty=False, interval=0.0)
    bar(0.5)
    bar(1.5)
    assert buf.getvalue() == ""
    bar.finish(2.0)
    assert buf.getvalue().count("\n") == 1 and "100.0 %" in buf.getvalue()
    quiet = io.StringIO()
    bar = ProgressBar(2.0, stream=quiet, enabled=False, tty=True, interval=0.0)
    bar(1.0)
    bar.finish(2.0)
    bar.close("failed")
    assert quiet.getvalue() == ""


def test_progress_bar_clamps_and_handles_zero_duration() -> None:
    bar = ProgressBar(0.0, stream=io.StringIO(), tty=False)
    assert "100.0 %" in bar.line(0.0)
    bar = ProgressBar(1.0, stream=io.StringIO(), tty=False)
    assert "100.0 %" in bar.line(1.0000001) and "  0.0 %" in bar.line(-1.0)
    assert not math.isnan(bar.elapsed())


def test_terminated_run_leaves_nothing(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("couplersim")
    if not (exe.exists() and REAL_SCENARIO):
        pytest.skip("needs the couplersim console script and couplersim.scenario")
    import signal
    import time

    out = tmp_path / "res"
    p = subprocess.Popen(
        [str(exe), "run", str(GOOD), "--out", str(out), "--solver", "rk4", "--duration", "500"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    time.sleep(1.5)
    assert p.poll() is None, p.communicate()
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1, err
    assert "interrupted" in err
    assert list(tmp_path.iterdir()) == []
