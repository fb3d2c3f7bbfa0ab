"""`couplersim compare`: overlays and difference tables of several runs."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from couplersim import cli

from _report_helpers import assert_not_blank, external_references, html_tables, png_pixels

REPO = Path(__file__).resolve().parents[2]
RUNS = [REPO / "scenarios" / "examples" / "rig_tube_within_10kmh.toml", REPO / "scenarios" / "rig" / "intermediate_coupler_14.7kmh.toml", REPO / "scenarios" / "examples" / "rig_tube_exceeds_30kmh.toml"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    base = tmp_path_factory.mktemp("cmp")
    out = []
    for s in RUNS:
        assert cli.main(["run", str(s), "--out", str(base / s.stem), "--quiet", "--no-report"]) == 0
        out.append(base / s.stem)
    return out


def test_compare_a_speed_sweep(folders: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    assert cli.main(["compare", *map(str, folders), "--out", str(out)]) == 0
    for f in ("comparison.html", "comparison.pdf", "comparison.json", "plots/speeds.png", "plots/force_stroke.png", "plots/energies.png", "plots/sweep.png"):
        assert (out / f).is_file(), f
    for p in (out / "plots").glob("*.png"):
        assert_not_blank(png_pixels(p), p.name)
    c = json.loads((out / "comparison.json").read_text())
    sums = [json.loads((f / "summary.json").read_text()) for f in folders]
    assert [r["label"] for r in c["runs"]] == [f.name for f in folders]
    assert [round(r["figures"]["impact_speed_kmh"], 6) for r in c["runs"]] == [10.0, 14.7, 30.0]
    for r, s in zip(c["runs"], sums):
        assert r["figures"]["buffers_kJ"] == s["energy_kJ"]["absorbed_couplers"]
        assert r["difference_from_first"]["brakes_kJ"]["abs"] == pytest.approx(r["figures"]["brakes_kJ"] - c["runs"][0]["figures"]["brakes_kJ"])
    assert [r["figures"]["exceedances"] for r in c["runs"]] == [0, 0, 1]
    text = (out / "comparison.html").read_text()
    assert external_references(text) == []
    t = html_tables(text)
    row = next(r for r in t["figures"] if r[0] == "elements beyond capacity")
    assert row[1:] == ["0", "0", "1 (+1)"]
    assert [r[0] for r in t["interfaces"][1:]] == ["mass-wall"]


def test_compare_refuses_bad_input(folders: list[Path], tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        cli.main(["compare", str(folders[0])])
    assert cli.main(["compare", str(folders[0]), str(tmp_path / "nope"), "--out", str(tmp_path / "c")]) == 2
    out = tmp_path / "c2"
    assert cli.main(["compare", str(folders[0]), str(folders[1]), "--out", str(out)]) == 0
    assert cli.main(["compare", str(folders[0]), str(folders[1]), "--out", str(out)]) == 2  # exists
    assert cli.main(["compare", str(folders[0]), str(folders[1]), "--out", str(out), "--force"]) == 0


def test_compare_never_replaces_its_inputs_or_other_folders(folders: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`compare A B --out A --force` replaced the run A (repro/f2)."""
    before = {f: sorted(os.listdir(f)) for f in folders[:2]}
    for out in (folders[0], folders[1].parent):  # an input, a folder holding the inputs
        assert cli.main(["compare", str(folders[0]), str(folders[1]), "--out", str(out), "--force"]) == 2
        err = capsys.readouterr().err
        assert f"'{out}' {'is' if out == folders[0] else 'holds'} the input" in err and "left untouched" in err
    assert {f: sorted(os.listdir(f)) for f in folders[:2]} == before
    # --force replaces a comparison folder only (or an empty one): not a results folder, not a folder of the user's
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("precious")
    for out in (folders[2], mine):
        assert cli.main(["compare", str(folders[0]), str(folders[1]), "--out", str(out), "--force"]) == 2
        assert "is not a comparison folder (it holds no comparison.json)" in capsys.readouterr().err
    assert os.listdir(mine) == ["notes.txt"] and (folders[2] / "summary.json").is_file() and not (folders[2] / "comparison.json").exists()


def test_a_run_folder_named_interface_keeps_its_own_figures(folders: list[Path], tmp_path: Path) -> None:
    """The per-interface rows held the runs under their labels next to the key "interface": a
    run folder named `interface` overwrote the interface's name (repro/f6)."""
    run = tmp_path / "interface"
    shutil.copytree(folders[2], run)
    out = tmp_path / "cmp"
    assert cli.main(["compare", str(folders[0]), str(run), "--out", str(out)]) == 0
    c = json.loads((out / "comparison.json").read_text())
    sums = [json.loads((f / "summary.json").read_text()) for f in (folders[0], run)]
    [row] = c["interfaces"]
    assert row["interface"] == "mass-wall"
    assert [r["label"] for r in row["runs"]] == [folders[0].name, "interface"]
    for r, s in zip(row["runs"], sums):
        [i] = s["interfaces"]
        assert (r["peak_force_kN"], r["max_stroke_mm"], r["energy_kJ"]) == (i["peak_force_kN"], i["max_stroke_mm"], i["energy_kJ"])
    t = html_tables((out / "comparison.html").read_text())
    assert t["interfaces"][0] == ["interface", folders[0].name, "interface"]
    assert t["interfaces"][1][0] == "mass-wall" and t["interfaces"][1][2].startswith(f"{sums[1]['interfaces'][0]['peak_force_kN']:.0f} kN")
