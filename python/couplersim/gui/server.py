"""The GUI's HTTP server: a FastAPI application serving the page (``static/``) and the JSON
API under ``/api`` that the page uses (documented at ``/openapi.json`` and in docs/gui.md).
Nothing is loaded from the internet: FastAPI's Swagger/ReDoc pages (which come from a CDN)
are switched off."""

from __future__ import annotations

import ipaddress
import json
import re
import threading
from pathlib import Path
from typing import Any, Literal
from urllib.parse import urlsplit

from fastapi import FastAPI, File, Form, Query, Request, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field
from starlette.middleware.trustedhost import TrustedHostMiddleware

from . import postproc
from .library import LibraryStore, parse_csv_text, valid_name
from .runs import RunStore
from .scenarios import (
    BadRequest,
    describe,
    example_path,
    examples,
    from_toml,
    options_for_form,
    to_toml,
    validate_text,
    with_library_line,
    with_user_library,
)

STATIC = Path(__file__).with_name("static")
#: the largest request body (uploads and JSON), bytes
MAX_UPLOAD = 2 * 1024 * 1024
#: result files a run's folder may be asked for (anything else is 404)
RESULT_FILES = {
    "summary.json": "application/json",
    "cars.csv": "text/csv",
    "interfaces.csv": "text/csv",
    "elements.csv": "text/csv",
    "energy.csv": "text/csv",
    "events.csv": "text/csv",
    "scenario.toml": "application/toml",
    "scenario_explicit.toml": "application/toml",
    "model.json": "application/json",
    "report.html": "text/html",
    "report.pdf": "application/pdf",
}
SCENARIO_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


# --------------------------------------------------------------------------- request bodies


class ScenarioBody(BaseModel):
    """A scenario: the form document (consist form as JSON, the keys of the TOML file) or
    the TOML text itself. One of the two."""

    doc: dict[str, Any] | None = Field(None, description="the scenario as a JSON object with the keys of the TOML file (consist form)")
    toml: str | None = Field(None, description="the scenario file's text (either form)")


class RunBody(ScenarioBody):
    label: str | None = Field(None, description="a label for the run list (default: the scenario's title)")


class ItemBody(BaseModel):
    """An edited library item."""

    kind: str | None = Field(None, description="item kind (default: that of the item edited)")
    description: str | None = None
    category: Literal["coupler", "car_body"] | None = None
    params: dict[str, Any] | None = Field(None, description="TOML keys with units, e.g. {\"k_eq_kN_per_mm\": 100}")
    table: dict[str, Any] | None = Field(None, description="curve table: {\"columns\": [\"deflection_mm\", ...], \"rows\": [[...], ...]}")
    structure: dict[str, Any] | None = Field(None, description="assembly members: {\"series\": [...]} or {\"parallel\": [...]}")
    base: str | None = Field(None, description="the item this one starts from (save as a new name)")


# --------------------------------------------------------------------------- middleware


async def _send_json(send: Any, status: int, detail: dict[str, Any], close: bool = False) -> None:
    """Answer a request from a middleware with ``{"detail": detail}`` (as FastAPI's errors)."""
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers + ([(b"connection", b"close")] if close else [])})
    await send({"type": "http.response.body", "body": body})


class BodyLimit:
    """Reject request bodies over ``limit`` bytes with 413 before the application sees them."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        cl = headers.get(b"content-length")
        if cl is not None and cl.isdigit() and int(cl) > self.limit:
            await self._reject(send, int(cl))
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            body = msg.get("body", b"")
            size += len(body)
            if size > self.limit:
                await self._reject(send, size)
                return
            chunks.append(body)
            more = msg.get("more_body", False)
        data = b"".join(chunks)
        sent = False

        async def replay() -> Any:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": data, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _reject(self, send: Any, size: int) -> None:
        await _send_json(send, 413, {"message": f"request too large: {size} bytes (the limit is {self.limit} bytes, {self.limit // 1024} KiB)",
                                     "limit_bytes": self.limit}, close=True)


class SameOrigin:
    """Refuse with 403 a request that changes something (any method but GET, HEAD and
    OPTIONS) sent by a page of another site: a browser names the page's origin in ``Origin``
    (and says ``Sec-Fetch-Site: cross-site``), and a plain HTML form on any web page could
    otherwise post rig records into the user library or queue runs without a CORS preflight.
    Requests without these headers (scripts, curl) are not from a browser page and pass."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope["method"] not in ("GET", "HEAD", "OPTIONS"):
            headers = dict(scope.get("headers") or [])
            origin = headers.get(b"origin", b"").decode("latin-1")
            host = headers.get(b"host", b"").decode("latin-1")
            site = headers.get(b"sec-fetch-site", b"").decode("latin-1")
            foreign = site in ("cross-site", "same-site") or origin == "null" or (origin != "" and urlsplit(origin).netloc != host)
            if foreign:
                await _send_json(send, 403, {"message": f"refused: a {scope['method']} request from another site's page (Origin {origin or '-'}, "
                                             f"Sec-Fetch-Site {site or '-'}); the GUI accepts changes only from its own page"})
                return
        await self.app(scope, receive, send)


# --------------------------------------------------------------------------- the app


def is_loopback(host: str) -> bool:
    if host in ("localhost",):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def create_app(workdir: str | Path, *, workers: int = 1, max_upload: int = MAX_UPLOAD,
               allowed_hosts: list[str] | None = None) -> FastAPI:
    """The GUI application on workspace ``workdir`` (created if missing): ``runs/``,
    ``library/`` (the user library) and ``scenarios/`` (saved scenarios).
    ``allowed_hosts``: Host headers accepted (default: loopback names only, which keeps
    other web pages from reaching the server through DNS rebinding); ``["*"]`` for any."""
    work = Path(workdir).expanduser().resolve()
    (work / "scenarios").mkdir(parents=True, exist_ok=True)
    lib_store = LibraryStore(work / "library")
    runs = RunStore(work / "runs", lib_store.user_dir, workers=workers)
    scen_dir = work / "scenarios"

    app = FastAPI(
        title="couplersim GUI API",
        version=_version(),
        description="The HTTP API of `couplersim gui`: scenarios, the component library, runs and their results. "
        "Every page action goes through it, so runs can be scripted over HTTP. See docs/gui.md.",
        docs_url=None,
        redoc_url=None,
        lifespan=_lifespan(runs),
    )
    app.state.workdir = work
    app.state.runs = runs
    app.state.library = lib_store
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=allowed_hosts or ["127.0.0.1", "localhost", "::1", "[::1]"])
    app.add_middleware(BodyLimit, limit=max_upload)
    app.add_middleware(SameOrigin)

    @app.exception_handler(BadRequest)
    async def _bad(request: Request, exc: BadRequest) -> JSONResponse:
        return JSONResponse(status_code=exc.status, content={"detail": exc.detail})

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        errs = exc.errors()
        parts = []
        for e in errs[:5]:
            loc = ".".join(str(x) for x in e.get("loc", ()) if x != "body")
            parts.append(f"{loc or 'body'}: {e.get('msg')}")
        return JSONResponse(status_code=422, content={"detail": {"message": "invalid request: " + "; ".join(parts),
                                                                 "errors": json.loads(json.dumps(errs, default=str))}})

    def libraries_as_validated(doc: dict[str, Any]) -> dict[str, Any]:
        """``doc`` naming the library folders as they are checked here: the user library first
        (when it holds items), relative folders made absolute (they are relative to the
        workspace here, to the file's own folder for `couplersim run`)."""
        doc = with_user_library(doc, lib_store.user_dir)
        if isinstance(doc.get("library"), list):
            doc = dict(doc, library=[str((work / f).resolve()) if isinstance(f, str) else f for f in doc["library"]])
        return doc

    def scenario_text(body: ScenarioBody) -> tuple[str, str]:
        """The scenario's text as checked (a TOML body as given: its errors name its own
        lines) and as stored (saved or run): naming the library folders as checked here, so
        that `couplersim run` reads the same from the saved file or the run's scenario.toml."""
        if (body.doc is None) == (body.toml is None):
            raise BadRequest(400, "give the scenario as 'doc' (a JSON object) or as 'toml' (text), one of the two")
        if body.doc is not None:
            text = to_toml(libraries_as_validated(body.doc))
            return text, text
        text = body.toml or ""
        doc = from_toml(text)  # syntax check: 400 with the line
        wanted = libraries_as_validated(doc)
        if wanted.get("library") == doc.get("library"):
            return text, text
        return text, with_library_line(text, wanted["library"])

    def checked(body: ScenarioBody) -> tuple[str, Any]:
        """The text to store and the scenario loaded from the text as checked."""
        text, stored = scenario_text(body)
        sc, _ = validate_text(text, lib_store.user_dir, work)
        return stored, sc

    # ------------------------------------------------------------------ page

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html", headers={"Cache-Control": "no-store"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/api/info", tags=["general"], summary="Version, workspace and limits")
    def info() -> dict[str, Any]:
        return {"version": _version(), "workspace": str(work), "max_upload_bytes": max_upload,
                "user_library": str(lib_store.user_dir), "workers": workers}

    # ------------------------------------------------------------------ scenarios

    @app.get("/api/examples", tags=["scenarios"], summary="The shipped example scenarios")
    def list_examples() -> list[dict[str, Any]]:
        return examples()

    @app.get("/api/examples/{example_id:path}", tags=["scenarios"], summary="Open an example: its form document and TOML")
    def get_example(example_id: str) -> dict[str, Any]:
        p = example_path(example_id)
        text = p.read_text(encoding="utf-8")
        doc = from_toml(text, base_dir=p.parent)
        return _opened(doc, text, p.stem)

    def _opened(doc: dict[str, Any], text: str, stem: str) -> dict[str, Any]:
        form = "consist" if ("collision" in doc or "trains" in doc) else "explicit"
        doc.setdefault("name", stem)
        out: dict[str, Any] = {"doc": doc, "toml": text if form == "explicit" else to_toml(doc), "form": form}
        try:
            sc, _ = validate_text(out["toml"], lib_store.user_dir, work)
            out["description"] = describe(sc)
            out["error"] = None
        except BadRequest as e:
            out["description"] = None
            out["error"] = e.detail.get("error", e.detail)
        return out

    @app.post("/api/scenario/upload", tags=["scenarios"], summary="Upload a scenario file (multipart 'file', at most the upload limit)")
    async def upload_scenario(file: UploadFile = File(...)) -> dict[str, Any]:
        data = await file.read()
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise BadRequest(400, f"{file.filename}: not a UTF-8 text file (expected a scenario .toml file)") from None
        try:
            doc = from_toml(text)
        except BadRequest as e:
            raise BadRequest(400, f"{file.filename}: {e}", reason="malformed TOML") from None
        return _opened(doc, text, Path(file.filename or "uploaded").stem)

    @app.get("/api/scenario/options", tags=["scenarios"], summary="What the form's drop-downs offer (car types, couplers, friction curves)")
    def form_options() -> dict[str, Any]:
        return options_for_form(lib_store.library())

    @app.post("/api/scenario/render", tags=["scenarios"], summary="The TOML text of a form document (not checked)")
    def render(body: ScenarioBody) -> dict[str, Any]:
        return {"toml": scenario_text(body)[1]}

    @app.post("/api/scenario/validate", tags=["scenarios"],
              summary="Check a scenario as `couplersim validate` does; 422 with file/key/line/value/expected on error")
    def validate(body: ScenarioBody) -> dict[str, Any]:
        text, sc = checked(body)
        return {"ok": True, "toml": text, "description": describe(sc), "warnings": list(sc.warnings)}

    @app.post("/api/scenario/download", tags=["scenarios"], summary="The scenario as a TOML file (checked first)")
    def download(body: ScenarioBody, filename: str = Query("scenario.toml")) -> Response:
        text, sc = checked(body)
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(filename).name) or "scenario.toml"
        if not name.endswith(".toml"):
            name += ".toml"
        return Response(text, media_type="application/toml", headers={"Content-Disposition": f'attachment; filename="{name}"'})

    @app.get("/api/scenarios", tags=["scenarios"], summary="Scenarios saved in the workspace")
    def list_saved() -> list[dict[str, Any]]:
        return [{"name": p.stem, "file": str(p), "size": p.stat().st_size} for p in sorted(scen_dir.glob("*.toml"))]

    def _saved_path(name: str) -> Path:
        if not SCENARIO_NAME.match(name) or ".." in name:
            raise BadRequest(400, f"invalid scenario name {name!r}: letters, digits, '_', '-', '.' (no '/' or '..')")
        return scen_dir / f"{name}.toml"

    @app.put("/api/scenarios/{name}", tags=["scenarios"], summary="Save a scenario into the workspace (checked first)")
    def save_scenario(name: str, body: ScenarioBody, overwrite: bool = Query(False, description="replace a saved scenario of that name")) -> dict[str, Any]:
        p = _saved_path(name)
        if p.exists() and not overwrite:
            raise BadRequest(409, f"a saved scenario '{name}' exists; save with overwrite to replace it, or choose another name", exists=True)
        text, sc = checked(body)
        tmp = p.with_name(f".{p.name}.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(p)
        return {"name": name, "file": str(p), "toml": text, "description": describe(sc)}

    @app.get("/api/scenarios/{name}", tags=["scenarios"], summary="Open a saved scenario")
    def get_saved(name: str) -> dict[str, Any]:
        p = _saved_path(name)
        if not p.is_file():
            raise BadRequest(404, f"no saved scenario '{name}'", names=[q.stem for q in scen_dir.glob("*.toml")])
        text = p.read_text(encoding="utf-8")
        return _opened(from_toml(text, base_dir=p.parent), text, name)

    @app.get("/api/scenarios/{name}/file", tags=["scenarios"], summary="A saved scenario's TOML file")
    def saved_file(name: str) -> FileResponse:
        p = _saved_path(name)
        if not p.is_file():
            raise BadRequest(404, f"no saved scenario '{name}'")
        return FileResponse(p, media_type="application/toml", filename=p.name)

    # ------------------------------------------------------------------ library

    @app.get("/api/library", tags=["library"], summary="All components (user library first, then the reference library)")
    def library_list() -> list[dict[str, Any]]:
        return lib_store.list()

    @app.get("/api/library/{name}", tags=["library"], summary="One component: parameters, curve table and curves to plot")
    def library_get(name: str) -> dict[str, Any]:
        return lib_store.get(name)

    @app.post("/api/library/{name}/check", tags=["library"],
              summary="Check an edited component with the library's own checks; 422 naming the row and column")
    def library_check(name: str, body: ItemBody) -> dict[str, Any]:
        return lib_store.check(name, body.model_dump(exclude_none=True), base_name=body.base)

    @app.put("/api/library/{name}", tags=["library"], summary="Save a component into the user library (checked first)")
    def library_save(name: str, body: ItemBody,
                     overwrite: bool = Query(False, description="replace a user item of that name other than the one edited (body.base)")) -> dict[str, Any]:
        return lib_store.save(name, body.model_dump(exclude_none=True), base_name=body.base, overwrite=overwrite)

    @app.delete("/api/library/{name}", tags=["library"], summary="Delete a user-library component (the reference library is read-only)")
    def library_delete(name: str) -> dict[str, Any]:
        lib_store.delete(name)
        return {"deleted": name}

    @app.post("/api/library/{name}/import-csv", tags=["library"],
              summary="Import a curve table (CSV, units in the header) into the component's editor; checked, not saved")
    async def library_import(name: str, file: UploadFile = File(...)) -> dict[str, Any]:
        valid_name(name)
        data = await file.read()
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise BadRequest(400, f"{file.filename}: not a UTF-8 CSV file") from None
        table = parse_csv_text(text)
        item = lib_store.get(name)
        res = lib_store.check(name, {"kind": item["kind"], "params": item["params"], "table": table, "description": item["description"]}, base_name=name)
        return {"table": table, "plot": res["plot"]}

    @app.post("/api/library/fit", tags=["library"],
              summary="Fit a component to rig records (CSV, docs/fitting.md) and save it into the user library")
    async def library_fit(kind: str = Form(...), name: str = Form(...), cutoff_hz: float | None = Form(None),
                          accept_poor_fit: bool = Form(False), files: list[UploadFile] = File(...)) -> dict[str, Any]:
        blobs = [(f.filename or "", await f.read()) for f in files]
        import anyio

        return await anyio.to_thread.run_sync(lambda: lib_store.fit(kind, name, blobs, cutoff_hz=cutoff_hz, accept_poor_fit=accept_poor_fit))

    # ------------------------------------------------------------------ runs

    @app.post("/api/runs", tags=["runs"], status_code=202, summary="Queue a run of a scenario (checked first)")
    def run_submit(body: RunBody) -> dict[str, Any]:
        text, sc = checked(body)
        return runs.submit(text, sc, label=body.label)

    @app.get("/api/runs", tags=["runs"], summary="All runs, newest first, with state and progress")
    def run_list() -> list[dict[str, Any]]:
        return runs.list()

    @app.get("/api/runs/{run_id}", tags=["runs"], summary="A run's state: queued, running, done, failed or cancelled; progress 0..1; error")
    def run_get(run_id: str) -> dict[str, Any]:
        return runs.get(run_id)

    @app.post("/api/runs/{run_id}/cancel", tags=["runs"], summary="Cancel a queued or running run")
    def run_cancel(run_id: str) -> dict[str, Any]:
        return runs.cancel(run_id)

    @app.delete("/api/runs/{run_id}", tags=["runs"], summary="Delete a finished run and its folder")
    def run_delete(run_id: str) -> dict[str, Any]:
        runs.delete(run_id)
        return {"deleted": run_id}

    @app.get("/api/runs/{run_id}/results", tags=["results"], summary="Summary, energy and assessment tables, events")
    def run_results(run_id: str) -> dict[str, Any]:
        return postproc.results(runs.results(run_id))

    @app.get("/api/runs/{run_id}/series", tags=["results"], summary="Car speeds, energy balance and interface forces over time (decimated)")
    def run_series(run_id: str, max_points: int = Query(postproc.MAX_POINTS, ge=10, le=20000)) -> dict[str, Any]:
        return postproc.series(runs.results(run_id), max_points=max_points)

    @app.get("/api/runs/{run_id}/force-stroke", tags=["results"], summary="Force–stroke of one interface with its elements' characteristics")
    def run_force_stroke(run_id: str, interface: str = Query(...), max_points: int = Query(postproc.MAX_POINTS, ge=10, le=20000)) -> dict[str, Any]:
        return postproc.force_stroke(runs.results(run_id), interface, max_points=max_points)

    @app.get("/api/runs/{run_id}/files", tags=["results"], summary="The files of a run that can be downloaded")
    def run_files(run_id: str) -> list[dict[str, Any]]:
        folder = runs.results(run_id)
        return [{"name": n, "exists": (folder / n).is_file(), "on_demand": n.startswith("report.")} for n in RESULT_FILES]

    @app.get("/api/runs/{run_id}/files/{name}", tags=["results"],
             summary="Download a result file by name (allow-list); report.html/.pdf are written on first request")
    def run_file(run_id: str, name: str) -> FileResponse:
        if name not in RESULT_FILES:
            raise BadRequest(404, f"no file '{name}' in a run (files: {', '.join(RESULT_FILES)})", names=list(RESULT_FILES))
        folder = runs.results(run_id)
        path = (folder / name).resolve()
        if not path.is_relative_to(folder.resolve()):  # pragma: no cover - the allow-list has plain names
            raise BadRequest(400, "path outside the run folder")
        if name.startswith("report.") and not path.is_file():
            with runs.report_lock(run_id):
                if not path.is_file():
                    from ..report import report_folder

                    report_folder(folder)
        if not path.is_file():
            raise BadRequest(404, f"run {run_id} has no {name}")
        return FileResponse(path, media_type=RESULT_FILES[name], filename=f"{run_id}_{name}" if not name.startswith("report.") else name)

    @app.get("/api/compare", tags=["results"], summary="Compare two finished runs: figures and differences (b − a), overlays")
    def run_compare(a: str = Query(...), b: str = Query(...)) -> dict[str, Any]:
        la, lb = runs.get(a)["label"], runs.get(b)["label"]
        if la == lb:
            la, lb = f"{la} ({a})", f"{lb} ({b})"
        return postproc.compare([(la, runs.results(a)), (lb, runs.results(b))])

    return app


def _lifespan(runs: RunStore) -> Any:
    from contextlib import asynccontextmanager

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> Any:
        yield
        runs.stop()

    return lifespan


def _version() -> str:
    try:
        from .. import __version__

        return str(__version__)
    except Exception:  # pragma: no cover
        return "unknown"


def serve(workdir: str | Path, *, host: str = "127.0.0.1", port: int = 8765, open_browser: bool = True,
          allow_remote: bool = False, workers: int = 1, log_level: str = "warning") -> None:
    """Run the GUI server until interrupted (Ctrl-C)."""
    import uvicorn

    if not is_loopback(host) and not allow_remote:
        raise BadRequest(400, f"--host {host} is not a loopback address; the GUI listens on 127.0.0.1 only unless --allow-remote is given")
    app = create_app(workdir, workers=workers, allowed_hosts=None if is_loopback(host) else ["*"])
    server = uvicorn.Server(uvicorn.Config(app, host=host, port=port, log_level=log_level))
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    url = f"http://{shown if ':' not in shown else '[' + shown + ']'}:{port}/"

    def announce() -> None:
        import time
        import webbrowser

        while not server.started:
            if server.should_exit:
                return
            time.sleep(0.05)
        print(f"couplersim gui: serving {url} (workspace {app.state.workdir}); Ctrl-C stops", flush=True)
        if open_browser:
            webbrowser.open(url)

    threading.Thread(target=announce, daemon=True).start()
    server.run()
