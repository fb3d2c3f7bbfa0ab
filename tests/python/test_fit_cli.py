"""Issue 7: `couplersim fit` on the command line."""

from __future__ import annotations

import json
from pathlib import Path

from couplersim.cli import main
from couplersim.scenario import Library

RECORDS = Path(__file__).resolve().parents[2] / "library" / "rig_records"


def test_fit_cli_rubber_then_tube(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "lib" / "rubber_fit.toml"
    assert main(["fit", "rubber_buffer", str(RECORDS / "rubber_buffer"), "--out", str(out), "--json", str(tmp_path / "r.json")]) == 0
    text = capsys.readouterr().out
    assert "validation" in text and "rubber_buffer_7.0kmh" in text and "offsets removed" in text
    assert out.exists() and out.with_suffix(".csv").exists()
    assert len(list((tmp_path / "lib" / "rubber_fit_fit").glob("*.png"))) == 6
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["validation"]["worst"]["peak_force"] < 0.02
    # exists: refused without --force
    assert main(["fit", "rubber_buffer", str(RECORDS / "rubber_buffer"), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    tube = tmp_path / "lib" / "tube_fit.toml"
    assert main(["fit", "deformation_tube", str(RECORDS / "intermediate_coupler"), "--series", str(out),
                 "--out", str(tube), "--length-mm", "400", "--no-plots"]) == 0
    el = Library([tmp_path / "lib"], env=False, reference=False).node("tube_fit")
    assert abs(el.plateau_stroke[-1] - 0.4) < 1e-9 and abs(el.plateau_force[0] - 823.8e3) < 8e3


def test_fit_cli_bad_record(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.csv"
    bad.write_text("# mass_t = 20\n# impact_speed_kmh = 3\ntime_s,force_kN,stroke_mm\n0,0,0\n")
    assert main(["fit", "rubber_buffer", str(bad), "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "stroke_mm" in err and "unknown column" in err
    assert not (tmp_path / "x.toml").exists()
