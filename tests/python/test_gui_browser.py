"""The GUI in a real browser: Playwright driving headless Chromium (Debian's ``chromium``
package; ``scripts/test.sh`` installs it when missing) against a server on a free port of
127.0.0.1 with a temporary workspace.

Screenshots go to ``test-artifacts/gui/*.png``. Without Chromium the tests are skipped, except
in CI (``CI=true``), where they fail."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts" / "gui"
CHROMIUM = next((p for p in (os.environ.get("CHROMIUM"), "/usr/bin/chromium", shutil.which("chromium"), shutil.which("chromium-browser")) if p and Path(p).is_file()), None)
IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


def _need_browser() -> None:
    missing = []
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright Python package (pip install playwright)")
    try:
        import uvicorn  # noqa: F401
    except ImportError:
        missing.append("uvicorn")
    if CHROMIUM is None:
        missing.append("Chromium (/usr/bin/chromium; apt-get install chromium)")
    if missing:
        msg = "browser tests need " + " and ".join(missing)
        if IN_CI:
            pytest.fail(msg + " (CI=true: not skipping)")
        pytest.skip(msg)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    _need_browser()
    import uvicorn

    from couplersim.gui.server import create_app

    work = tmp_path_factory.mktemp("gui-work")
    app = create_app(work)
    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    t0 = time.monotonic()
    while not srv.started:
        assert th.is_alive() and time.monotonic() - t0 < 20, "the GUI server did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    th.join(timeout=10)


@pytest.fixture(scope="module")
def browser(server: str) -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox", "--disable-dev-shm-usage"])
        yield b
        b.close()


@pytest.fixture()
def page(browser: object, server: str) -> Iterator[object]:
    ctx = browser.new_context(viewport={"width": 1440, "height": 1000}, accept_downloads=True)  # type: ignore[attr-defined]
    pg = ctx.new_page()
    problems: list[str] = []
    external: list[str] = []

    def route(r: object) -> None:
        url = r.request.url  # type: ignore[attr-defined]
        if url.startswith(server) or url.startswith("data:") or url.startswith("blob:"):
            r.continue_()  # type: ignore[attr-defined]
        else:
            external.append(url)
            r.abort()  # type: ignore[attr-defined]

    pg.route("**/*", route)
    pg.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    pg.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" and "422" not in m.text and "status of 4" not in m.text else None)
    pg.goto(server + "/")
    pg.wait_for_selector("body[data-ready='1']", state="attached", timeout=20000)
    yield pg
    ctx.close()
    assert not external, f"the page tried to load from outside the server: {external}"
    assert not problems, problems


def _shot(pg: object, name: str, *, selector: str | None = None, full: bool = False) -> Path:
    path = ARTIFACTS / name
    if selector:
        pg.locator(selector).screenshot(path=str(path))  # type: ignore[attr-defined]
    else:
        pg.screenshot(path=str(path), full_page=full)  # type: ignore[attr-defined]
    return path


def _traces(pg: object, plot_id: str) -> int:
    return int(pg.evaluate(f"() => (document.getElementById('{plot_id}').data || []).length"))  # type: ignore[attr-defined]


def test_run_25kmh_example_at_20kmh(page: object, server: str) -> None:
    """Open the 25 km/h example, set 20 km/h, run, wait for the plots; the energy table on the
    page equals the run's summary.json."""
    import httpx2 as httpx

    pg = page
    pg.select_option("#example-select", "scenarios/paper/heavy_collision_25kmh.toml")  # type: ignore[attr-defined]
    pg.click("#open-example")  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=20000)  # type: ignore[attr-defined]
    assert pg.input_value("#f-speed") == "25"  # type: ignore[attr-defined]
    pg.fill("#f-speed", "20")  # type: ignore[attr-defined]
    pg.fill("#f-name", "heavy_collision_20kmh")  # type: ignore[attr-defined]
    pg.fill("#save-name", "heavy_collision_20kmh")  # type: ignore[attr-defined]
    pg.wait_for_function("() => document.querySelector('#toml-text').value.includes('speed_kmh = 20')", timeout=10000)  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=10000)  # type: ignore[attr-defined]
    _shot(pg, "01_scenario_form_20kmh.png")
    pg.click("#run-btn")  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-run:not(.hidden)", timeout=10000)  # type: ignore[attr-defined]
    pg.click("#tabs button[data-tab='runs']")  # type: ignore[attr-defined]
    pg.wait_for_selector("#runs-table tbody tr", timeout=10000)  # type: ignore[attr-defined]
    _shot(pg, "02_runs_queue.png")
    # the page switches to the results when the run is done
    pg.wait_for_function("() => { const b = document.querySelector('#results-body'); return b && b.dataset.run; }", timeout=90000)  # type: ignore[attr-defined]
    run_id = pg.get_attribute("#results-body", "data-run")  # type: ignore[attr-defined]
    assert _traces(pg, "plot-speeds") == 20
    assert _traces(pg, "plot-energy") >= 5
    assert _traces(pg, "plot-force-stroke") > 5
    assert pg.locator("#plot-speeds .main-svg").count() > 0  # type: ignore[attr-defined]
    _shot(pg, "03_results_plots.png")

    summary = httpx.get(f"{server}/api/runs/{run_id}/files/summary.json").json()
    e = summary["energy_kJ"]
    assert summary["scenario"]["name"] == "heavy_collision_20kmh"
    rows = pg.eval_on_selector_all(  # type: ignore[attr-defined]
        "#table-energy tbody tr", "trs => trs.map(tr => Array.from(tr.cells).map(td => [td.textContent, td.dataset.value ?? null]))")
    labels = [r[0][0] for r in rows]
    assert labels == ["initial energy", "final energy", "absorbed energy buffer", "absorbed energy (car body)", "energy dissipation (brake)", "balance error"]
    expected = [e["initial"], e["final_kinetic"], e["absorbed_couplers"], e["absorbed_car_bodies"], e["friction"]]
    for row, value in zip(rows, expected):
        text, raw = row[1]
        assert text == f"{value:.1f}"
        assert float(raw) == pytest.approx(value, rel=1e-12)
    assert rows[5][2][0] == format(e["balance_error_percent"], ".3g")
    assert e["initial"] == pytest.approx(0.5 * 10 * 47123.4 * (20 / 3.6) ** 2 / 1e3, rel=1e-9)
    pg.locator("#table-energy").scroll_into_view_if_needed()  # type: ignore[attr-defined]
    _shot(pg, "04_energy_table.png", selector="#table-energy")
    # exceedances / solid contact are highlighted rows of the assessment tables
    flagged = pg.locator("#table-strokes tr.flag").count()  # type: ignore[attr-defined]
    assert flagged == len(summary["assessment"]["strokes"]["exceedances"])
    # another interface in the force-stroke chooser
    pg.select_option("#fs-interface", "A1-B1")  # type: ignore[attr-defined]
    pg.wait_for_function("() => (document.getElementById('plot-force-stroke').data || [])[0].name.startsWith('A1-B1')", timeout=10000)  # type: ignore[attr-defined]
    _shot(pg, "05_force_stroke_A1-B1.png", selector="#plot-force-stroke")
    # a download link serves the same summary
    with pg.expect_download() as dl:  # type: ignore[attr-defined]
        pg.click("#downloads a[href$='summary.json']")  # type: ignore[attr-defined]
    saved = ARTIFACTS / "downloaded_summary.json"
    dl.value.save_as(str(saved))
    import json

    assert json.loads(saved.read_text()) == summary


def test_edit_curve_point_changes_the_plot(page: object) -> None:
    pg = page
    pg.click("#tabs button[data-tab='library']")  # type: ignore[attr-defined]
    pg.click("#library-list li[data-item='rubber_buffer']")  # type: ignore[attr-defined]
    pg.wait_for_selector("#curve-table input[data-row='24'][data-col='1']", timeout=10000)  # type: ignore[attr-defined]
    pg.wait_for_function("() => (document.getElementById('item-plot').data || []).length === 2", timeout=10000)  # type: ignore[attr-defined]
    before = pg.evaluate("() => document.getElementById('item-plot').data[0].y.slice(-1)[0]")  # type: ignore[attr-defined]
    _shot(pg, "06_library_rubber_buffer.png")
    new = round(before + 150.0, 3)
    pg.fill("#curve-table input[data-row='24'][data-col='1']", str(new))  # type: ignore[attr-defined]
    pg.wait_for_function(f"() => Math.abs(document.getElementById('item-plot').data[0].y.slice(-1)[0] - {new}) < 1e-9", timeout=10000)  # type: ignore[attr-defined]
    assert pg.text_content("#item-status") == "valid (not saved)"  # type: ignore[attr-defined]
    _shot(pg, "07_curve_point_edited.png")
    # a non-monotonic point: the error shows at its row
    pg.fill("#curve-table input[data-row='5'][data-col='1']", "0")  # type: ignore[attr-defined]
    pg.wait_for_selector("#curve-table tr.bad[data-row='5']", timeout=10000)  # type: ignore[attr-defined]
    assert pg.locator("#curve-table input.invalid[data-row='5'][data-col='1']").count() == 1  # type: ignore[attr-defined]
    msg = pg.text_content("#item-error")  # type: ignore[attr-defined]
    assert "data row 6" in msg and "loading" in msg
    assert "must increase strictly" in pg.text_content("#item-row-error")  # type: ignore[attr-defined]
    # the message sits right under the row it concerns
    assert pg.evaluate("() => document.querySelector(\"#curve-table tr.bad[data-row='5']\").nextElementSibling.id") == "item-row-error"  # type: ignore[attr-defined]
    _shot(pg, "08_curve_point_error.png")
    # fix it and save a copy into the user library
    pg.fill("#curve-table input[data-row='5'][data-col='1']", "225.6")  # type: ignore[attr-defined]
    pg.wait_for_selector("#curve-table tr.bad", state="detached", timeout=10000)  # type: ignore[attr-defined]
    pg.fill("#item-save-name", "rubber_buffer_stiffer")  # type: ignore[attr-defined]
    pg.click("#item-save")  # type: ignore[attr-defined]
    pg.wait_for_selector("#library-list li[data-item='rubber_buffer_stiffer'] .src.user", timeout=10000)  # type: ignore[attr-defined]


def test_validation_error_next_to_its_field(page: object) -> None:
    pg = page
    pg.click("#open-example")  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=20000)  # type: ignore[attr-defined]
    pg.fill("#f-speed", "-5")  # type: ignore[attr-defined]
    pg.wait_for_selector("#f-speed.invalid", timeout=10000)  # type: ignore[attr-defined]
    err = pg.text_content("#f-speed + .err")  # type: ignore[attr-defined]
    assert "must not be negative" in err and "-5" in err
    assert pg.is_disabled("#run-btn")  # type: ignore[attr-defined]
    _shot(pg, "09_validation_error_speed.png", selector="#scenario-form .cols")
    pg.fill("#f-speed", "20")  # type: ignore[attr-defined]
    pg.wait_for_selector("#f-speed.invalid", state="detached", timeout=10000)  # type: ignore[attr-defined]
    # a car mass out of range: at that car's row
    pg.fill("input[data-key='trains[1].cars[2].mass_t']", "-3")  # type: ignore[attr-defined]
    pg.wait_for_selector("input[data-key='trains[1].cars[2].mass_t'].invalid", timeout=10000)  # type: ignore[attr-defined]
    assert "must be positive" in pg.text_content("input[data-key='trains[1].cars[2].mass_t'] + .err")  # type: ignore[attr-defined]


def test_compare_two_runs(page: object, server: str) -> None:
    """Two runs (15 and 20 km/h, 0.5 s, queued over the API as a script would) compared on the page."""
    import httpx2 as httpx

    doc = httpx.get(f"{server}/api/examples/scenarios/paper/heavy_collision_25kmh.toml").json()["doc"]
    doc["solver"]["duration_s"] = 0.5
    ids = []
    for v in (15, 20):
        doc["collision"]["speed_kmh"] = v
        ids.append(httpx.post(f"{server}/api/runs", json={"doc": doc, "label": f"{v} km/h, 0.5 s"}).json()["id"])
    for rid in ids:
        t0 = time.monotonic()
        while httpx.get(f"{server}/api/runs/{rid}").json()["state"] != "done":
            assert time.monotonic() - t0 < 60
            time.sleep(0.1)
    pg = page
    pg.click("#tabs button[data-tab='compare']")  # type: ignore[attr-defined]
    pg.wait_for_selector(f"#cmp-a option[value='{ids[0]}']", state="attached", timeout=10000)  # type: ignore[attr-defined]
    pg.select_option("#cmp-a", ids[0])  # type: ignore[attr-defined]
    pg.select_option("#cmp-b", ids[1])  # type: ignore[attr-defined]
    pg.click("#cmp-btn")  # type: ignore[attr-defined]
    pg.wait_for_selector("#cmp-figures tbody tr", timeout=20000)  # type: ignore[attr-defined]
    first = pg.eval_on_selector("#cmp-figures tbody tr", "tr => Array.from(tr.cells).map(td => td.textContent)")  # type: ignore[attr-defined]
    assert [float(x) for x in first[1:4]] == [15.0, 20.0, 5.0]
    assert _traces(pg, "plot-cmp-speeds") == 40
    _shot(pg, "10_compare_15_vs_20kmh.png")
    # a per-interface coupler override in the scenario form stays valid
    pg.click("#tabs button[data-tab='scenario']")  # type: ignore[attr-defined]
    pg.click("#open-example")  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=20000)  # type: ignore[attr-defined]
    pg.select_option("select[data-key='trains[0].intermediate_coupler_at.1']", "end_coupler")  # type: ignore[attr-defined]
    pg.wait_for_function("() => document.querySelector('#toml-text').value.includes('[trains.intermediate_coupler_at]\\n1 = \"end_coupler\"')", timeout=10000)  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=10000)  # type: ignore[attr-defined]


def test_cancel_button(page: object) -> None:
    """A long run (the full 5 s of the heavy collision, RK4 at 10 us: several seconds, so that
    the cancel lands inside it) cancelled from the page."""
    pg = page
    pg.click("#open-example")  # type: ignore[attr-defined]
    pg.wait_for_selector("#scenario-status.ok", timeout=20000)  # type: ignore[attr-defined]
    pg.fill("#f-dt", "0.01")  # type: ignore[attr-defined]
    pg.wait_for_function("() => document.querySelector('#toml-text').value.includes('dt_ms = 0.01')", timeout=10000)  # type: ignore[attr-defined]
    pg.click("#run-btn")  # type: ignore[attr-defined]
    pg.wait_for_function("() => /running/.test(document.querySelector('#scenario-run-label').textContent)", timeout=30000)  # type: ignore[attr-defined]
    pg.click("#scenario-run-cancel")  # type: ignore[attr-defined]
    pg.click("#tabs button[data-tab='runs']")  # type: ignore[attr-defined]
    pg.wait_for_selector("#runs-table tbody tr:first-child td.state-cancelled", timeout=30000)  # type: ignore[attr-defined]
    assert "cancelled at t =" in pg.text_content("#runs-table tbody tr:first-child")  # type: ignore[attr-defined]
    _shot(pg, "11_runs_cancelled.png")
