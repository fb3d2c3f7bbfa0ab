"""Fitting a deformation tube through a known rubber buffer in series: the rubber's deflection
taken off the record must be the engine's (review finding: max/min inverted in
fitting._series_deflection)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from couplersim import fit as F
from couplersim.fit import synth
from couplersim.fit.fitting import _series_deflection
from couplersim.fit.rig import rig_model
from couplersim.model import DeformationTube, Series
from couplersim.scenario import Library, ScenarioError
from couplersim.simulation import simulate

V = 14.7 / 3.6


@pytest.fixture(scope="module")
def rubber():  # type: ignore[no-untyped-def]
    return Library(env=False).node("rubber_buffer")


def _tube() -> DeformationTube:
    return DeformationTube(400e6, 1000e3, [0.0, 0.4], [600e3, 600e3], name="t2")


@pytest.mark.parametrize("tube", ["reference", "1000/600 kN"])
def test_series_deflection_is_the_engines(rubber, tube: str) -> None:  # type: ignore[no-untyped-def]
    # before: up to 3.96 mm off on compression and 49 mm on the rebound (the neutral line
    # taken where the engine is on the unloading curve, the rubber held at its largest deflection)
    t = Library(env=False).node("intermediate_tube") if tube == "reference" else _tube()
    m = rig_model(Series(rubber, t), 20.5e3, V)
    r = simulate(m, t_end=0.25, output_dt=1e-4, rtol=1e-8, atol=1e-11)
    key = next(k for k in {c[0] for c in r.elements.columns} if k.endswith("/" + rubber.name))
    f = np.asarray(r.interfaces[m.interfaces[0].name]["force_N"])
    x_true = np.asarray(r.elements[key]["deflection_m"])
    x_fit, _ = _series_deflection([rubber], f)
    assert float(np.max(np.abs(x_fit - x_true))) < 0.2e-3


def test_tube_through_rubber_recovers_the_plastic_stroke(rubber, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    # before: 236.7 mm fitted against a true 240.0 mm, RMS force error 13.9 % of the peak
    tube = _tube()
    comp = Series(rubber, tube)
    p = synth.synthesize(synth.RigTest("assembly_t2", 20.5e3, V, 0.25, 10000.0), comp, tmp_path, 1)
    r = simulate(rig_model(comp, 20.5e3, V), t_end=0.25, output_dt=1e-5, rtol=1e-8, atol=1e-11)
    xt = np.asarray(r.elements[("mass-wall/t2", "deflection_m")])
    ft = np.asarray(r.elements[("mass-wall/t2", "force_N")])
    plastic_true = float(np.max(xt - ft / tube.k))
    f = F.fit("deformation_tube", F.read_records([p]), series=[rubber])
    assert abs(f.element.plateau_stroke[-1] - plastic_true) < 1.0e-3
    assert F.validate_fit(f).worst()["rms_force_share"] < 0.05


def test_a_design_length_inside_the_tested_stroke_is_refused(rubber) -> None:  # type: ignore[no-untyped-def]
    recs = F.read_records([Path(__file__).resolve().parents[2] / "library" / "rig_records" / "intermediate_coupler"])
    with pytest.raises(ScenarioError, match="shorter than the plastic stroke of the records") as e:
        F.fit("deformation_tube", recs, series=[rubber], length=0.1)
    # (it named '<scenario text>: length', neither the option nor a record)
    assert e.value.key == "length" and "180." in str(e.value) and "--length-mm" in str(e.value)
    assert e.value.file is not None and e.value.file.endswith(".csv") and "<scenario text>" not in str(e.value)
