"""``couplersim.simulate_many``: input order, equality with single runs, per-run errors,
independence of the thread count."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import couplersim as cs
from couplersim.batch import BatchError, BatchRun

from conftest import interrupted_within, wall_model

T_END = 0.5
DATA = Path(__file__).parent / "data" / "cli"


def _models() -> list[cs.TrainModel]:
    return [cs.three_car_example(speed_kmh=v, car_mass_t=m) for v, m in ((5.0, 40.0), (10.0, 45.0), (15.0, 50.0), (8.0, 30.0))]


def _comparable(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary without the wall time (the only figure that differs between runs)."""
    s = dict(summary)
    s["solver"] = {k: v for k, v in s["solver"].items() if k != "wall_time_s"}
    return s


def _without_peaks(summary: dict[str, Any]) -> dict[str, Any]:
    s = _comparable(summary)
    s.pop("max_abs_balance_error")
    s["solver"].pop("rhs_evaluations")
    for group in ("elements", "interfaces", "cars"):
        s[group] = [{k: v for k, v in item.items() if not k.startswith("peak_")} for item in s[group]]
    # the largest deflections of interfaces and elements are peaks over the samples too
    for group in ("elements", "interfaces"):
        s[group] = [{k: v for k, v in item.items() if k != "max_deflection_m"} for item in s[group]]
    return s


def _assert_same_run(lean: dict[str, Any], full: dict[str, Any]) -> None:
    """A summary-only run (no output samples evaluated) against the same run with time
    series: everything equal but the peaks, which the samples can only raise."""
    assert _without_peaks(lean) == _without_peaks(full)
    assert lean["max_abs_balance_error"] <= full["max_abs_balance_error"]
    assert lean["solver"]["rhs_evaluations"] < full["solver"]["rhs_evaluations"]
    for group, key in (("elements", "peak_force_n"), ("interfaces", "peak_force_n"), ("interfaces", "max_deflection_m"), ("elements", "max_deflection_m"), ("cars", "peak_acceleration_mps2")):
        for a, b in zip(lean[group], full[group]):
            assert b[key] * (1 - 5e-3) <= a[key] <= b[key], (group, a["name"], a[key], b[key])


def _bad_model() -> cs.TrainModel:
    m = cs.three_car_example()
    m.cars[1].mass = -1.0
    return m


def test_results_in_input_order_equal_single_runs() -> None:
    models = _models()
    batch = cs.simulate_many(models, t_end=T_END)
    assert len(batch) == len(models)
    for i, (m, entry) in enumerate(zip(models, batch)):
        assert isinstance(entry, BatchRun), entry
        assert entry.index == i
        assert entry.result is None
        single = cs.simulate(m, t_end=T_END).summary
        _assert_same_run(entry.summary, single)
        assert entry.summary["initial_energy_j"] == pytest.approx(m.initial_energy_j)
    # the runs really differ, so the order is tested
    energies = [e.summary["initial_energy_j"] for e in batch]  # type: ignore[union-attr]
    assert len(set(energies)) == len(energies)


def test_a_bad_model_fails_alone() -> None:
    models: list[Any] = _models()
    models.insert(2, _bad_model())
    batch = cs.simulate_many(models, t_end=T_END)
    assert [type(e) for e in batch] == [BatchRun, BatchRun, BatchError, BatchRun, BatchRun]
    err = batch[2]
    assert isinstance(err, BatchError)
    assert err.index == 2
    assert err.error == "ModelError"
    assert "cars[1].mass" in err.message
    assert isinstance(err.exception, cs.ModelError)
    assert err.exception.path == "cars[1].mass"
    good = [e for e in batch if isinstance(e, BatchRun)]
    assert all(abs(e.balance_error) < 1e-4 for e in good)


def test_inputs_that_cannot_be_read_fail_alone() -> None:
    models: list[Any] = [wall_model(), 42, DATA / "no_such_file.toml", wall_model(v0=3.0)]
    batch = cs.simulate_many(models, t_end=0.2)
    assert isinstance(batch[0], BatchRun) and isinstance(batch[3], BatchRun)
    assert isinstance(batch[1], BatchError) and batch[1].error == "TypeError" and batch[1].index == 1
    assert isinstance(batch[2], BatchError) and batch[2].index == 2
    assert batch[3].summary["initial_energy_j"] > batch[0].summary["initial_energy_j"]  # type: ignore[union-attr]


def test_a_run_that_stops_early_gives_a_simulation_error() -> None:
    models = [wall_model(), wall_model(v0=3.0)]
    batch = cs.simulate_many(models, t_end=0.2, max_steps=3)
    for i, e in enumerate(batch):
        assert isinstance(e, BatchError)
        assert e.index == i
        assert e.error == "SimulationError"
        assert isinstance(e.exception, cs.SimulationError)
        assert e.exception.kind == "too_many_steps"


def test_thread_count_does_not_change_the_results() -> None:
    models = _models()
    one = cs.simulate_many(models, threads=1, t_end=T_END, solver="rk4", dt=2e-4)
    two = cs.simulate_many(models, threads=2, t_end=T_END, solver="rk4", dt=2e-4)
    assert all(isinstance(e, BatchRun) for e in one + two)
    assert [_comparable(a.summary) for a in one] == [_comparable(b.summary) for b in two]  # type: ignore[union-attr]
    assert one[0].summary["solver"]["method"] == "rk4"  # type: ignore[union-attr]


def test_full_results_and_scenarios() -> None:
    scenario = DATA / "two_cars_wall.toml"
    from couplersim.scenario import load

    sc = load(scenario)
    batch = cs.simulate_many([sc, scenario, str(scenario), sc.model], full=True, t_end=0.3)
    single = cs.simulate(sc.model, t_end=0.3)
    for e in batch:
        assert isinstance(e, BatchRun)
        assert isinstance(e.result, cs.Result)
        assert e.result.model == sc.model
        assert _comparable(e.summary) == _comparable(single.summary)
        assert e.result.n_samples == single.n_samples
        assert (e.result.energy.values == single.energy.values).all()


def test_empty_input_and_bad_arguments() -> None:
    assert cs.simulate_many([]) == []
    with pytest.raises(ValueError):
        cs.simulate_many([wall_model()], threads=0)
    with pytest.raises(cs.ModelError):
        cs.simulate_many([wall_model()], solver="euler")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        cs.simulate_many([wall_model()], progress=lambda t: True)


def test_ctrl_c_interrupts_a_batch() -> None:
    # takes ~20 s if not interrupted
    interrupted_within(3.0, lambda: cs.simulate_many([wall_model(), wall_model()], threads=2, solver="rk4", dt=1e-7, t_end=3.0))
    # the extension still works, and a batch returns as soon as its runs are done
    assert isinstance(cs.simulate_many([wall_model()], t_end=0.01)[0], BatchRun)


def test_models_are_written_while_the_runs_go_on(monkeypatch: pytest.MonkeyPatch) -> None:
    # with one worker at most three runs are on their way (one running, two waiting), so the
    # fifth model's JSON is written only after the first run has ended and made its entry
    from couplersim import batch

    order: list[str] = []
    resolve, entry = batch._resolve, batch._entry
    monkeypatch.setattr(batch, "_resolve", lambda m: (order.append("model"), resolve(m))[1])
    monkeypatch.setattr(batch, "_entry", lambda *a: (order.append("entry"), entry(*a))[1])
    models = [wall_model(v0=1.0 + 0.1 * i) for i in range(6)]
    runs = cs.simulate_many(iter(models), threads=1, t_end=0.05)
    assert [r.index for r in runs] == list(range(6)) and all(isinstance(r, BatchRun) for r in runs)
    assert order.count("model") == 6 and order.count("entry") == 6
    fifth_model = [k for k, what in enumerate(order) if what == "model"][4]
    assert order.index("entry") < fifth_model, order
    # the same figures as runs one by one
    for r, m in zip(runs, models):
        assert _comparable(r.summary) == _comparable(cs.simulate_many([m], t_end=0.05)[0].summary)
