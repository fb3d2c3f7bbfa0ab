"""Scenarios in the GUI: the form's JSON document (the consist form of a scenario file, as a
dict), its TOML text, and validation through :func:`couplersim.scenario.loads` — the same
reader the command line uses, so what the GUI accepts, ``couplersim run`` accepts."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

from ..scenario import Library, ScenarioError, loads, reference_library_path
from ..scenario._errors import format_value
from ..scenario._toml import dumps_toml

#: the shipped example folders (relative to the repository), shown under "open an example"
EXAMPLE_FOLDERS = ("scenarios/paper", "scenarios/examples", "scenarios/rig")

#: the order keys are written in (the rest follow)
_TOP_ORDER = ("schema_version", "name", "title", "description", "library", "gravity_mps2", "collision", "trains", "solver")


class BadRequest(Exception):
    """A request the GUI cannot act on: ``status`` (4xx) and a JSON-able ``detail``."""

    def __init__(self, status: int, message: str, **extra: Any) -> None:
        super().__init__(message)
        self.status = status
        self.detail = {"message": message, **extra}


def repo_root() -> Path:
    return reference_library_path().parents[1]


def examples() -> list[dict[str, Any]]:
    """The shipped example scenarios: ``id`` (path relative to the repository), name, title."""
    root = repo_root()
    out = []
    for folder in EXAMPLE_FOLDERS:
        for p in sorted((root / folder).glob("*.toml")):
            title = ""
            try:
                doc = tomllib.loads(p.read_text(encoding="utf-8"))
                title = str(doc.get("title", ""))
            except (OSError, tomllib.TOMLDecodeError):
                continue
            out.append({"id": p.relative_to(root).as_posix(), "name": p.stem, "title": title, "folder": folder})
    return out


def example_path(example_id: str) -> Path:
    """The file of example ``example_id``; only the listed examples (no other path)."""
    known = {e["id"] for e in examples()}
    if example_id not in known:
        raise BadRequest(404, f"unknown example '{example_id}'", names=sorted(known))
    return repo_root() / example_id


# --------------------------------------------------------------------------- TOML text


def to_toml(doc: dict[str, Any]) -> str:
    """The scenario file text of the form document ``doc`` (nested dicts become tables, the
    trains an array of tables, cars a list of names or inline tables)."""
    if not isinstance(doc, dict):
        raise BadRequest(400, "the scenario document must be a JSON object")
    ordered = {k: doc[k] for k in _TOP_ORDER if k in doc}
    ordered.update({k: v for k, v in doc.items() if k not in ordered})
    try:
        return dumps_toml(_clean(ordered), header_comment="written by couplersim gui; `couplersim run` reads this file unchanged")
    except TypeError as e:
        raise BadRequest(400, str(e)) from None


def _clean(v: Any) -> Any:
    """Drop None and empty strings (a form field left blank means 'not given')."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items() if x is not None and x != ""}
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return v


def from_toml(text: str, base_dir: Path | None = None) -> dict[str, Any]:
    """The form document of a scenario text (its TOML as a dict). Library folders are made
    absolute (relative to ``base_dir``). Raises :class:`BadRequest` on a syntax error."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise BadRequest(400, f"malformed TOML: {e}", reason="malformed TOML") from None
    if base_dir is not None and isinstance(doc.get("library"), list):
        doc["library"] = [str((base_dir / f).resolve()) if isinstance(f, str) else f for f in doc["library"]]
    return doc


# --------------------------------------------------------------------------- validation


def error_detail(e: ScenarioError, *, scenario_file: str | None = None) -> dict[str, Any]:
    """The JSON of a ScenarioError: the message and its parts; ``field`` is the key when the
    error is in the scenario itself (not in a library file), so the page can show it next to
    the form field of that key."""
    in_scenario = e.file is None or (scenario_file is not None and e.file == scenario_file)
    return {
        "message": str(e),
        "file": e.file,
        "key": e.key,
        "line": e.line,
        "row": e.row,
        "value": None if e.missing else _jsonable(e.value),
        "value_text": None if e.missing else format_value(e.value),
        "expected": e.expected,
        "reason": e.reason,
        "names": e.names[:50],
        "matches": e.matches,
        "field": e.key if in_scenario else None,
    }


def _jsonable(v: Any) -> Any:
    try:
        json.dumps(v, allow_nan=False)  # (NaN and inf are no JSON: shown as text)
        return v
    except (TypeError, ValueError):
        return repr(v)


def validate_text(text: str, user_library: Path, base_dir: Path) -> tuple[Any, list[str]]:
    """Load scenario ``text`` as the CLI would (user library searched first). Returns the
    Scenario and its warnings; raises BadRequest(422) with the error's parts."""
    try:
        sc = loads(text, base_dir=base_dir, library=[user_library])
    except ScenarioError as e:
        raise BadRequest(422, str(e), error=error_detail(e)) from None
    except Exception as e:  # ModelError from the core without a scenario key
        key = getattr(e, "path", None)
        raise BadRequest(422, str(e), error={"message": str(e), "key": key, "field": key}) from None
    return sc, list(sc.warnings)


def describe(sc: Any) -> dict[str, Any]:
    """A short description of a loaded scenario (what `couplersim validate` prints)."""
    m = sc.model
    return {
        "name": sc.name,
        "title": sc.title,
        "form": sc.form,
        "collision": {k: v for k, v in sc.collision.items() if isinstance(v, (str, int, float, type(None)))},
        "trains": [{"name": t["name"], "cars": len(t["cars"]), "braked": t["braked"], "moving": t["moving"]} for t in sc.trains],
        "cars": len(m.cars),
        "interfaces": [i.name for i in m.interfaces],
        "options": {k: v for k, v in sc.options.items() if isinstance(v, (str, int, float, bool, type(None)))},
        "warnings": list(sc.warnings),
        "library": list(sc.library),
    }


def with_library_line(text: str, library: list[str]) -> str:
    """Scenario ``text`` with its top-level ``library`` key set to ``library``, the rest of
    the text (comments too) as it was: the key's value replaced where the text has one (before
    its first table), else a line put first."""
    line = f"library = {json.dumps(library)}"
    head = re.search(r"^\s*\[", text, flags=re.M)
    top = text[: head.start()] if head else text
    m = re.search(r"^library\s*=\s*\[.*?\]", top, flags=re.M | re.S)
    out = text[: m.start()] + line + text[m.end():] if m else f"{line}  # (added by couplersim gui)\n" + text
    try:
        if tomllib.loads(out).get("library") == library:
            return out
    except tomllib.TOMLDecodeError:
        pass
    return to_toml(dict(tomllib.loads(text), library=library))  # (a value the pattern missed: written anew)


def with_user_library(doc: dict[str, Any], user_library: Path) -> dict[str, Any]:
    """``doc`` with the GUI's user library as its first library folder (absolute), when the
    user library holds items — so the saved file finds the edited components from anywhere."""
    if not any(user_library.glob("*.toml")):
        return doc
    out = dict(doc)
    libs = [str(x) for x in (doc.get("library") or []) if isinstance(x, str)]
    ul = str(user_library.resolve())
    out["library"] = [ul] + [x for x in libs if x != ul]
    return out


def options_for_form(lib: Library) -> dict[str, Any]:
    """Names the form's drop-downs offer, from the library (user library first)."""
    return {
        "car_types": [{"name": n, "mass_t": _car_mass_t(lib, n)} for n in lib.names("car")],
        "assemblies": lib.names(("assembly",) + _ELEMENTS),
        "couplers": lib.names("assembly"),
        "friction": lib.names("friction"),
        "collision_kinds": ["train_to_train", "train_to_wall", "mass_to_rig"],
        "solvers": ["rk4", "dopri5"],
    }


_ELEMENTS = ("rubber_buffer", "hydraulic_buffer", "deformation_tube", "shear_bolt", "car_body", "linear_spring", "gap", "crush", "linear_damper", "quadratic_damper")


def _car_mass_t(lib: Library, name: str) -> float | None:
    try:
        return lib.car(name).mass / 1e3
    except Exception:
        return None
