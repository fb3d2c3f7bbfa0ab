"""Issue 7: component models from rig records. Round trips (reference component -> synthetic
records with noise and offsets -> fitted component) against the truth, validation by
re-simulation, and the fitted items in a scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import couplersim as cs
from couplersim import fit as F
from couplersim.fit import synth
from couplersim.scenario import Library, ScenarioError, load

REPO = Path(__file__).resolve().parents[2]
RECORDS = REPO / "library" / "rig_records"


@pytest.fixture(scope="module")
def truth() -> Library:
    return Library(env=False)


@pytest.fixture(scope="module")
def rubber() -> F.Fit:
    return F.fit("rubber_buffer", F.read_records([RECORDS / "rubber_buffer"]))


@pytest.fixture(scope="module")
def hydraulic() -> F.Fit:
    return F.fit("hydraulic_buffer", F.read_records([RECORDS / "hydraulic_buffer"]))


@pytest.fixture(scope="module")
def tube(rubber: F.Fit) -> F.Fit:
    return F.fit("deformation_tube", F.read_records([RECORDS / "intermediate_coupler"]), series=[rubber.element])


@pytest.fixture(scope="module")
def body() -> F.Fit:
    return F.fit("car_body", F.read_records([RECORDS / "car_body"]))


def test_committed_records_match_the_generator(tmp_path: Path) -> None:
    # the records in library/rig_records are what scripts/make_rig_records.py writes
    # (the same header, and the same samples to the printed precision: a change of the engine
    # in the last bits may move a rounding)
    paths = synth.make_paper_records(tmp_path)
    assert len(paths) == len(synth.PAPER_TESTS)
    for p in paths:
        new, old = p.read_text().splitlines(), (RECORDS / p.parent.name / p.name).read_text().splitlines()
        h = next(i for i, line in enumerate(new) if not line.startswith("#"))
        assert new[: h + 1] == old[: h + 1], p.name
        a = np.array([[float(x) for x in line.split(",")] for line in new[h + 1 :]])
        b = np.array([[float(x) for x in line.split(",")] for line in old[h + 1 :]])
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-4, atol=0.011), p.name


def test_impact_is_found_whatever_the_noise(tmp_path: Path) -> None:
    # the 2.0 km/h hydraulic test has the weakest impact against its offset and noise; over
    # many noise seeds the impact is found within two samples and all 20 pre-impact samples
    # (less the 2 ms margin) give the offsets
    t = next(t for t in synth.PAPER_TESTS if t.component == "hydraulic_buffer")
    node = Library(env=False).node(t.component)
    for seed in range(20):
        rec = F.read_record(synth.synthesize(t, node, tmp_path / str(seed), seed=seed))
        c = F.condition(rec, 100.0)
        assert abs(c.report["impact_time_s"]) <= 2.0 / t.sample_rate_hz, seed
        assert c.report["pre_impact_samples"] >= 17, seed
        assert abs(c.report["force_offset_kN"] - t.sensors.force_offset / 1e3) < 1.5, seed


@pytest.mark.parametrize("cutoff", [-5.0, 500.0, 600.0, float("nan"), float("inf")])
def test_a_filter_that_cannot_act_is_an_error(cutoff: float) -> None:
    # a 1 kHz record cannot be low-passed at or above 500 Hz: an error, not a silent no-op
    rec = F.read_record(RECORDS / "hydraulic_buffer" / "hydraulic_buffer_2.0kmh.csv")
    with pytest.raises(ScenarioError, match="cutoff") as e:
        F.condition(rec, cutoff)
    assert ("Nyquist" in str(e.value)) == (cutoff >= 500.0)


def test_paper_tests_are_recorded() -> None:
    recs = F.read_records([RECORDS / "rubber_buffer", RECORDS / "hydraulic_buffer", RECORDS / "intermediate_coupler"])
    by = {}
    for r in recs:
        by.setdefault(r.meta["component"], []).append(r)
    assert sorted(round(r.impact_speed * 3.6, 1) for r in by["rubber_buffer"]) == [2.3, 3.2, 4.1, 5.0, 6.0, 7.0]
    assert {r.mass for r in by["rubber_buffer"]} == {20500.0}
    assert sorted(round(r.impact_speed * 3.6, 1) for r in by["hydraulic_buffer"]) == [2.0, 2.7, 3.4, 4.1, 4.8, 5.6]
    assert {r.mass for r in by["hydraulic_buffer"]} == {81100.0}
    (ic,) = by["intermediate_coupler"]
    assert ic.mass == 20500.0 and round(ic.impact_speed * 3.6, 1) == 14.7
    # the paper's facts, as the records show them
    r7 = max(by["rubber_buffer"], key=lambda r: r.impact_speed)
    assert abs(r7.force.max() - 4e3 - 1180e3) < 15e3  # ~1180 kN at 7.0 km/h (plus the 4 kN offset and noise)
    h2 = min(by["hydraulic_buffer"], key=lambda r: r.impact_speed)
    assert abs(h2.displacement.max() - 0.6e-3 - 0.051) < 0.5e-3  # 51 mm at 2.0 km/h
    assert abs(h2.force.max() - 280e3) < 12e3                      # 280 kN


def test_offsets_are_removed_and_reported(rubber: F.Fit) -> None:
    for c in rubber.report["conditioning"]:
        assert abs(c["force_offset_kN"] - 4.0) < 0.7          # the generator's 4 kN
        assert abs(c["displacement_offset_mm"] - 0.6) < 0.02  # and 0.6 mm
        assert c["cutoff_hz"] == 200.0 and "Butterworth" in c["filter"]


def test_rubber_round_trip(rubber: F.Fit, truth: Library) -> None:
    tr = truth.node("rubber_buffer")
    el = rubber.element
    lo = np.interp(el.deflection, tr.deflection, tr.loading)
    un = np.interp(el.deflection, tr.deflection, tr.unloading)
    peak = max(tr.loading)
    assert np.max(np.abs(np.array(el.loading) - lo)) < 0.01 * peak     # loading within 1 % of the peak force
    assert np.max(np.abs(np.array(el.unloading) - un)) < 0.01 * peak   # unloading within 1 %
    assert abs(el.k_eq - tr.k_eq) < 0.05 * tr.k_eq                     # K_eq within 5 %
    assert abs(el.deflection[-1] - tr.deflection[-1]) < 0.5e-3         # solid onset within 0.5 mm
    assert np.all(np.diff(el.loading) > 0) and np.all(np.diff(el.unloading) >= 0)


def _truth_map(tr: cs.HydraulicBuffer, s: float, v: float) -> float:
    # the reference map is linear in v and piecewise linear in s
    col = [np.interp(s, tr.stroke, row) for row in tr.force]
    return float(np.interp(v, tr.velocity, col))


def test_hydraulic_round_trip(hydraulic: F.Fit, truth: Library) -> None:
    tr = truth.node("hydraulic_buffer")
    el = hydraulic.element
    tested = np.array(hydraulic.tested)
    errs = []
    for j, v in enumerate(el.velocity):
        for i, s in enumerate(el.stroke):
            if tested[j, i]:
                t = _truth_map(tr, s, v)
                errs.append(abs(el.force[j][i] - t) / max(t, 100e3))
    assert len(errs) > 0.5 * tested.size
    assert max(errs) < 0.03  # tested part of the map within 3 % (of the force, or of 100 kN)
    rep = hydraulic.report
    assert abs(rep["breakaway_force_kN"] - 20.0) < 2.0
    assert abs(rep["return_damping_kN_s_per_m"] - 200.0) < 30.0
    assert abs(rep["max_stroke_tested_mm"] - 89.5) < 1.0
    assert rep["extended_nodes"] > 0 and "linear" in rep["extension"]
    assert el.extrapolation == "linear"


def test_tube_round_trip(tube: F.Fit, truth: Library) -> None:
    tr = truth.node("intermediate_tube")
    el = tube.element
    assert abs(el.trigger_force - tr.trigger_force) < 0.03 * tr.trigger_force   # 867 kN within 3 %
    assert max(abs(f - tr.plateau_force[0]) for f in el.plateau_force) < 0.01 * tr.plateau_force[0]
    assert abs(el.plateau_stroke[-1] - 0.180) < 2e-3                            # 180 mm
    assert abs(el.k - tr.k) < 0.15 * tr.k
    assert tube.report["overshoot_kN"] > 10


def test_car_body_round_trip(body: F.Fit, truth: Library) -> None:
    tr = truth.node("car_body_end")
    el = body.element
    k_true = tr.force[1] / tr.crush[1]
    assert abs(el.force[1] / el.crush[1] - k_true) < 0.05 * k_true
    assert abs(el.force[1] - tr.force[1]) < 0.01 * tr.force[1]          # yield 8000 kN within 1 %
    f_true = np.interp(el.crush, tr.crush, tr.force)
    assert np.max(np.abs(np.array(el.force) - f_true)) < 0.01 * max(tr.force)


@pytest.mark.parametrize("which", ["rubber", "hydraulic", "tube", "body"])
def test_validation_by_resimulation(which: str, request: pytest.FixtureRequest, tmp_path: Path) -> None:
    f: F.Fit = request.getfixturevalue(which)
    v = F.validate_fit(f, plots=tmp_path if which == "hydraulic" else None)
    w = v.worst()
    assert w["max_stroke"] < 0.01 and w["energy_to_max_stroke"] < 0.015 and w["absorbed"] < 0.015
    assert w["peak_force"] < 0.02
    assert w["rms_force_share"] < 0.02
    if which == "hydraulic":
        names = sorted(p.name for p in v.plots)
        assert "force_map.png" in names and len(names) == 7
        assert all(p.stat().st_size > 10_000 for p in v.plots)


def test_noisier_records_with_larger_offsets_still_fit(tmp_path: Path, truth: Library) -> None:
    sensors = synth.Sensors(force_offset=-15e3, force_noise=6e3, displacement_offset=-2.0e-3,
                            displacement_noise=0.15e-3, speed=False)
    tests = [synth.RigTest("rubber_buffer", 20.5e3, v / 3.6, 0.14, 4000.0, sensors=sensors) for v in (3.0, 5.0, 7.0)]
    node = truth.node("rubber_buffer")
    paths = [synth.synthesize(t, node, tmp_path, seed=100 + i) for i, t in enumerate(tests)]
    f = F.fit("rubber_buffer", F.read_records(paths), cutoff_hz=150)
    for c in f.report["conditioning"]:
        assert abs(c["force_offset_kN"] + 15.0) < 2.0 and abs(c["displacement_offset_mm"] + 2.0) < 0.05
        assert c["velocity"].startswith("impact speed less the impulse of the force")
    lo = np.interp(f.element.deflection, node.deflection, node.loading)
    assert np.max(np.abs(np.array(f.element.loading) - lo)) < 0.02 * 1180e3
    assert abs(f.element.k_eq - node.k_eq) < 0.15 * node.k_eq


def test_no_filter_is_explicit(tmp_path: Path) -> None:
    f = F.fit("rubber_buffer", F.read_records([RECORDS / "rubber_buffer"]), cutoff_hz=0)
    assert all(c["filter"] == "none" for c in f.report["conditioning"])


def test_fitted_items_drop_into_scenarios(rubber: F.Fit, hydraulic: F.Fit, tube: F.Fit, tmp_path: Path) -> None:
    lib = tmp_path / "mylib"
    F.write_component(rubber, lib / "rubber_fit.toml", validation=F.validate_fit(rubber))
    F.write_component(hydraulic, lib / "hydraulic_fit.toml")
    F.write_component(tube, lib / "tube_fit.toml")
    with pytest.raises(FileExistsError):
        F.write_component(tube, lib / "tube_fit.toml")
    (lib / "coupler_fit.toml").write_text('kind = "assembly"\nseries = ["rubber_fit", "tube_fit"]\n')
    item = Library([lib], env=False, reference=False).item("rubber_fit")
    assert item["provenance"]["reconstructed"] is False
    assert item["provenance"]["notes"]["fitted"] is True
    assert len(item["provenance"]["facts"]) == 6
    # a rig scenario with the fitted hydraulic buffer
    (tmp_path / "rig.toml").write_text(
        f'schema_version = 1\nlibrary = ["{lib}"]\n[collision]\nkind = "mass_to_rig"\nmass_t = 81.1\n'
        'speed_kmh = 2.0\nrig = "hydraulic_fit"\n[solver]\nduration_s = 0.5\n'
    )
    r = load(tmp_path / "rig.toml").simulate()
    assert abs(r.summary["interfaces"][0]["max_deflection_m"] - 0.051) < 1.5e-3
    # a train into a wall with the fitted intermediate couplers
    (tmp_path / "train.toml").write_text(
        f'schema_version = 1\nlibrary = ["{lib}"]\n[collision]\nkind = "train_to_wall"\nspeed_kmh = 10.0\n'
        '[[trains]]\nname = "A"\ncars = ["car_15kmh", "car_15kmh", "car_15kmh"]\n'
        'intermediate_coupler = "coupler_fit"\n[solver]\nduration_s = 0.6\n'
    )
    sc = load(tmp_path / "train.toml")
    names = {e.name for i in sc.model.interfaces for e in _leaves(i.assembly)}
    assert {"rubber_fit", "tube_fit"} <= names
    r = sc.simulate()
    assert abs(r.summary["balance_error"]) < 1e-4


def _leaves(node):  # type: ignore[no-untyped-def]
    if isinstance(node, (cs.Series, cs.Parallel)):
        for m in node.members:
            yield from _leaves(m)
    else:
        yield node


def test_records_of_another_kind_are_refused() -> None:
    rubber_records = F.read_records([RECORDS / "rubber_buffer"])
    with pytest.raises(ScenarioError, match="not of a deformation_tube"):
        F.fit("deformation_tube", rubber_records)
    with pytest.raises(ScenarioError, match="not of a hydraulic_buffer"):
        F.fit("hydraulic_buffer", rubber_records)
    # the intermediate coupler's records are of an assembly: a tube only behind known members
    assembly = F.read_records([RECORDS / "intermediate_coupler"])
    with pytest.raises(ScenarioError, match="assembly"):
        F.fit("deformation_tube", assembly)
