"""Plots (couplersim.plots): every figure of a run is drawn, from a results folder and from an
in-memory Result through one code path, and is not blank (pixel content, not file size)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import couplersim as cs
from couplersim import cli, plots
from couplersim import results as R

from _report_helpers import assert_not_blank, figure_pixels, png_pixels

REPO = Path(__file__).resolve().parents[2]
#: one shipped scenario of each form (rig rubber, rig hydraulic, rig intermediate coupler, the
#: two paper train cases shortened), and the examples
SHIPPED = [
    ("scenarios/rig/rubber_buffer_7.0kmh.toml", None),
    ("scenarios/rig/hydraulic_buffer_2.0kmh.toml", None),
    ("scenarios/rig/intermediate_coupler_14.7kmh.toml", None),
    ("scenarios/paper/verification_15kmh.toml", 0.3),
    ("scenarios/paper/heavy_collision_25kmh.toml", 0.3),
    ("scenarios/examples/rig_tube_exceeds_30kmh.toml", None),
]


@pytest.fixture(scope="module")
def three_car() -> cs.Result:
    return cs.simulate(cs.three_car_example(), t_end=1.5)


@pytest.fixture(scope="module")
def folder(three_car: cs.Result, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return R.write_results(three_car, None, tmp_path_factory.mktemp("plots") / "three_car")


def test_result_plot_accessor_returns_figures_that_are_not_blank(three_car: cs.Result) -> None:
    p = three_car.plot
    figs = {
        "force_stroke": p.force_stroke("A3-B1"),
        "force_stroke_grid": p.force_stroke_grid(),
        "speeds": p.speeds(),
        "energy": p.energy(),
        "interface_forces": p.interface_forces(),
        "force_heatmap": p.force_heatmap(),
        "accelerations": p.accelerations(),
    }
    for name, fig in figs.items():
        assert isinstance(fig, Figure), name
        assert_not_blank(figure_pixels(fig), name)
    with pytest.raises(KeyError, match="no interface 'nope'"):
        p.force_stroke("nope")


def test_labels_units_and_names(three_car: cs.Result) -> None:
    fig = three_car.plot.speeds()
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time, s" and "km/h" in ax.get_ylabel()
    assert [t.get_text() for t in ax.get_legend().get_texts()] == three_car.car_names
    fs = three_car.plot.force_stroke("A3-B1")
    labels = [t.get_text() for t in fs.axes[0].get_legend().get_texts()]
    assert labels[0] == "A3-B1 (interface)"
    # the characteristics of the interface's elements are overlaid, named as in the model
    leaves = [e["name"] for e in three_car.plot.data.element_models("A3-B1")]
    assert any(l.startswith(leaves[1]) for l in labels[1:])
    assert "mm" in fs.axes[0].get_xlabel() and "kN" in fs.axes[0].get_ylabel()


def test_folder_and_result_feed_the_same_tables(three_car: cs.Result, folder: Path) -> None:
    a = plots.RunData.from_result(three_car)
    b = plots.RunData.from_folder(folder)
    for name in ("cars", "interfaces", "elements", "energy"):
        x, y = getattr(a, name), getattr(b, name)
        assert list(x.columns) == list(y.columns)
        num = x.select_dtypes("number").columns
        np.testing.assert_allclose(x[num].to_numpy(float), y[num].to_numpy(float), rtol=1e-12, atol=0)
    assert a.summary["assessment"] == b.summary["assessment"]
    assert b.model == three_car.model.to_dict()
    # the same figure from both sources: identical pixels
    assert np.array_equal(figure_pixels(plots.energy(a)), figure_pixels(plots.energy(b)))


def test_energy_layers_add_up_to_the_balance(folder: Path) -> None:
    d = plots.RunData.from_folder(folder)
    by_kind = d.work_by_kind()
    np.testing.assert_allclose(by_kind.sum(axis=1).to_numpy(), d.energy["couplers_kJ"].to_numpy(), rtol=1e-9, atol=1e-6)
    total = d.energy["kinetic_kJ"] + by_kind.sum(axis=1).to_numpy() + d.energy["car_bodies_kJ"] + d.energy["friction_kJ"]
    e0 = d.summary["energy_kJ"]["initial"]
    assert np.max(np.abs(total.to_numpy() - e0)) < 1e-4 * e0


def test_tube_characteristic_is_trigger_then_plateau() -> None:
    el = {"name": "t", "model": {"kind": "deformation_tube", "k": 4e8, "trigger_force": 867e3, "plateau_stroke": [0.0, 0.18, 0.4], "plateau_force": [824e3, 824e3, 1648e3]}}
    (c,) = plots.characteristic(el)
    np.testing.assert_allclose(c.x_mm[:2], [0.0, 867e3 / 4e8 * 1e3])
    np.testing.assert_allclose(c.f_kN, [0.0, 867.0, 824.0, 824.0, 1648.0])
    np.testing.assert_allclose(c.x_mm[-1], 400.0 + 1648e3 / 4e8 * 1e3)
    rubber = {"name": "r", "model": {"kind": "rubber_buffer", "deflection": [0, 0.05], "loading": [0, 1e6], "unloading": [0, 4e5]}}
    assert [c.label for c in plots.characteristic(rubber)] == ["r: loading", "r: unloading"]
    assert plots.characteristic({"name": "d", "model": {"kind": "linear_damper", "c": 1.0}}) == []


@pytest.mark.parametrize("scenario,duration", SHIPPED, ids=[Path(s).stem for s, _ in SHIPPED])
def test_shipped_scenarios_give_plots_that_are_not_blank(scenario: str, duration: float | None, tmp_path: Path) -> None:
    # the report's figures from the results folder (the full report is tested in test_report.py)
    out = tmp_path / "r"
    argv = ["run", str(REPO / scenario), "--out", str(out), "--quiet", "--no-report"]
    if duration is not None:
        argv += ["--duration", str(duration)]
    assert cli.main(argv) == 0
    assert not (out / "plots").exists() and not (out / "report.html").exists()
    data = plots.RunData.from_folder(out)
    figs = plots.report_figures(data)
    names = {f.name for f in figs}
    assert {"speeds", "energy", "force_stroke_all", "interface_force_heatmap", "accelerations"} <= names
    assert all(f"force_stroke_{n}" in names for n in data.interface_names)
    for f in figs:
        assert_not_blank(figure_pixels(f.figure), f"{Path(scenario).stem}: {f.name}")
