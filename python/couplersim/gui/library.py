"""The component library in the GUI: browse items with their characteristic curves, edit a
curve table or the parameters (checked by the library reader's own checks, the error naming
the row and column), save edited items into the workspace's user library (searched before
the reference library; ``library/reference`` is never written), import curve tables and rig
records (CSV)."""

from __future__ import annotations

import csv
import datetime as _dt
import io
import math
import os
import re
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from ..plots import characteristic
from ..scenario import Library, ScenarioError, reference_library_path
from ..scenario._library import CSV_TABLES, ELEMENT_ITEM_KINDS
from ..scenario._toml import dumps_toml
from .scenarios import BadRequest, error_detail

NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")
META_KEYS = ("kind", "description", "provenance", "category")
#: the columns the GUI's table shows for each kind with a curve (used for items whose curve
#: is given inline rather than as a CSV file: their values are shown in these units)
DEFAULT_COLUMNS: dict[str, list[str]] = {
    "rubber_buffer": ["deflection_mm", "loading_kN", "unloading_kN"],
    "hydraulic_buffer": ["stroke_mm", "velocity_mps", "force_kN"],
    "deformation_tube": ["stroke_mm", "force_kN"],
    "car_body": ["crush_mm", "force_kN"],
    "friction": ["speed_kmh", "mu"],
}
#: inline curve keys of each kind (as in the TOML), left out of the parameters
INLINE_KEYS: dict[str, tuple[str, ...]] = {
    "rubber_buffer": ("deflection", "loading", "unloading"),
    "hydraulic_buffer": ("stroke", "velocity", "force"),
    "deformation_tube": ("plateau_stroke", "plateau_force"),
    "car_body": ("crush", "force"),
    "friction": ("speed", "mu"),
}


def valid_name(name: str) -> str:
    if not isinstance(name, str) or not NAME_RE.match(name) or ".." in name:
        raise BadRequest(400, f"invalid item name {name!r}: use letters, digits, '_', '-' and '.' (at most 64 characters, no '/' or '..')",
                         key="name", value=name)
    return name


def _is_inline_key(kind: str, key: str) -> bool:
    return any(key == b or key.startswith(b + "_") for b in INLINE_KEYS.get(kind, ()))


def _read_csv_table(path: Path) -> dict[str, Any]:
    """A curve CSV as the editor's table: header (with units) and rows of numbers (notes and
    blank lines dropped)."""
    text = path.read_text(encoding="utf-8-sig")
    return parse_csv_text(text)


def parse_csv_text(text: str) -> dict[str, Any]:
    """``{"columns": [...], "rows": [[...], ...], "notes": [...]}`` of a CSV text (cells that
    are not numbers stay strings, so the check can name them)."""
    columns: list[str] | None = None
    rows: list[list[Any]] = []
    notes: list[str] = []
    for line in io.StringIO(text):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            notes.append(s)
            continue
        cells = [c.strip() for c in next(csv.reader([line]))]
        if columns is None:
            columns = cells
            continue
        row: list[Any] = []
        for c in cells:
            try:
                row.append(float(c))
            except ValueError:
                row.append(c)
        rows.append(row)
    if columns is None:
        raise BadRequest(422, "the CSV has no header row: expected a header naming the columns with units, e.g. deflection_mm,loading_kN,unloading_kN")
    return {"columns": columns, "rows": rows, "notes": notes}


def _check_table(table: dict[str, Any]) -> None:
    """A curve table of the editor: a list of column names and rows of as many finite
    numbers (422 naming the row and column otherwise)."""
    cols, rows = table.get("columns"), table.get("rows")
    if not (isinstance(cols, list) and isinstance(rows, list)):
        raise BadRequest(422, "table: expected {\"columns\": [names], \"rows\": [[numbers], ...]}")
    for i, r in enumerate(rows):
        if not (isinstance(r, list) and len(r) == len(cols)):
            raise BadRequest(422, f"table row {i + 1}: expected a list of {len(cols)} numbers ({', '.join(map(str, cols))}), got {r!r}",
                             table_row=i)
        for j, v in enumerate(r):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise BadRequest(422, f"table row {i + 1}, column {cols[j]}: {v!r} is not a finite number", table_row=i, table_column=j)


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return repr(v) if v != int(v) or abs(v) >= 1e16 else str(int(v))
    return str(v)


def _csv_text(columns: list[str], rows: list[list[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(v) for v in r])
    return buf.getvalue()


def _toml_text(doc: dict[str, Any]) -> str:
    return dumps_toml(doc)


# --------------------------------------------------------------------------- curves for plots


def _arr(x: Any) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


def element_curves(el_dict: dict[str, Any]) -> list[dict[str, Any]]:
    """Plot curves of one element (``{"name", "model"}``, SI): force (kN) over deflection (mm);
    every velocity row of a hydraulic map."""
    m = el_dict.get("model", {})
    if m.get("kind") == "hydraulic_buffer":
        s = np.asarray(m["stroke"]) * 1e3
        return [{"label": f"{el_dict.get('name')}: {v:.3g} m/s", "x": _arr(s), "y": _arr(np.asarray(m["force"][j]) * 1e-3), "velocity_mps": float(v)}
                for j, v in enumerate(m["velocity"])]
    return [{"label": c.label, "x": _arr(c.x_mm), "y": _arr(c.f_kN), "dash": c.style == ":"} for c in characteristic(el_dict, x_max_mm=100.0)]


def _leaf_dicts(node_dict: dict[str, Any]) -> list[dict[str, Any]]:
    if "element" in node_dict:
        return [node_dict["element"]]
    out = []
    for k in ("series", "parallel"):
        for m in node_dict.get(k, []) or []:
            out += _leaf_dicts(m)
    return out


def plot_of(lib: Library, name: str, kind: str) -> dict[str, Any]:
    """``{"x_label", "y_label", "curves": [...], "members": [...]}`` for item ``name``."""
    if kind == "friction":
        f = lib.friction(name)
        return {"x_label": "sliding speed, km/h", "y_label": "friction coefficient μ",
                "curves": [{"label": f"{name}: μ", "x": _arr(np.asarray(f.speed) * 3.6), "y": _arr(f.mu)}]}
    if kind == "car":
        ct = lib.car(name)
        out: dict[str, Any] = {"x_label": "crush, mm", "y_label": "force, kN", "curves": [], "mass_t": ct.mass / 1e3, "body_end": ct.body_end}
        if ct.body_end:
            out["curves"] = element_curves(lib.node(ct.body_end).to_dict()["element"])
        return out
    node = lib.node(name)
    d = node.to_dict()
    leaves = _leaf_dicts(d)
    curves = []
    for leaf in leaves:
        curves += element_curves(leaf)
    xl = {"car_body": "crush, mm", "hydraulic_buffer": "stroke, mm", "deformation_tube": "stroke, mm"}.get(kind, "deflection, mm")
    return {"x_label": xl, "y_label": "force, kN", "curves": curves,
            "members": [{"name": l["name"], "kind": l["model"]["kind"], "category": l.get("category")} for l in leaves]}


# --------------------------------------------------------------------------- the store


class LibraryStore:
    """The user library folder of a GUI workspace and the library it forms with the
    reference library (user items first)."""

    def __init__(self, user_dir: Path) -> None:
        self.user_dir = Path(user_dir)
        self.user_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()

    def library(self) -> Library:
        return Library([self.user_dir])

    def source_of(self, path: Path) -> str:
        p = path.resolve()
        if p.is_relative_to(self.user_dir.resolve()):
            return "user"
        if p.is_relative_to(reference_library_path().resolve()):
            return "reference"
        return "environment"

    def list(self) -> list[dict[str, Any]]:
        lib = self.library()
        ref = Library([], env=False)
        out = []
        for name in lib.names():
            f = lib.file(name)
            entry: dict[str, Any] = {"name": name, "kind": lib.kind(name), "source": self.source_of(f)}
            try:
                doc = lib.item(name)
                entry["description"] = doc.get("description", "")
                prov = doc.get("provenance") or {}
                entry["reconstructed"] = prov.get("reconstructed")
            except ScenarioError as e:
                entry["error"] = str(e)
            entry["shadows_reference"] = entry["source"] == "user" and name in ref
            out.append(entry)
        return out

    def get(self, name: str) -> dict[str, Any]:
        valid_name(name)
        lib = self.library()
        if name not in lib:
            raise BadRequest(404, f"unknown component '{name}'", names=lib.names())
        try:
            doc = lib.item(name)
            kind = str(doc.get("kind"))
            plot = plot_of(lib, name, kind)
        except ScenarioError as e:
            raise BadRequest(422, str(e), error=error_detail(e)) from None
        file = lib.file(name)
        table = None
        csv_key = CSV_TABLES.get(kind, (None,))[0]
        if csv_key and isinstance(doc.get(csv_key), str):
            table = _read_csv_table((file.parent / doc[csv_key]).resolve())
        elif kind in DEFAULT_COLUMNS:
            table = self._table_from_model(lib, name, kind)
        params = {k: v for k, v in doc.items() if k not in META_KEYS and k != csv_key and not _is_inline_key(kind, k)}
        if kind == "assembly":
            params = {k: v for k, v in params.items() if k not in ("series", "parallel")}
        return {
            "name": name,
            "kind": kind,
            "description": doc.get("description", ""),
            "category": doc.get("category"),
            "provenance": doc.get("provenance"),
            "source": self.source_of(file),
            "editable_curve": table is not None,
            "params": params,
            "structure": {k: doc[k] for k in ("series", "parallel") if k in doc},
            "table": table,
            "plot": plot,
        }

    def _table_from_model(self, lib: Library, name: str, kind: str) -> dict[str, Any]:
        cols = DEFAULT_COLUMNS[kind]
        if kind == "friction":
            f = lib.friction(name)
            rows = [[s * 3.6, m] for s, m in zip(f.speed, f.mu)]
        else:
            m = lib.node(name).to_dict()["element"]["model"]
            if kind == "rubber_buffer":
                rows = [[d * 1e3, lo / 1e3, un / 1e3] for d, lo, un in zip(m["deflection"], m["loading"], m["unloading"])]
            elif kind == "hydraulic_buffer":
                rows = [[s * 1e3, v, m["force"][j][i] / 1e3] for j, v in enumerate(m["velocity"]) for i, s in enumerate(m["stroke"])]
            elif kind == "deformation_tube":
                rows = [[s * 1e3, f / 1e3] for s, f in zip(m["plateau_stroke"], m["plateau_force"])]
            else:
                rows = [[c * 1e3, f / 1e3] for c, f in zip(m["crush"], m["force"])]
        return {"columns": cols, "rows": [[round(float(v), 12) for v in r] for r in rows], "notes": []}

    # ------------------------------------------------------------------ check and save

    def _item_doc(self, name: str, kind: str, body: dict[str, Any], base: dict[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any] | None]:
        params = body.get("params")
        if params is None:
            params = (base or {}).get("params", {})
        if not isinstance(params, dict):
            raise BadRequest(400, "params must be an object of TOML keys and values", key="params")
        table = body.get("table", (base or {}).get("table"))
        doc: dict[str, Any] = {"kind": kind, "description": body.get("description", (base or {}).get("description")) or None}
        cat = body.get("category", (base or {}).get("category"))
        if cat:
            doc["category"] = cat
        csv_key = CSV_TABLES.get(kind, (None,))[0]
        for k, v in params.items():
            if not isinstance(k, str) or k in META_KEYS or (csv_key and k == csv_key):
                raise BadRequest(400, f"parameter key {k!r} is not allowed here", key=k)
            doc[k] = v
        if kind == "assembly":
            doc.update((base or {}).get("structure", {}))
            doc.update(body.get("structure") or {})
        if csv_key and table is not None:
            if not isinstance(table, dict) or not isinstance(table.get("columns"), list) or not isinstance(table.get("rows"), list):
                raise BadRequest(400, "table must be {\"columns\": [...], \"rows\": [[...], ...]}", key="table")
            if len(table["rows"]) > 100_000:
                raise BadRequest(413, "the table has more than 100000 rows")
            doc[csv_key] = f"{name}.csv"
        prov = dict((base or {}).get("provenance") or {})
        stamp = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
        src = (base or {}).get("name", name)
        note = f"edited in couplersim gui on {stamp}" + (f" from '{src}' ({(base or {}).get('source')} library)" if base else "")
        prov["notes"] = (str(prov["notes"]) + "\n" + note) if prov.get("notes") else note
        if "reconstructed" not in prov:
            prov["reconstructed"] = False
        doc["provenance"] = prov
        return doc, table

    def _write(self, folder: Path, name: str, doc: dict[str, Any], table: dict[str, Any] | None) -> list[Path]:
        files = [folder / f"{name}.toml"]
        files[0].write_text(_toml_text(doc), encoding="utf-8")
        if table is not None:
            files.append(folder / f"{name}.csv")
            files[1].write_text(_csv_text([str(c) for c in table["columns"]], table["rows"]), encoding="utf-8")
        return files

    def check(self, name: str, body: dict[str, Any], *, base_name: str | None = None) -> dict[str, Any]:
        """Check the edited item ``name`` (``body``: kind, params, table, description) with the
        library reader; returns the plot of the edited item. Nothing is saved."""
        doc, table, tmp = self._stage(name, body, base_name)
        try:
            return self._check_staged(tmp, name, doc, table)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _stage(self, name: str, body: dict[str, Any], base_name: str | None) -> tuple[dict[str, Any], dict[str, Any] | None, Path]:
        valid_name(name)
        if not isinstance(body, dict):
            raise BadRequest(400, "the request body must be a JSON object")
        base = None
        bname = base_name or name
        lib = self.library()
        if bname in lib:
            base = self.get(bname)
        kind = body.get("kind") or (base or {}).get("kind")
        if kind not in ELEMENT_ITEM_KINDS + ("assembly", "car", "friction"):
            raise BadRequest(422, f"kind = {kind!r}: unknown component kind", key="kind",
                             names=list(ELEMENT_ITEM_KINDS + ("assembly", "car", "friction")))
        doc, table = self._item_doc(name, str(kind), body, base)
        if table is not None:
            _check_table(table)
        tmp = Path(tempfile.mkdtemp(prefix=".check-", dir=self.user_dir))
        try:
            self._write(tmp, name, doc, table)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return doc, table, tmp

    def _check_staged(self, tmp: Path, name: str, doc: dict[str, Any], table: dict[str, Any] | None) -> dict[str, Any]:
        lib = Library([tmp, self.user_dir])
        kind = doc["kind"]
        try:
            if kind == "friction":
                lib.friction(name)
            elif kind == "car":
                lib.car(name)
            else:
                lib.node(name)
            plot = plot_of(lib, name, kind)
        except ScenarioError as e:
            d = error_detail(e)
            d["field"] = None
            if e.file and e.file.endswith(".csv") and table is not None:
                d["table_row"] = (e.row - 1) if e.row else None
                cols = [str(c) for c in table["columns"]]
                d["table_column"] = cols.index(e.key) if e.key in cols else None
            elif e.key:
                d["field"] = e.key.split(".")[0].split("[")[0]
            d["message"] = str(e).replace(str(tmp) + os.sep, "")
            raise BadRequest(422, d["message"], error=d) from None
        return {"ok": True, "plot": plot}

    def save(self, name: str, body: dict[str, Any], *, base_name: str | None = None, overwrite: bool = False) -> dict[str, Any]:
        """Check, then write ``name`` into the user library (TOML + CSV), atomically. A user
        item of that name is replaced only when it is the one edited (``base_name`` is
        ``name``; not given, it is not) or with ``overwrite`` (else 409)."""
        with self._lock:
            if (self.user_dir / f"{name}.toml").is_file() and base_name != name and not overwrite:
                raise BadRequest(409, f"the user library already has an item '{name}'; save with overwrite to replace it, or choose another name",
                                 exists=True)
            doc, table, tmp = self._stage(name, body, base_name)
            try:
                self._check_staged(tmp, name, doc, table)
                for f in sorted(tmp.iterdir()):
                    os.replace(f, self.user_dir / f.name)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        return self.get(name)

    def delete(self, name: str) -> None:
        valid_name(name)
        f = self.user_dir / f"{name}.toml"
        if not f.is_file():
            lib = self.library()
            if name in lib:
                raise BadRequest(403, f"'{name}' is in the {self.source_of(lib.file(name))} library, which the GUI does not change; only user items can be deleted")
            raise BadRequest(404, f"unknown component '{name}'", names=lib.names())
        csvf = self.user_dir / f"{name}.csv"
        f.unlink()
        if csvf.is_file():
            csvf.unlink()

    # ------------------------------------------------------------------ rig records

    def fit(self, kind: str, name: str, files: list[tuple[str, bytes]], *, cutoff_hz: float | None = None,
            accept_poor_fit: bool = False) -> dict[str, Any]:
        """Fit a component of ``kind`` to rig records (CSV files, docs/fitting.md) and save it
        into the user library as ``name``; a fit that does not reproduce its records is refused
        (as by ``couplersim fit``) unless ``accept_poor_fit``."""
        from .. import fit as fitmod

        valid_name(name)
        if kind not in fitmod.KINDS:
            raise BadRequest(422, f"kind = {kind!r}: not a kind that can be fitted", key="kind", names=list(fitmod.KINDS))
        if not files:
            raise BadRequest(422, "no rig record files were given", key="files")
        if (self.user_dir / f"{name}.toml").exists():
            raise BadRequest(409, f"the user library already has an item '{name}'; choose another name or delete it first", key="name")
        with tempfile.TemporaryDirectory(prefix=".fit-", dir=self.user_dir) as td:
            paths = []
            for i, (fname, data) in enumerate(files):
                stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(fname or f"record{i}.csv").name) or f"record{i}.csv"
                p = Path(td) / f"{i:02d}_{stem}"
                p.write_bytes(data)
                paths.append(p)
            try:
                recs = fitmod.read_records(paths)
                opts = {} if cutoff_hz is None else {"cutoff_hz": cutoff_hz}
                f = fitmod.fit(kind, recs, **opts)
                v = fitmod.validate_fit(f)
                poor = v.poor()
                if poor and not accept_poor_fit:
                    raise BadRequest(422, v.poor_message() + "; nothing was saved", fit_report=v.table(),
                                     poor={k: d if math.isfinite(d) else None for k, d in poor.items()})
                out = Path(td) / "out" / f"{name}.toml"
                fitmod.write_component(f, out, validation=v)
            except ScenarioError as e:
                d = error_detail(e)
                d["message"] = str(e).replace(td + os.sep, "")
                raise BadRequest(422, d["message"], error=d) from None
            with self._lock:
                for p in sorted(out.parent.iterdir()):
                    if p.suffix in (".toml", ".csv"):
                        os.replace(p, self.user_dir / p.name)
            table = v.table() if hasattr(v, "table") else ""
        item = self.get(name)
        item["fit_report"] = str(table)
        return item
