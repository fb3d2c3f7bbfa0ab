"""Runs of the GUI: a folder per run in the workspace (``runs/<id>/``: ``scenario.toml``,
``submitted_scenario.json``, the scenario as checked when it was queued; ``status.json``,
``results/`` written by :func:`couplersim.results.write_results`) and a
queue worked off in order by worker threads (one by default). Cancelling goes through the
simulation's progress callback. Runs are read back from disk when the server starts, so a
page reload or a server restart keeps them."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import queue
import re
import secrets
import shutil
import threading
import time
import traceback
from pathlib import Path
from typing import Any

from .._io import write_text_atomic
from .scenarios import BadRequest

RUN_ID_RE = re.compile(r"^[0-9]{8}-[0-9]{6}-[0-9a-f]{6}$")
STATES = ("queued", "running", "done", "failed", "cancelled")
FINAL = ("done", "failed", "cancelled")


SUBMITTED = "submitted_scenario.json"


def _scenario_json(sc: Any) -> str:
    """A validated scenario as JSON: its model and every other field but its source text
    (the run folder's ``scenario.toml``)."""
    fields = {f.name: getattr(sc, f.name) for f in dataclasses.fields(sc) if f.name not in ("model", "source")}
    return json.dumps({"model": json.loads(sc.model.to_json()), **fields}, indent=1)


def _scenario_from_json(text: str, source: str) -> Any:
    """The scenario :func:`_scenario_json` wrote, with ``source`` as its text."""
    import couplersim
    from ..scenario import Scenario

    doc = json.loads(text)
    model = couplersim.TrainModel.from_json(json.dumps(doc.pop("model")))
    return Scenario(model=model, source=source, **doc)


def _now() -> str:
    return _dt.datetime.now().astimezone().isoformat(timespec="seconds")


def _write_json(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, allow_nan=False, default=str))


class RunStore:
    """The runs of a workspace and the queue that runs them."""

    def __init__(self, runs_dir: Path, library_dir: Path, *, workers: int = 1) -> None:
        self.dir = Path(runs_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.library_dir = Path(library_dir)
        self._lock = threading.RLock()
        self._status: dict[str, dict[str, Any]] = {}
        self._cancel: set[str] = set()
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._report_locks: dict[str, threading.Lock] = {}
        self._load_existing()
        self._workers = [threading.Thread(target=self._work, name=f"couplersim-gui-run-{i}", daemon=True) for i in range(max(1, workers))]
        for w in self._workers:
            w.start()

    # ------------------------------------------------------------------ disk

    def _load_existing(self) -> None:
        requeue = []
        for d in sorted(self.dir.iterdir()):
            if not (d.is_dir() and RUN_ID_RE.match(d.name)):
                continue
            try:
                st = json.loads((d / "status.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if st.get("state") == "running":  # the server stopped during the run
                st.update(state="failed", error="interrupted: the server stopped while this run was running", finished=_now())
                _write_json(d / "status.json", st)
            elif st.get("state") == "queued":
                requeue.append(d.name)
            self._status[d.name] = st
        for rid in requeue:
            self._queue.put(rid)

    def folder(self, run_id: str) -> Path:
        """The folder of run ``run_id`` (404 for an unknown or malformed id)."""
        if not isinstance(run_id, str) or not RUN_ID_RE.match(run_id):
            raise BadRequest(404, f"unknown run '{run_id}'")
        with self._lock:
            if run_id not in self._status:
                raise BadRequest(404, f"unknown run '{run_id}'")
        return self.dir / run_id

    def results(self, run_id: str) -> Path:
        st = self.get(run_id)
        if st["state"] != "done":
            raise BadRequest(409, f"run {run_id} has no results (it is {st['state']})", state=st["state"])
        return self.folder(run_id) / "results"

    def _save(self, run_id: str) -> None:
        _write_json(self.dir / run_id / "status.json", self._status[run_id])

    def _update(self, run_id: str, **kw: Any) -> dict[str, Any]:
        with self._lock:
            self._status[run_id].update(kw)
            self._save(run_id)
            return dict(self._status[run_id])

    # ------------------------------------------------------------------ API

    def submit(self, toml_text: str, scenario: Any, *, label: str | None = None, options: dict[str, Any] | None = None) -> dict[str, Any]:
        """Queue a run of ``toml_text`` (already validated into ``scenario``)."""
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        with self._lock:
            while True:
                rid = f"{stamp}-{secrets.token_hex(3)}"
                if rid not in self._status:
                    break
            d = self.dir / rid
            d.mkdir()
            (d / "scenario.toml").write_text(toml_text, encoding="utf-8")
            # the scenario as validated now: a queued run must not pick up library edits (or
            # deletions) made before it starts
            (d / SUBMITTED).write_text(_scenario_json(scenario), encoding="utf-8")
            opts = dict(getattr(scenario, "options", None) or {})
            opts.update(options or {})
            st = {
                "id": rid,
                "label": label or scenario.title or scenario.name,
                "name": scenario.name,
                "title": scenario.title,
                "state": "queued",
                "progress": 0.0,
                "t_s": 0.0,
                "t_end_s": float(opts.get("t_end", 1.0)),
                "options": {k: v for k, v in opts.items() if isinstance(v, (int, float, str, bool, type(None)))},
                "created": _now(),
                "started": None,
                "finished": None,
                "wall_time_s": None,
                "error": None,
                "error_kind": None,
                "warnings": list(scenario.warnings),
                "energy_kJ": None,
            }
            self._status[rid] = st
            self._save(rid)
        self._queue.put(rid)
        return dict(st)

    def list(self) -> list[dict[str, Any]]:
        with self._lock:
            return [dict(s) for _, s in sorted(self._status.items(), reverse=True)]

    def get(self, run_id: str) -> dict[str, Any]:
        self.folder(run_id)
        with self._lock:
            return dict(self._status[run_id])

    def cancel(self, run_id: str) -> dict[str, Any]:
        st = self.get(run_id)
        if st["state"] in FINAL:
            raise BadRequest(409, f"run {run_id} is already {st['state']}", state=st["state"])
        with self._lock:
            self._cancel.add(run_id)
            if self._status[run_id]["state"] == "queued":
                return self._update(run_id, state="cancelled", finished=_now(), error="cancelled before it started")
        return self.get(run_id)

    def delete(self, run_id: str) -> None:
        st = self.get(run_id)
        if st["state"] not in FINAL:
            raise BadRequest(409, f"run {run_id} is {st['state']}; cancel it first", state=st["state"])
        with self._lock:
            del self._status[run_id]
        shutil.rmtree(self.dir / run_id, ignore_errors=True)

    def report_lock(self, run_id: str) -> threading.Lock:
        with self._lock:
            return self._report_locks.setdefault(run_id, threading.Lock())

    def wait(self, run_id: str, timeout: float = 60.0) -> dict[str, Any]:
        """Block until run ``run_id`` is final (for scripts and tests)."""
        t0 = time.monotonic()
        while True:
            st = self.get(run_id)
            if st["state"] in FINAL or time.monotonic() - t0 > timeout:
                return st
            time.sleep(0.05)

    def stop(self) -> None:
        for _ in self._workers:
            self._queue.put(None)

    # ------------------------------------------------------------------ the worker

    def _work(self) -> None:
        while True:
            rid = self._queue.get()
            if rid is None:
                return
            with self._lock:
                st = self._status.get(rid)
                if st is None or st["state"] != "queued" or rid in self._cancel:
                    continue
                self._update(rid, state="running", started=_now())
            try:
                self._run(rid)
            except BaseException as e:  # never let a run take the worker (or the server) down
                with self._lock:
                    if rid in self._status:
                        self._update(rid, state="failed", finished=_now(), error=f"{type(e).__name__}: {e}",
                                     error_kind=type(e).__name__, traceback=traceback.format_exc(limit=8))

    def _run(self, rid: str) -> None:
        import couplersim
        from ..results import write_results
        from ..scenario import loads

        d = self.dir / rid
        t0 = time.monotonic()
        text = (d / "scenario.toml").read_text(encoding="utf-8")
        if (d / SUBMITTED).is_file():
            sc = _scenario_from_json((d / SUBMITTED).read_text(encoding="utf-8"), text)
        else:
            # (a run queued by an older version, which kept the scenario's text and its model)
            sc = loads(text, file=d / "scenario.toml", base_dir=self.dir.parent, library=[self.library_dir])
            if (d / "submitted_model.json").is_file():
                sc = dataclasses.replace(sc, model=couplersim.TrainModel.from_json((d / "submitted_model.json").read_text(encoding="utf-8")))
        opts = dict(sc.options)
        with self._lock:
            opts.update({k: v for k, v in self._status[rid].get("options", {}).items() if k in ("solver", "t_end", "dt", "output_dt", "rtol", "atol")})
        t_end = float(opts.get("t_end", 1.0))
        last = [0.0]

        def progress(t: float) -> bool:
            if rid in self._cancel:
                return False
            now = time.monotonic()
            if now - last[0] > 0.2:
                last[0] = now
                with self._lock:
                    self._status[rid].update(t_s=float(t), progress=min(1.0, float(t) / t_end) if t_end > 0 else 0.0)
            return True

        try:
            result = couplersim.simulate(sc.model, **opts, progress=progress)
        except couplersim.Cancelled as e:
            self._update(rid, state="cancelled", finished=_now(), wall_time_s=time.monotonic() - t0,
                         error=f"cancelled at t = {getattr(e, 'time_s', None) or 0:.4g} s", error_kind="Cancelled")
            return
        except couplersim.CouplerSimError as e:
            self._update(rid, state="failed", finished=_now(), wall_time_s=time.monotonic() - t0,
                         error=str(e), error_kind=type(e).__name__)
            return
        with self._lock:
            self._status[rid].update(progress=1.0, t_s=t_end, phase="writing results")
        write_results(result, sc, d / "results", report=False)
        summary = json.loads((d / "results" / "summary.json").read_text(encoding="utf-8"))
        self._update(rid, state="done", finished=_now(), wall_time_s=time.monotonic() - t0, phase=None,
                     energy_kJ=summary.get("energy_kJ"))
