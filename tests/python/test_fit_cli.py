"""Issue 7: `couplersim fit` on the command line."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

import pytest

from couplersim import fit as F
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


def _digest(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_fit_never_replaces_an_input_even_with_force(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    # review: `--out rubber_buffer_7.0kmh.toml --force` replaced the record rubber_buffer_7.0kmh.csv
    # with the fitted curve
    rec = tmp_path / "rubber_buffer_7.0kmh.csv"
    rec.write_bytes((RECORDS / "rubber_buffer" / rec.name).read_bytes())
    before = _digest(tmp_path)
    assert main(["fit", "rubber_buffer", str(tmp_path), "--out", str(tmp_path / "rubber_buffer_7.0kmh.toml"),
                 "--no-plots", "--force"]) == 2
    err = capsys.readouterr().err
    assert "never replaces its inputs" in err and "rubber_buffer_7.0kmh.csv" in err
    # the JSON report on a record, or on the item's own table: refused too
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(tmp_path / "fit.toml"), "--no-plots", "--json", str(rec), "--force"]) == 2
    assert "never replaces its inputs" in capsys.readouterr().err
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(tmp_path / "fit.toml"), "--no-plots",
                 "--json", str(tmp_path / "fit.csv")]) == 2
    assert "is also the item table" in capsys.readouterr().err
    assert _digest(tmp_path) == before
    # the Python API as well
    f = F.fit("rubber_buffer", F.read_records([rec]))
    with pytest.raises(FileExistsError, match="one of the records"):
        F.write_component(f, tmp_path / "rubber_buffer_7.0kmh.toml", overwrite=True)
    assert _digest(tmp_path) == before


def test_fit_json_and_plots_are_not_overwritten_without_force(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    # review: `--json notes.txt` replaced an existing file without --force
    rec = RECORDS / "rubber_buffer" / "rubber_buffer_2.3kmh.csv"
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(tmp_path / "x.toml"), "--no-plots", "--json", str(notes)]) == 2
    assert "notes.txt' exists; use --force" in capsys.readouterr().err
    png = tmp_path / "plots" / "rubber_buffer_2.3kmh.png"
    png.parent.mkdir()
    png.write_text("an older plot")
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(tmp_path / "x.toml"), "--plots", str(png.parent)]) == 2
    assert "rubber_buffer_2.3kmh.png' exists" in capsys.readouterr().err
    assert notes.read_text() == "my notes\n" and png.read_text() == "an older plot"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "plots"]
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(tmp_path / "x.toml"), "--plots", str(png.parent),
                 "--json", str(notes), "--force"]) == 0
    assert json.loads(notes.read_text())["validation"]["kind"] == "rubber_buffer" and png.read_bytes()[:4] == b"\x89PNG"


def test_fit_refuses_a_poor_fit(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    # review: a nonsense item was written with exit 0 although the validation deviated by
    # 44 506 %. Here the mass is 25 t instead of 20.5 t (within the record check's energy
    # tolerance): the re-simulated test peaks 235 % above the record
    rec = tmp_path / "rec.csv"
    rec.write_text((RECORDS / "rubber_buffer" / "rubber_buffer_7.0kmh.csv").read_text().replace("# mass_t = 20.5", "# mass_t = 25"))
    out = tmp_path / "lib" / "rb.toml"
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "does not reproduce its records" in err and "peak_force" in err and "--accept-poor-fit" in err
    assert not (tmp_path / "lib").exists()
    assert main(["fit", "rubber_buffer", str(rec), "--out", str(out), "--no-plots", "--accept-poor-fit"]) == 0
    assert "written although the fit is poor" in capsys.readouterr().err and out.exists()


def test_item_write_is_all_or_nothing(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # review: the item's CSV was written in place before its TOML; a failure in between left
    # the new curve under the old TOML
    from couplersim.fit import output

    recs = F.read_records([RECORDS / "rubber_buffer" / "rubber_buffer_2.3kmh.csv"])
    out = tmp_path / "rb.toml"
    F.write_component(F.fit("rubber_buffer", recs), out)
    before = _digest(tmp_path)
    f = F.fit("rubber_buffer", F.read_records([RECORDS / "rubber_buffer"]))

    def fail(*a, **k):  # type: ignore[no-untyped-def]
        raise OSError("disk full")

    monkeypatch.setattr(output, "dumps_toml", fail)
    with pytest.raises(OSError, match="disk full"):
        F.write_component(f, out, overwrite=True)
    assert _digest(tmp_path) == before  # old TOML and CSV, no temporaries
    monkeypatch.undo()
    tmp = tmp_path / f".rb.toml.tmp-{os.getpid()}-{threading.get_ident()}"
    tmp.mkdir()  # the second temporary cannot be made: the first is removed, nothing replaced
    with pytest.raises(OSError):
        F.write_component(f, out, overwrite=True)
    tmp.rmdir()
    assert _digest(tmp_path) == before
    F.write_component(f, out, overwrite=True)
    assert _digest(tmp_path) != before and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
