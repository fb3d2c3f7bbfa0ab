"""The GUI's HTTP API (couplersim.gui.server), every endpoint, with good and bad input.

Runs are real simulations, kept short (the 25 km/h heavy collision for 0.2 s, or a rig run)."""

from __future__ import annotations

import hashlib
import json
import re
import time
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402

from couplersim.cli import main  # noqa: E402
from couplersim.gui.server import STATIC, create_app  # noqa: E402
from couplersim.scenario import load, reference_library_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
HEAVY = "scenarios/paper/heavy_collision_25kmh.toml"
RIG = "scenarios/examples/rig_tube_within_10kmh.toml"


def make_client(workdir: Path, **kw) -> TestClient:
    return TestClient(create_app(workdir, **kw), base_url="http://127.0.0.1")


@pytest.fixture()
def client(tmp_path: Path):
    with make_client(tmp_path / "ws") as c:
        yield c


def heavy_doc(client: TestClient, duration: float = 0.2, speed: float = 20.0) -> dict:
    r = client.get(f"/api/examples/{HEAVY}")
    assert r.status_code == 200
    doc = r.json()["doc"]
    doc["collision"]["speed_kmh"] = speed
    doc["solver"]["duration_s"] = duration
    return doc


def wait(client: TestClient, run_id: str, timeout: float = 120.0) -> dict:
    t0 = time.monotonic()
    while True:
        st = client.get(f"/api/runs/{run_id}").json()
        if st["state"] in ("done", "failed", "cancelled"):
            return st
        assert time.monotonic() - t0 < timeout, st
        time.sleep(0.05)


def detail(r) -> dict:
    d = r.json()["detail"]
    assert isinstance(d, dict) and d.get("message"), r.text
    return d


# --------------------------------------------------------------------------- page, general


def test_page_and_assets_are_local(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and "couplersim" in r.text
    srcs = re.findall(r'(?:src|href)="([^"]+)"', r.text)
    assert srcs and all(s.startswith("/static/") or s.startswith("data:") for s in srcs), srcs
    for name in ("index.html", "app.js", "app.css"):
        text = (STATIC / name).read_text(encoding="utf-8")
        assert not re.search(r"https?://", text), f"{name} references an external URL"
        served = client.get("/" if name == "index.html" else f"/static/{name}")
        assert served.status_code == 200
        assert not re.search(r"https?://", served.text)
    js = client.get("/static/vendor/plotly-cartesian.min.js")
    assert js.status_code == 200 and len(js.content) > 1_000_000 and b"plotly.js" in js.content[:200]
    assert (STATIC / "vendor" / "plotly-LICENSE.txt").is_file()


def test_openapi_served_and_cdn_docs_off(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    paths = spec["paths"]
    for p in ("/api/runs", "/api/runs/{run_id}", "/api/scenario/validate", "/api/library/{name}/check", "/api/compare"):
        assert p in paths
    assert client.get("/docs").status_code == 404
    assert client.get("/redoc").status_code == 404


def test_info(client: TestClient, tmp_path: Path) -> None:
    info = client.get("/api/info").json()
    assert info["workspace"] == str((tmp_path / "ws").resolve())
    assert info["max_upload_bytes"] == 2 * 1024 * 1024


def test_foreign_host_header_is_refused(client: TestClient) -> None:
    r = client.get("/api/info", headers={"Host": "evil.example"})
    assert r.status_code == 400


def test_static_path_traversal(client: TestClient) -> None:
    for p in ("/static/../server.py", "/static/..%2fserver.py", "/static/%2e%2e/server.py", "/static//etc/passwd"):
        r = client.get(p)
        assert r.status_code == 404, p
        assert "create_app" not in r.text


# --------------------------------------------------------------------------- scenarios


def test_examples(client: TestClient) -> None:
    ex = client.get("/api/examples").json()
    ids = [e["id"] for e in ex]
    assert HEAVY in ids and RIG in ids
    r = client.get(f"/api/examples/{HEAVY}").json()
    assert r["form"] == "consist" and r["error"] is None
    assert r["doc"]["collision"]["speed_kmh"] == 25.0
    assert len(r["description"]["interfaces"]) == 19
    assert client.get("/api/examples/scenarios/paper/nope.toml").status_code == 404
    assert client.get("/api/examples/../../etc/passwd").status_code == 404
    assert client.get("/api/examples/%2Fetc%2Fpasswd").status_code == 404


def test_form_options(client: TestClient) -> None:
    o = client.get("/api/scenario/options").json()
    assert "car_25kmh" in [c["name"] for c in o["car_types"]]
    assert {"end_coupler", "intermediate_coupler"} <= set(o["couplers"])
    assert o["friction"] == ["wheel_rail"]


def test_render_and_validate(client: TestClient) -> None:
    doc = heavy_doc(client)
    toml = client.post("/api/scenario/render", json={"doc": doc}).json()["toml"]
    assert "speed_kmh = 20" in toml
    r = client.post("/api/scenario/validate", json={"doc": doc})
    assert r.status_code == 200
    assert r.json()["description"]["cars"] == 20
    r = client.post("/api/scenario/validate", json={"toml": toml})
    assert r.status_code == 200


def test_validation_error_names_the_field(client: TestClient) -> None:
    doc = heavy_doc(client)
    doc["collision"]["speed_kmh"] = -5
    r = client.post("/api/scenario/validate", json={"doc": doc})
    assert r.status_code == 422
    err = detail(r)["error"]
    assert err["field"] == "collision.speed_kmh" and err["value"] == -5
    assert "must not be negative" in err["message"] and err["expected"]


def test_unknown_component(client: TestClient) -> None:
    doc = heavy_doc(client)
    doc["trains"][0]["end_coupler"] = "end_couplr"
    r = client.post("/api/scenario/validate", json={"doc": doc})
    assert r.status_code == 422
    err = detail(r)["error"]
    assert err["field"] == "trains[0].end_coupler"
    assert err["matches"][0] == "end_coupler" and "unknown component" in err["message"]
    doc["trains"][0]["end_coupler"] = "end_coupler"
    doc["trains"][1]["cars"][2] = "car_25kmhx"
    err = detail(client.post("/api/scenario/validate", json={"doc": doc}))["error"]
    assert err["field"] == "trains[1].cars[2]" and "car_25kmh" in err["matches"]


def test_malformed_input(client: TestClient) -> None:
    r = client.post("/api/scenario/validate", json={"toml": "schema_version = 1\n[collision\nkind = 1\n"})
    assert r.status_code == 400 and "malformed TOML" in detail(r)["message"] and "line 2" in detail(r)["message"]
    r = client.post("/api/scenario/validate", json={})
    assert r.status_code == 400 and "one of the two" in detail(r)["message"]
    r = client.post("/api/scenario/validate", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "invalid request" in detail(r)["message"]
    r = client.post("/api/scenario/validate", json={"doc": [1, 2]})
    assert r.status_code == 422
    r = client.post("/api/runs", json={"toml": "[collision\n"})
    assert r.status_code == 400
    assert client.get("/api/runs").json() == []  # nothing was queued


def test_upload(client: TestClient) -> None:
    text = (ROOT / HEAVY).read_text()
    r = client.post("/api/scenario/upload", files={"file": ("heavy.toml", text, "application/toml")})
    assert r.status_code == 200 and r.json()["doc"]["name"] == "heavy_collision_25kmh"
    r = client.post("/api/scenario/upload", files={"file": ("bad.toml", "a = [1,\n", "application/toml")})
    assert r.status_code == 400 and "bad.toml" in detail(r)["message"] and "malformed TOML" in detail(r)["message"]
    r = client.post("/api/scenario/upload", files={"file": ("bin.toml", b"\xff\xfe\x00\x01", "application/octet-stream")})
    assert r.status_code == 400 and "UTF-8" in detail(r)["message"]
    # an explicit-form file opens as text
    explicit = load(ROOT / HEAVY).dumps()
    r = client.post("/api/scenario/upload", files={"file": ("x.toml", explicit, "application/toml")})
    assert r.status_code == 200 and r.json()["form"] == "explicit" and r.json()["error"] is None


def test_oversized_upload_is_413(client: TestClient) -> None:
    big = "# padding\n" * 250_000  # 2.5 MB
    r = client.post("/api/scenario/upload", files={"file": ("big.toml", big, "application/toml")})
    assert r.status_code == 413
    d = detail(r)
    assert "too large" in d["message"] and d["limit_bytes"] == 2 * 1024 * 1024
    r = client.post("/api/scenario/validate", json={"toml": big})
    assert r.status_code == 413


def test_smaller_limit(tmp_path: Path) -> None:
    with make_client(tmp_path / "ws", max_upload=1000) as c:
        r = c.post("/api/scenario/upload", files={"file": ("a.toml", "x" * 5000, "text/plain")})
        assert r.status_code == 413


def test_save_download_and_cli_runs_it_unchanged(client: TestClient, tmp_path: Path) -> None:
    doc = heavy_doc(client, duration=0.05)
    r = client.put("/api/scenarios/my_case", json={"doc": doc})
    assert r.status_code == 200
    saved = Path(r.json()["file"])
    assert saved.parent == (tmp_path / "ws" / "scenarios").resolve()
    listed = client.get("/api/scenarios").json()
    assert [s["name"] for s in listed] == ["my_case"]
    got = client.get("/api/scenarios/my_case").json()
    assert got["doc"]["collision"]["speed_kmh"] == 20 and got["error"] is None
    f = client.get("/api/scenarios/my_case/file")
    assert f.status_code == 200 and f.text == saved.read_text()
    dl = client.post("/api/scenario/download?filename=case.toml", json={"doc": doc})
    assert dl.status_code == 200 and 'filename="case.toml"' in dl.headers["content-disposition"]
    assert dl.text == saved.read_text()
    # the CLI reads the file unchanged
    sc = load(saved)
    assert sc.collision["speed_kmh"] == 20 and len(sc.model.cars) == 20
    out = tmp_path / "cli_out"
    assert main(["run", str(saved), "--out", str(out), "--no-report", "--quiet"]) == 0
    assert json.loads((out / "summary.json").read_text())["duration_s"] == pytest.approx(0.05)
    # bad names and bad scenarios are refused, nothing written
    assert client.put("/api/scenarios/..%2Fevil", json={"doc": doc}).status_code in (400, 404)
    assert client.put("/api/scenarios/.hidden", json={"doc": doc}).status_code == 400
    assert client.get("/api/scenarios/nope").status_code == 404
    doc["collision"]["speed_kmh"] = -1
    assert client.put("/api/scenarios/bad", json={"doc": doc}).status_code == 422
    assert not (tmp_path / "ws" / "scenarios" / "bad.toml").exists()
    assert client.post("/api/scenario/download", json={"doc": doc}).status_code == 422


# --------------------------------------------------------------------------- runs and results


def test_run_results_files(client: TestClient) -> None:
    r = client.post("/api/runs", json={"doc": heavy_doc(client), "label": "v20"})
    assert r.status_code == 202
    rid = r.json()["id"]
    assert r.json()["state"] in ("queued", "running")
    st = wait(client, rid)
    assert st["state"] == "done", st
    assert st["progress"] == 1.0 and st["label"] == "v20"
    assert rid in [x["id"] for x in client.get("/api/runs").json()]

    res = client.get(f"/api/runs/{rid}/results").json()
    summary = client.get(f"/api/runs/{rid}/files/summary.json").json()
    assert res["summary"] == summary
    energy = next(t for t in res["tables"] if t["id"] == "energy")
    e = summary["energy_kJ"]
    assert [row[1] for row in energy["rows"][:5]] == pytest.approx(
        [e["initial"], e["final_kinetic"], e["absorbed_couplers"], e["absorbed_car_bodies"], e["friction"]])
    ids = [t["id"] for t in res["tables"]]
    assert {"strokes", "deceleration", "energy_by_interface", "events"} <= set(ids)
    assert "A1-B1" in res["interfaces"]

    ser = client.get(f"/api/runs/{rid}/series").json()
    assert len(ser["speeds"]["series"]) == 20 and len(ser["speeds"]["t"]) == 201
    assert ser["speeds"]["series"][0]["y"][0] == pytest.approx(20.0)
    ser = client.get(f"/api/runs/{rid}/series?max_points=50").json()
    assert len(ser["speeds"]["t"]) <= 50
    assert {s["name"] for s in ser["energy"]["series"]} >= {"kinetic_kJ", "couplers_kJ"}

    fs = client.get(f"/api/runs/{rid}/force-stroke", params={"interface": "A1-B1"}).json()
    names = [el["name"] for el in fs["elements"]]
    assert "A1.rubber_buffer" in names
    rub = fs["elements"][names.index("A1.rubber_buffer")]
    assert [c["label"] for c in rub["characteristic"]] == ["A1.rubber_buffer: loading", "A1.rubber_buffer: unloading"]
    r = client.get(f"/api/runs/{rid}/force-stroke", params={"interface": "A1-Z9"})
    assert r.status_code == 404 and "A1-B1" in detail(r)["names"]
    assert client.get(f"/api/runs/{rid}/force-stroke").status_code == 422

    files = {f["name"]: f for f in client.get(f"/api/runs/{rid}/files").json()}
    assert files["energy.csv"]["exists"] and files["report.pdf"]["on_demand"]
    csv = client.get(f"/api/runs/{rid}/files/energy.csv")
    assert csv.status_code == 200 and csv.text.startswith("time_s,kinetic_kJ")
    for bad in ("status.json", "..%2Fstatus.json", "../status.json", "%2Fetc%2Fpasswd", "results", "plots"):
        r = client.get(f"/api/runs/{rid}/files/{bad}")
        assert r.status_code == 404, bad
    for bad_id in ("nope", "..", "..%2F..", "20261214-000000-abcdef"):
        assert client.get(f"/api/runs/{bad_id}").status_code == 404
        assert client.get(f"/api/runs/{bad_id}/files/summary.json").status_code == 404

    # cancelling or deleting a finished run
    assert client.post(f"/api/runs/{rid}/cancel").status_code == 409


def test_report_on_demand(client: TestClient) -> None:
    rid = client.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
    assert wait(client, rid)["state"] == "done"
    r = client.get(f"/api/runs/{rid}/files/report.html")
    assert r.status_code == 200 and "<html" in r.text.lower()
    r = client.get(f"/api/runs/{rid}/files/report.pdf")
    assert r.status_code == 200 and r.content.startswith(b"%PDF")


def test_compare(client: TestClient) -> None:
    a = client.post("/api/runs", json={"doc": heavy_doc(client, speed=15.0), "label": "v15"}).json()["id"]
    b = client.post("/api/runs", json={"doc": heavy_doc(client, speed=20.0), "label": "v20"}).json()["id"]
    assert wait(client, a)["state"] == "done" and wait(client, b)["state"] == "done"
    c = client.get("/api/compare", params={"a": a, "b": b}).json()
    assert c["labels"] == ["v15", "v20"]
    fig = {f["key"]: f for f in c["figures"]}
    assert fig["impact_speed_kmh"]["values"] == pytest.approx([15.0, 20.0])
    assert fig["impact_speed_kmh"]["difference"] == pytest.approx(5.0)
    assert fig["initial_kJ"]["difference_percent"] == pytest.approx(100 * (20**2 / 15**2 - 1), rel=1e-6)
    assert len(c["overlays"]) == 2
    assert client.get("/api/compare", params={"a": a, "b": "nope"}).status_code == 404


def test_queue_cancel_and_failure(client: TestClient) -> None:
    # RK4 at 10 us: several seconds of stepping, so that the cancel lands inside the run
    # (at the scenario's 0.1 ms the whole run can end before it)
    long = heavy_doc(client, duration=5.0)
    long["solver"]["dt_ms"] = 0.01
    r1 = client.post("/api/runs", json={"doc": long}).json()["id"]
    r2 = client.post("/api/runs", json={"doc": long}).json()["id"]
    t0 = time.monotonic()
    while client.get(f"/api/runs/{r1}").json()["state"] != "running":
        assert time.monotonic() - t0 < 30
        time.sleep(0.02)
    # the second waits in the queue (one worker) and is cancelled before it starts
    assert client.get(f"/api/runs/{r2}").json()["state"] == "queued"
    assert client.post(f"/api/runs/{r2}/cancel").json()["state"] == "cancelled"
    # once it is under way
    while client.get(f"/api/runs/{r1}").json()["progress"] <= 0.0:
        assert time.monotonic() - t0 < 30
        time.sleep(0.02)
    assert client.post(f"/api/runs/{r1}/cancel").status_code == 200
    st = wait(client, r1, timeout=30)
    assert st["state"] == "cancelled" and "cancelled at t =" in st["error"]
    assert not (client.app.state.workdir / "runs" / r1 / "results").exists()
    assert client.get(f"/api/runs/{r1}/results").status_code == 409
    # a run that fails in the solver records its error; the server keeps serving
    bad = heavy_doc(client, duration=0.2)
    bad["solver"]["max_steps"] = 10
    r3 = client.post("/api/runs", json={"doc": bad}).json()["id"]
    st = wait(client, r3)
    assert st["state"] == "failed" and st["error_kind"] == "SimulationError" and "step" in st["error"]
    assert client.get("/api/info").status_code == 200
    ok = client.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
    assert wait(client, ok)["state"] == "done"
    # deleting
    assert client.delete(f"/api/runs/{r3}").status_code == 200
    assert client.get(f"/api/runs/{r3}").status_code == 404
    assert client.delete("/api/runs/nope").status_code == 404


def test_runs_survive_a_restart(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    with make_client(ws) as c:
        rid = c.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
        assert wait(c, rid)["state"] == "done"
        summary = c.get(f"/api/runs/{rid}/files/summary.json").json()
    # a run that was running when the server stopped
    stale = ws / "runs" / "20260101-000000-abcdef"
    stale.mkdir()
    (stale / "scenario.toml").write_text((ROOT / RIG).read_text())
    (stale / "status.json").write_text(json.dumps({"id": stale.name, "label": "x", "state": "running", "progress": 0.3}))
    with make_client(ws) as c:
        runs = {r["id"]: r for r in c.get("/api/runs").json()}
        assert runs[rid]["state"] == "done"
        assert c.get(f"/api/runs/{rid}/files/summary.json").json() == summary
        assert runs[stale.name]["state"] == "failed" and "interrupted" in runs[stale.name]["error"]


# --------------------------------------------------------------------------- library


def _ref_hashes() -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(reference_library_path().iterdir()) if p.is_file()}


def test_library_list_and_get(client: TestClient) -> None:
    items = {i["name"]: i for i in client.get("/api/library").json()}
    assert items["rubber_buffer"]["kind"] == "rubber_buffer" and items["rubber_buffer"]["source"] == "reference"
    for name, n_curves in (("rubber_buffer", 2), ("hydraulic_buffer", None), ("end_tube_400", 1), ("car_body_end", 1), ("wheel_rail", 1)):
        it = client.get(f"/api/library/{name}").json()
        assert it["plot"]["curves"], name
        if n_curves:
            assert len(it["plot"]["curves"]) == n_curves
    hyd = client.get("/api/library/hydraulic_buffer").json()
    assert len(hyd["plot"]["curves"]) > 2 and "velocity_mps" in hyd["plot"]["curves"][0]
    assert hyd["table"]["columns"] == ["stroke_mm", "velocity_mps", "force_kN"]
    rub = client.get("/api/library/rubber_buffer").json()
    assert rub["table"]["columns"] == ["deflection_mm", "loading_kN", "unloading_kN"]
    assert rub["params"] == {"k_eq_kN_per_mm": 100.0, "k_solid_kN_per_mm": 1000.0, "k_tension_kN_per_mm": 100.0}
    asm = client.get("/api/library/end_coupler").json()
    assert [m["name"] for m in asm["plot"]["members"]] == ["rubber_buffer", "hydraulic_buffer", "end_tube_400", "shear_bolt"]
    car = client.get("/api/library/car_25kmh").json()
    assert car["plot"]["mass_t"] == pytest.approx(47.1234)
    r = client.get("/api/library/rubber_bufer")
    assert r.status_code == 404 and "unknown component" in detail(r)["message"]
    assert client.get("/api/library/..%2F..%2Fetc").status_code in (400, 404)


def test_library_check_edit_and_save(client: TestClient, tmp_path: Path) -> None:
    before = _ref_hashes()
    rub = client.get("/api/library/rubber_buffer").json()
    table = rub["table"]
    table["rows"][-1][1] += 50.0
    r = client.post("/api/library/rubber_buffer/check", json={"table": table})
    assert r.status_code == 200
    assert r.json()["plot"]["curves"][0]["y"][-1] == pytest.approx(table["rows"][-1][1])
    # a non-monotonic loading curve: the error names the row and column
    bad = json.loads(json.dumps(table))
    bad["rows"][5][1] = 0.0
    r = client.post("/api/library/rubber_buffer/check", json={"table": bad})
    assert r.status_code == 422
    err = detail(r)["error"]
    assert err["table_row"] == 5 and err["table_column"] == 1 and "data row 6" in err["message"]
    assert str(tmp_path) not in err["message"]
    r = client.post("/api/library/rubber_buffer/check", json={"params": {**rub["params"], "k_eq_kN_per_mm": -1}})
    assert r.status_code == 422 and detail(r)["error"]["field"] == "k_eq_kN_per_mm"
    r = client.post("/api/library/rubber_buffer/check", json={"params": {"kind": "x"}})
    assert r.status_code == 400
    r = client.post("/api/library/rubber_buffer/check", json={"kind": "flux_capacitor"})
    assert r.status_code == 422 and "unknown component kind" in detail(r)["message"]

    # save a copy; then the same name, shadowing the reference item in GUI scenarios
    r = client.put("/api/library/rubber_soft", json={"table": table, "base": "rubber_buffer"})
    assert r.status_code == 200 and r.json()["source"] == "user"
    assert "edited in couplersim gui" in r.json()["provenance"]["notes"]
    assert client.put("/api/library/rubber_buffer", json={"table": bad}).status_code == 422
    assert not (tmp_path / "ws" / "library" / "rubber_buffer.toml").exists()
    assert client.put("/api/library/rubber_buffer", json={"table": table}).status_code == 200
    items = {i["name"]: i for i in client.get("/api/library").json()}
    assert items["rubber_buffer"]["source"] == "user" and items["rubber_buffer"]["shadows_reference"]
    assert items["rubber_soft"]["source"] == "user"
    assert _ref_hashes() == before  # library/reference is never written

    # GUI scenarios use the user item, and the saved file names the user library
    doc = heavy_doc(client)
    saved = Path(client.put("/api/scenarios/with_user_lib", json={"doc": doc}).json()["file"])
    sc = load(saved)
    assert any("ws/library/rubber_buffer.toml" in f for f in sc.components.values())
    assert client.put("/api/library/bad/name", json={}).status_code in (404, 405)
    assert client.put("/api/library/..x", json={"table": table, "base": "rubber_buffer"}).status_code == 400

    # deleting: user items only
    assert client.delete("/api/library/rubber_buffer").status_code == 200
    assert client.get("/api/library/rubber_buffer").json()["source"] == "reference"
    r = client.delete("/api/library/rubber_buffer")
    assert r.status_code == 403 and "does not change" in detail(r)["message"]
    assert client.delete("/api/library/nothing_here").status_code == 404


def test_library_import_csv(client: TestClient) -> None:
    csv = "# rig table\ndeflection_mm,loading_kN,unloading_kN\n0,0,0\n20,300,100\n60,1000,400\n"
    r = client.post("/api/library/rubber_buffer/import-csv", files={"file": ("r.csv", csv, "text/csv")})
    assert r.status_code == 200
    assert r.json()["table"]["rows"] == [[0, 0, 0], [20, 300, 100], [60, 1000, 400]]
    assert r.json()["plot"]["curves"][0]["y"] == pytest.approx([0, 300, 1000])
    bad = "deflection_mm,loading,unloading_kN\n0,0,0\n"
    r = client.post("/api/library/rubber_buffer/import-csv", files={"file": ("r.csv", bad, "text/csv")})
    assert r.status_code == 422 and "loading" in detail(r)["message"]
    r = client.post("/api/library/rubber_buffer/import-csv", files={"file": ("r.csv", "", "text/csv")})
    assert r.status_code == 422 and "header" in detail(r)["message"]


def test_library_fit_from_rig_records(client: TestClient) -> None:
    rec = sorted((ROOT / "library" / "rig_records" / "car_body").glob("*.csv"))
    files = [("files", (p.name, p.read_bytes(), "text/csv")) for p in rec]
    r = client.post("/api/library/fit", data={"kind": "car_body", "name": "body_fit"}, files=files)
    assert r.status_code == 200, r.text
    it = r.json()
    assert it["source"] == "user" and it["kind"] == "car_body" and it["plot"]["curves"]
    assert "car_body_end_25.0kmh" in it["fit_report"]
    r = client.post("/api/library/fit", data={"kind": "car_body", "name": "body_fit"}, files=files)
    assert r.status_code == 409
    r = client.post("/api/library/fit", data={"kind": "warp_drive", "name": "x"}, files=files)
    assert r.status_code == 422
    r = client.post("/api/library/fit", data={"kind": "car_body", "name": "x2"}, files=[("files", ("bad.csv", "time_s,force\n1,2\n", "text/csv"))])
    assert r.status_code == 422 and "bad.csv" in detail(r)["message"]


def test_coupler_per_interface(client: TestClient) -> None:
    doc = heavy_doc(client)
    doc["trains"][0]["intermediate_coupler_at"] = {"1": "end_coupler"}
    r = client.post("/api/scenario/validate", json={"doc": doc})
    assert r.status_code == 200, r.text
    assert tomllib.loads(r.json()["toml"])["trains"][0]["intermediate_coupler_at"] == {"1": "end_coupler"}
    doc["trains"][0]["intermediate_coupler_at"] = {"1": "end_couplr"}
    err = detail(client.post("/api/scenario/validate", json={"doc": doc}))["error"]
    assert err["field"] == "trains[0].intermediate_coupler_at.1" and err["matches"][0] == "end_coupler"
    doc["trains"][0]["intermediate_coupler_at"] = {"12": "end_coupler"}
    err = detail(client.post("/api/scenario/validate", json={"doc": doc}))["error"]
    assert err["field"] == "trains[0].intermediate_coupler_at.12" and "not an interface" in err["reason"]


def test_cli_gui_refuses_remote_and_busy_port(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    assert main(["gui", "--host", "0.0.0.0", "--no-browser", "--workdir", str(tmp_path)]) == 2
    assert "--allow-remote" in capsys.readouterr().err
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["gui", "--port", str(port), "--no-browser", "--workdir", str(tmp_path)]) == 2
        assert "choose another --port" in capsys.readouterr().err


# --------------------------------------------------------------------------- found in review


def test_changes_from_another_sites_page_are_refused(client: TestClient) -> None:
    # a plain form on any web page can post multipart data without a CORS preflight: it
    # fitted rig records into the user library under the reference buffer's name (200)
    records = sorted((ROOT / "library" / "rig_records" / "rubber_buffer").glob("*.csv"))[:3]
    files = [("files", (p.name, p.read_bytes(), "text/csv")) for p in records]
    for headers in ({"Origin": "http://evil.example"}, {"Sec-Fetch-Site": "cross-site"}, {"Origin": "null"}, {"Origin": "http://127.0.0.1:9999"}):
        r = client.post("/api/library/fit", data={"kind": "rubber_buffer", "name": "rubber_buffer"}, files=files, headers=headers)
        assert r.status_code == 403 and "another site" in detail(r)["message"], (headers, r.text)
        r = client.post("/api/runs", content=json.dumps({"toml": (ROOT / RIG).read_text()}), headers=headers)
        assert r.status_code == 403, headers
    assert client.get("/api/library/rubber_buffer").json()["source"] == "reference" and client.get("/api/runs").json() == []
    # the page itself (same origin), and scripts (no Origin), are served; reading is never refused
    assert client.post("/api/scenario/validate", json={"toml": (ROOT / RIG).read_text()}, headers={"Origin": "http://127.0.0.1", "Sec-Fetch-Site": "same-origin"}).status_code == 200
    assert client.post("/api/scenario/validate", json={"toml": (ROOT / RIG).read_text()}).status_code == 200
    assert client.get("/api/library", headers={"Origin": "http://evil.example"}).status_code == 200


def test_a_value_that_is_not_finite_is_a_422_naming_the_key(client: TestClient) -> None:
    # (the error's value was NaN, which the JSON encoder refused: a 500)
    text = (ROOT / RIG).read_text().replace("speed_kmh = 10.0", "speed_kmh = nan")
    assert "speed_kmh = nan" in text
    for path in ("/api/scenario/validate", "/api/runs"):
        r = client.post(path, json={"toml": text})
        assert r.status_code == 422 and detail(r)["error"]["key"] == "collision.speed_kmh" and "not finite" in detail(r)["message"], r.text


def test_a_toml_run_is_what_its_scenario_file_runs(client: TestClient) -> None:
    # an edited tube in the user library: a run given as TOML text (the explicit editor's way)
    # used it, while its scenario.toml, read by `couplersim run`, did not (1000 vs 867 kN)
    tube = client.get("/api/library/intermediate_tube").json()
    body = {"kind": tube["kind"], "params": dict(tube["params"], trigger_force_kN=1000.0), "table": tube["table"], "base": "intermediate_tube"}
    assert client.put("/api/library/intermediate_tube", json=body).status_code == 200
    rid = client.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
    assert wait(client, rid)["state"] == "done"
    folder = client.app.state.workdir / "runs" / rid
    gui_peak = json.loads((folder / "results" / "summary.json").read_text())["interfaces"][0]["peak_force_kN"]
    sc = load(folder / "scenario.toml")
    import couplersim

    cli_peak = couplersim.simulate(sc.model, **sc.options).summary["interfaces"][0]["peak_force_n"] / 1e3
    assert gui_peak == pytest.approx(1000.0, rel=1e-6) and cli_peak == pytest.approx(gui_peak, rel=1e-9)


def test_a_queued_run_simulates_the_library_it_was_checked_with(client: TestClient) -> None:
    long = heavy_doc(client, duration=5.0)
    long["solver"]["dt_ms"] = 0.01
    r1 = client.post("/api/runs", json={"doc": long}).json()["id"]
    rid = client.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
    assert client.get(f"/api/runs/{rid}").json()["state"] == "queued"
    # the tube is edited while the run waits (it ran with the edit: 1000 kN instead of 867)
    tube = client.get("/api/library/intermediate_tube").json()
    body = {"kind": tube["kind"], "params": dict(tube["params"], trigger_force_kN=1000.0), "table": tube["table"], "base": "intermediate_tube"}
    assert client.put("/api/library/intermediate_tube", json=body).status_code == 200
    client.post(f"/api/runs/{r1}/cancel")
    assert wait(client, rid)["state"] == "done"
    s = json.loads((client.app.state.workdir / "runs" / rid / "results" / "summary.json").read_text())
    assert s["interfaces"][0]["peak_force_kN"] == pytest.approx(867.0, rel=1e-6)


def test_a_run_queued_by_an_older_version_runs_the_model_it_was_checked_with(client: TestClient) -> None:
    # (older versions kept the scenario's text and submitted_model.json)
    long = heavy_doc(client, duration=5.0)
    long["solver"]["dt_ms"] = 0.01
    r1 = client.post("/api/runs", json={"doc": long}).json()["id"]
    rid = client.post("/api/runs", json={"toml": (ROOT / RIG).read_text()}).json()["id"]
    folder = client.app.state.workdir / "runs" / rid
    submitted = json.loads((folder / "submitted_scenario.json").read_text())
    (folder / "submitted_model.json").write_text(json.dumps(submitted["model"]))
    (folder / "submitted_scenario.json").unlink()
    tube = client.get("/api/library/intermediate_tube").json()
    body = {"kind": tube["kind"], "params": dict(tube["params"], trigger_force_kN=1000.0), "table": tube["table"], "base": "intermediate_tube"}
    assert client.put("/api/library/intermediate_tube", json=body).status_code == 200
    client.post(f"/api/runs/{r1}/cancel")
    assert wait(client, rid)["state"] == "done"
    s = json.loads((folder / "results" / "summary.json").read_text())
    assert s["interfaces"][0]["peak_force_kN"] == pytest.approx(867.0, rel=1e-6)


def test_a_queued_run_does_not_need_its_library_items_any_more(client: TestClient) -> None:
    # (it was rebuilt from its text and the library before it started, and failed once an
    # item it used had been deleted)
    # a rig of the user's own: the intermediate coupler with a tube triggering at 1000 kN
    tube = client.get("/api/library/intermediate_tube").json()
    mine = {"kind": tube["kind"], "params": dict(tube["params"], trigger_force_kN=1000.0), "table": tube["table"], "base": "intermediate_tube"}
    assert client.put("/api/library/my_tube", json=mine).status_code == 200
    rig = {"kind": "assembly", "structure": {"series": ["rubber_buffer", "my_tube"]}}
    assert client.put("/api/library/my_rig", json=rig).status_code == 200, client.put("/api/library/my_rig", json=rig).text
    text = (ROOT / RIG).read_text().replace('rig = "intermediate_coupler"', 'rig = "my_rig"')
    assert 'rig = "my_rig"' in text
    long = heavy_doc(client, duration=5.0)
    long["solver"]["dt_ms"] = 0.01
    r1 = client.post("/api/runs", json={"doc": long}).json()["id"]
    rid = client.post("/api/runs", json={"toml": text}).json()["id"]
    assert client.get(f"/api/runs/{rid}").json()["state"] == "queued"
    for item in ("my_rig", "my_tube"):
        assert client.delete(f"/api/library/{item}").status_code in (200, 204)
    client.post(f"/api/runs/{r1}/cancel")
    st = wait(client, rid)
    assert st["state"] == "done", st
    folder = client.app.state.workdir / "runs" / rid
    s = json.loads((folder / "results" / "summary.json").read_text())
    assert s["interfaces"][0]["peak_force_kN"] == pytest.approx(1000.0, rel=1e-6)
    assert (folder / "results" / "scenario.toml").read_text().endswith(text)


def test_saves_do_not_replace_another_item_or_scenario_unasked(client: TestClient) -> None:
    tube = client.get("/api/library/intermediate_tube").json()
    mine = {"kind": tube["kind"], "params": tube["params"], "table": tube["table"], "base": "intermediate_tube", "description": "my tuned tube"}
    assert client.put("/api/library/my_tube", json=mine).status_code == 200
    rub = client.get("/api/library/rubber_buffer").json()
    other = {"kind": rub["kind"], "params": rub["params"], "table": rub["table"], "base": "rubber_buffer"}
    r = client.put("/api/library/my_tube", json=other)
    assert r.status_code == 409 and detail(r)["exists"] and client.get("/api/library/my_tube").json()["kind"] == "deformation_tube"
    # re-saving the item edited is no question; replacing another one is, when asked for
    assert client.put("/api/library/my_tube", json=dict(mine, base="my_tube")).status_code == 200
    assert client.put("/api/library/my_tube?overwrite=true", json=other).json()["kind"] == "rubber_buffer"
    doc = heavy_doc(client)
    assert client.put("/api/scenarios/case", json={"doc": doc}).status_code == 200
    r = client.put("/api/scenarios/case", json={"doc": heavy_doc(client, speed=15.0)})
    assert r.status_code == 409 and detail(r)["exists"]
    assert load(client.app.state.workdir / "scenarios" / "case.toml").collision["speed_kmh"] == 20.0
    assert client.put("/api/scenarios/case?overwrite=true", json={"doc": heavy_doc(client, speed=15.0)}).status_code == 200
    assert load(client.app.state.workdir / "scenarios" / "case.toml").collision["speed_kmh"] == 15.0


def test_a_malformed_table_is_a_422_that_leaves_nothing_behind(client: TestClient) -> None:
    rub = client.get("/api/library/rubber_buffer").json()
    cols = rub["table"]["columns"]
    lib = client.app.state.workdir / "library"
    for rows, where in (([1, 2, 3], "row 1"), ([[0, 0, 0], [10, float("nan"), 5]], "row 2, column"), ([[0, 0]], "row 1")):
        body = json.dumps({"kind": "rubber_buffer", "params": rub["params"], "table": {"columns": cols, "rows": rows}})
        for method, path in (("POST", "/api/library/x/check"), ("PUT", "/api/library/x")):
            r = client.request(method, path, content=body, headers={"content-type": "application/json"})
            assert r.status_code == 422 and where in detail(r)["message"], r.text
    assert list(lib.iterdir()) == []


def test_a_saved_scenario_with_a_relative_library_reopens(client: TestClient) -> None:
    # validated against the workspace, the folder was then looked for beside the saved file
    work = client.app.state.workdir
    (work / "mylib").mkdir()
    ref = reference_library_path()
    (work / "mylib" / "my_tube.toml").write_text((ref / "intermediate_tube.toml").read_text())
    (work / "mylib" / "tube_plateau.csv").write_text((ref / "tube_plateau.csv").read_text())
    text = (ROOT / RIG).read_text().replace("[collision]", 'library = ["mylib"]\n\n[collision]', 1).replace('rig = "intermediate_coupler"', 'rig = "my_tube"')
    assert 'rig = "my_tube"' in text
    assert client.put("/api/scenarios/rel", json={"toml": text}).status_code == 200
    r = client.get("/api/scenarios/rel").json()
    assert r["error"] is None and r["doc"]["library"] == [str((work / "mylib").resolve())]
    assert load(work / "scenarios" / "rel.toml").collision["rig"] == "my_tube"


def test_an_explicit_text_is_checked_as_written_and_stored_with_its_comments(client: TestClient) -> None:
    # second read: the user library's line put first shifted the errors' lines by one, and a
    # text with its own library key was written anew, without its comments
    work = client.app.state.workdir
    tube = client.get("/api/library/intermediate_tube").json()
    assert client.put("/api/library/mine", json={"kind": tube["kind"], "params": tube["params"], "table": tube["table"], "base": "intermediate_tube"}).status_code == 200
    (work / "mylib").mkdir()
    rig = (ROOT / RIG).read_text()
    for text in (rig, "# my notes\n" + rig.replace("[collision]", 'library = ["mylib"]  # project items\n\n[collision]', 1)):
        bad = text.replace("mass_t = 20.5", "mass_t = -20.5")
        r = client.post("/api/scenario/validate", json={"toml": bad})
        assert r.status_code == 422 and detail(r)["error"]["line"] == bad.splitlines().index("mass_t = -20.5") + 1
        saved = Path(client.put("/api/scenarios/notes?overwrite=true", json={"toml": text}).json()["file"]).read_text()
        assert tomllib.loads(saved)["library"][0] == str((work / "library").resolve())
        # everything else as written, comments too
        assert [x for x in saved.splitlines() if not x.startswith("library")] == [x for x in text.splitlines() if not x.startswith("library")]
    assert tomllib.loads(saved)["library"] == [str((work / "library").resolve()), str((work / "mylib").resolve())]


def test_a_save_without_base_does_not_replace_a_user_item(client: TestClient) -> None:
    tube = client.get("/api/library/intermediate_tube").json()
    rub = client.get("/api/library/rubber_buffer").json()
    assert client.put("/api/library/mine", json={"kind": tube["kind"], "params": tube["params"], "table": tube["table"]}).status_code == 200
    r = client.put("/api/library/mine", json={"kind": rub["kind"], "params": rub["params"], "table": rub["table"]})
    assert r.status_code == 409 and client.get("/api/library/mine").json()["kind"] == "deformation_tube"


def test_the_gui_refuses_a_poor_fit_as_the_command_does(client: TestClient) -> None:
    # a record whose mass is wrong (25 t for 20.5 t) fits a buffer 235 % off its peak force
    rec = (ROOT / "library" / "rig_records" / "rubber_buffer" / "rubber_buffer_7.0kmh.csv").read_text()
    assert "# mass_t = 20.5" in rec
    files = [("files", ("rec.csv", rec.replace("# mass_t = 20.5", "# mass_t = 25").encode(), "text/csv"))]
    r = client.post("/api/library/fit", data={"kind": "rubber_buffer", "name": "poor"}, files=files)
    assert r.status_code == 422 and "does not reproduce its records" in detail(r)["message"] and detail(r)["poor"], r.text
    assert client.get("/api/library/poor").status_code == 404 and not list((client.app.state.workdir / "library").iterdir())
    r = client.post("/api/library/fit", data={"kind": "rubber_buffer", "name": "poor", "accept_poor_fit": "true"}, files=files)
    assert r.status_code == 200 and r.json()["source"] == "user"
