"""The report (couplersim.report): `couplersim run` on the shipped heavy collision writes it;
its tables hold summary.json's numbers; the HTML has no external references; the PDF opens
(rendered by pdftoppm); `couplersim report` redoes it; a failing report keeps the results."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from couplersim import cli, plots
from couplersim import report as RP
from couplersim import results as R

from _report_helpers import assert_not_blank, external_references, html_tables, png_pixels

REPO = Path(__file__).resolve().parents[2]
HEAVY = REPO / "scenarios" / "paper" / "heavy_collision_25kmh.toml"
SMALL = Path(__file__).parent / "data" / "cli" / "two_cars_wall.toml"


@pytest.fixture(scope="module")
def heavy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report") / "heavy"
    assert cli.main(["run", str(HEAVY), "--out", str(out), "--quiet"]) == 0
    return out


def _num(text: str) -> float | None:
    return None if text == "—" else float(text)


def test_run_writes_the_report_into_the_folder(heavy: Path) -> None:
    for f in ("report.html", "report.pdf", "summary.json", "plots/speeds.png", "plots/energy.png", "plots/force_stroke_all.png", "plots/force_stroke_A1-B1.png", "plots/interface_force_heatmap.png", "plots/accelerations.png"):
        assert (heavy / f).is_file(), f
    assert not [p for p in heavy.parent.iterdir() if p.name.startswith(".")]  # no temporary left
    assert not [p for p in heavy.iterdir() if p.name.startswith(".")]
    for p in (heavy / "plots").glob("*.png"):
        assert_not_blank(png_pixels(p), p.name)


def test_html_is_self_contained(heavy: Path) -> None:
    text = (heavy / "report.html").read_text()
    assert external_references(text) == []
    assert "<script" not in text.lower()
    n_png = len(list((heavy / "plots").glob("*.png")))
    assert text.count('src="data:image/png;base64,') == n_png


def test_html_tables_hold_the_summary_numbers(heavy: Path) -> None:
    s = json.loads((heavy / "summary.json").read_text())
    t = html_tables((heavy / "report.html").read_text())
    # the energy table in the paper's form
    energy = {r[0]: r for r in t["energy"][1:]}
    assert list(energy) == ["initial energy", "final energy", "absorbed energy buffer", "absorbed energy (car body)", "energy dissipation (brake)", "balance error"]
    e = s["energy_kJ"]
    for label, key in RP.ENERGY_ROWS:
        assert _num(energy[label][1]) == round(e[key], 1), label
    assert float(energy["balance error"][2]) == pytest.approx(e["balance_error_percent"], rel=5e-3)
    assert _num(energy["initial energy"][3]) == 11362.7  # the paper's Table 3 column
    a = s["assessment"]
    # strokes: every element with a capacity, same numbers, exceedances flagged
    head, *rows = t["strokes"]
    assert len(rows) == len(a["strokes"]["elements"])
    for row, r in zip(rows, a["strokes"]["elements"]):
        assert row[:3] == [r["interface"], r["element"], r["kind"]]
        assert _num(row[3]) == round(r["max_deflection_mm"], 1) and _num(row[5]) == round(r["used_percent"], 1)
        assert _num(row[4]) == round(r["capacity_mm"], 1)
        assert row[7] == ("yes" if r["exceeded"] else "no")
    assert sum(row[7] == "yes" for row in rows) == len(a["strokes"]["exceedances"]) > 0
    # deceleration
    assert len(t["deceleration"]) - 1 == len(a["deceleration"]["cars"]) == 20
    for row, r in zip(t["deceleration"][1:], a["deceleration"]["cars"]):
        assert row[0] == r["car"] and _num(row[2]) == round(r["peak_g"], 2) and _num(row[5]) == round(r["mean_g"], 2)
    # energy per interface and per kind
    *per_interface, total = t["energy_by_interface"][1:]
    assert len(per_interface) == len(a["energy"]["by_interface"]) == 19
    assert total[0] == "total" and _num(total[1]) == round(e["absorbed_couplers"] + e["absorbed_car_bodies"], 1)
    for row, r in zip(per_interface, a["energy"]["by_interface"]):
        assert row[0] == r["interface"] and _num(row[1]) == round(r["energy_kJ"], 1) and _num(row[2]) == round(r["share_percent"], 1)
    assert [(r[0], _num(r[1])) for r in t["energy_by_kind"][1:]] == [(r["kind"], round(r["energy_kJ"], 1)) for r in a["energy"]["by_kind"]]
    assert [r[0] for r in t["solid_contact"][1:]] == [r["interface"] for r in a["solid_contact"]]
    assert "A1-B1" in [r[0] for r in t["solid_contact"][1:]]
    solver = {r[0]: r[1] for r in t["solver"][1:]}
    assert solver["method"] == "rk4" and int(solver["steps"]) == s["solver"]["steps"]
    assert len(t["events"]) - 1 == len(s["events"])


@pytest.mark.skipif(shutil.which("pdftoppm") is None and not os.environ.get("CI"),
                    reason="pdftoppm (poppler-utils) is not installed; scripts/test.sh installs it (in CI the test runs and fails)")
def test_pdf_opens_and_renders(heavy: Path, tmp_path: Path) -> None:
    info = subprocess.run(["pdfinfo", str(heavy / "report.pdf")], capture_output=True, text=True, check=True).stdout
    pages = int(next(l for l in info.splitlines() if l.startswith("Pages:")).split()[1])
    assert pages > 25  # title, tables, every figure
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(heavy / "report.pdf"), str(tmp_path / "p")], check=True)
    imgs = sorted(tmp_path.glob("p-*.png"))
    assert len(imgs) == pages
    for p in imgs:  # every page has content
        assert_not_blank(png_pixels(p), p.name, min_ink=0.005, min_colours=0)
    # the figure pages (after the tables, before warnings/events/solver) are in colour
    n_fig = len(list((heavy / "plots").glob("*.png")))
    coloured = [p for p in imgs if _has_colour(png_pixels(p))]
    assert len(coloured) >= n_fig


def _has_colour(img) -> bool:  # type: ignore[no-untyped-def]
    try:
        assert_not_blank(img, "", min_ink=0.0, min_colours=3)
        return True
    except AssertionError:
        return False


def test_report_command_redoes_the_report_with_another_limit(tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert cli.main(["run", str(SMALL), "--out", str(out), "--quiet", "--no-report"]) == 0
    assert not (out / "report.html").exists()
    assert json.loads((out / "summary.json").read_text())["assessment"]["deceleration"]["limit_g"] == 5.0
    assert cli.main(["report", str(out), "--decel-limit-g", "0.5", "--svg", "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["assessment"]["deceleration"]["limit_g"] == 0.5
    t = html_tables((out / "report.html").read_text())
    assert t["deceleration"][0][-1] == "mean above 0.5 g"
    assert [r[-1] for r in t["deceleration"][1:]] == ["yes" if c["exceeds_limit"] else "no" for c in s["assessment"]["deceleration"]["cars"]]
    assert (out / "plots" / "speeds.svg").is_file() and (out / "report.pdf").stat().st_size > 0
    assert cli.main(["report", str(tmp_path / "missing")]) == 2


def test_a_report_clears_what_a_killed_report_left(tmp_path: Path) -> None:
    # a report terminated mid-way (SIGTERM was not turned into a clean stop) left its
    # temporary folder, which no later report removed
    out = tmp_path / "r"
    assert cli.main(["run", str(SMALL), "--out", str(out), "--quiet", "--no-report"]) == 0
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    for name in (f".report.tmp-{dead}", f".plots.old-{dead}"):
        (out / name).mkdir()
        (out / name / "x.png").write_bytes(b"png")
    (out / ".report.tmp-notapid").mkdir()
    assert cli.main(["report", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".report.tmp-notapid"]


def test_a_failing_report_keeps_the_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def boom(*a: object, **k: object) -> None:
        raise RuntimeError("no plots today")

    monkeypatch.setattr(RP, "report_figures", boom)
    out = tmp_path / "r"
    assert cli.main(["run", str(SMALL), "--out", str(out), "--quiet"]) == 1
    assert "report failed" in capsys.readouterr().err
    assert (out / "cars.parquet").is_file() and not (out / "report.html").exists() and not (out / "plots").exists()
    s = json.loads((out / "summary.json").read_text())
    assert any("the report was not written" in w for w in s["warnings"])
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
