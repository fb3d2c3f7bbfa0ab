"""Errors carry data: the path of bad input, close matches, why and when a run stopped."""

from __future__ import annotations

import json
import threading
import time

import pytest

import couplersim as cs

from conftest import interrupted_within, wall_model


def test_exception_hierarchy() -> None:
    for e in (cs.ModelError, cs.SimulationError, cs.Cancelled):
        assert issubclass(e, cs.CouplerSimError)
    assert issubclass(cs.CouplerSimError, Exception)
    from couplersim import errors

    assert errors.ModelError is cs.ModelError


def test_negative_mass_names_the_path() -> None:
    m = wall_model(mass=-5.0)
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(m)
    e = ei.value
    assert e.path == "cars[0].mass"
    assert "cars[0].mass" in str(e)
    assert "-5" in e.reason
    with pytest.raises(cs.ModelError, match=r"cars\[0\]\.mass"):
        m.validate()


def test_unknown_car_did_you_mean() -> None:
    m = cs.TrainModel(
        cars=[cs.Car("car1", 1000.0, velocity=1.0), cs.Car("car2", 1000.0)],
        interfaces=[cs.Interface("c", "car1", "carr2", cs.LinearSpring(1e6))],
    )
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(m)
    assert ei.value.path == "interfaces[0].front"
    assert "did you mean 'car2'" in str(ei.value)


def test_bad_element_data_names_the_element() -> None:
    m = wall_model(assembly=cs.Series(cs.Gap(0, 1e9), cs.LinearSpring(-1.0, name="spring")))
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(m)
    assert "[spring].k" in ei.value.path


def test_json_decode_error_names_path_line_and_column() -> None:
    d = wall_model().to_dict()
    d["cars"][0]["mass"] = "heavy"
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(d)
    assert ei.value.path == "cars[0].mass"
    assert "line 1 column" in ei.value.reason
    d = wall_model().to_dict()
    d["cars"][0]["colour"] = "red"
    with pytest.raises(cs.ModelError, match="colour"):
        cs.validate(d)
    with pytest.raises(cs.ModelError, match="line 1 column"):
        cs.simulate("{not json")


def test_bad_options_are_model_errors() -> None:
    with pytest.raises(cs.ModelError) as ei:
        cs.simulate(wall_model(), t_end=-1.0)
    assert ei.value.path == "solver.t_end"
    with pytest.raises(cs.ModelError, match="solver.method"):
        cs.simulate(wall_model(), solver="euler")  # type: ignore[arg-type]


def test_step_budget_raises_simulation_error() -> None:
    with pytest.raises(cs.SimulationError) as ei:
        cs.simulate(wall_model(), t_end=1.0, max_steps=10)
    e = ei.value
    assert e.kind == "too_many_steps"
    assert 0.0 < e.time_s < 1.0
    assert e.location is None
    assert "max_steps" in str(e)


def test_callback_false_cancels() -> None:
    seen: list[float] = []

    def progress(t: float) -> bool:
        seen.append(t)
        return t < 0.01

    with pytest.raises(cs.Cancelled) as ei:
        cs.simulate(wall_model(), solver="rk4", dt=1e-5, t_end=1.0, progress=progress)
    assert ei.value.time_s >= 0.01 and ei.value.time_s < 0.1
    assert seen and seen[-1] == ei.value.time_s


def test_callback_none_or_true_continues() -> None:
    calls = []
    r = cs.simulate(wall_model(), solver="rk4", dt=1e-5, t_end=0.05, progress=lambda t: calls.append(t))
    assert calls and calls[-1] == pytest.approx(0.05)
    assert r.time[-1] == pytest.approx(0.05)


def test_callback_exception_propagates() -> None:
    def progress(t: float) -> bool:
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        cs.simulate(wall_model(), solver="rk4", dt=1e-5, t_end=0.1, progress=progress)


def test_gil_is_released_during_a_run() -> None:
    m = wall_model()
    done: dict[str, object] = {}

    def work() -> None:
        t0 = time.perf_counter()
        done["result"] = cs.simulate(m, solver="rk4", dt=1e-7, t_end=0.3)
        done["seconds"] = time.perf_counter() - t0

    worker = threading.Thread(target=work)
    counter = 0
    largest_gap = 0.0
    worker.start()
    last = time.perf_counter()
    while worker.is_alive():
        counter += 1
        now = time.perf_counter()
        largest_gap = max(largest_gap, now - last)
        last = now
    worker.join()
    assert "result" in done
    seconds = float(done["seconds"])  # type: ignore[arg-type]
    assert seconds > 0.2, "the run is too short to tell"
    assert counter > 1000
    # with the GIL held the main thread would stall for the whole run
    assert largest_gap < 0.5 * seconds, (largest_gap, seconds)


def test_result_json_texts_are_valid() -> None:
    raw = cs._core.simulate_json(wall_model().to_json(), json.dumps(cs.solver_options(t_end=0.01)), None)
    for key in ("summary_json", "stats_json", "events_json"):
        json.loads(raw[key])
    assert len(raw["time"]) % 8 == 0


def test_core_panic_becomes_an_exception() -> None:
    # an empty stroke list currently panics in the core (index out of bounds) instead of giving
    # a ModelError; either way Python must get a CouplerSimError and survive
    hyd = cs.HydraulicBuffer(stroke=[], velocity=[0, 1], force=[[], []], return_damping=1e4)
    m = wall_model(assembly=cs.Series(cs.LinearSpring(1e7), hyd))
    with pytest.raises(cs.CouplerSimError) as ei:
        cs.simulate(m)
    assert "internal error" in str(ei.value) or isinstance(ei.value, cs.ModelError)
    with pytest.raises(cs.CouplerSimError):
        cs.validate(m)
    # the interpreter and the extension still work
    assert cs.simulate(wall_model(), t_end=0.01).n_samples == 11


def test_ctrl_c_interrupts_a_run() -> None:
    # takes ~10 s if not interrupted
    interrupted_within(3.0, lambda: cs.simulate(wall_model(), solver="rk4", dt=1e-7, t_end=3.0))
