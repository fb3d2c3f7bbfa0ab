"""Writing any TrainModel (and simulate options) as an explicit-form scenario."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import units
from ..model import Node, Parallel, Series, TrainModel, _Element
from ._errors import close_matches
from ._library import ELEMENT_FIELDS
from ._load import SCHEMA_VERSION, SOLVER_OPTION, Scenario
from ._toml import dumps_toml

#: simulate() keyword -> solver-table key the writer uses (SI units)
_OPTION_KEY: dict[str, str] = {
    "solver": "method",
    "dt": "dt_s",
    "t_end": "duration_s",
    "output_dt": "output_dt_s",
    "rtol": "rtol",
    "atol": "atol",
    "max_steps": "max_steps",
    "locate_events": "locate_events",
    "locate_kinks": "locate_kinks",
    "kink_min_change": "kink_min_change",
    "event_tol": "event_tol_s",
    "h_max": "h_max_s",
    "h_min": "h_min_s",
    "h_init": "h_init_s",
}
assert set(_OPTION_KEY) == set(SOLVER_OPTION.values())


def _si_key(name: str, quantity: str | None) -> str:
    return name if quantity is None else f"{name}_{units.SI_SUFFIX[quantity]}"


def _element_doc(el: _Element) -> dict[str, Any]:
    d: dict[str, Any] = {"name": el.name, "kind": el.kind, "category": el.category}
    for f in ELEMENT_FIELDS[el.kind]:
        v = getattr(el, f.name)
        if v is None:
            continue  # shear_bolt free_travel: unlimited
        if f.type == "numbers":
            v = [float(x) for x in v]
        elif f.type == "grid":
            v = [[float(x) for x in row] for row in v]
        elif f.type == "number":
            v = float(v)
        d[_si_key(f.name, f.quantity)] = v
    return d


def _node_doc(node: Node) -> dict[str, Any]:
    if isinstance(node, Series):
        return {"series": [_node_doc(m) for m in node.members]}
    if isinstance(node, Parallel):
        return {"parallel": [_node_doc(m) for m in node.members]}
    if isinstance(node, _Element):
        return _element_doc(node)
    raise TypeError(f"not a model node: {node!r}")


def solver_table(options: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[solver]`` table (SI keys) of simulate() keyword ``options``."""
    out: dict[str, Any] = {}
    for k, v in options.items():
        if k not in _OPTION_KEY:
            if k == "progress":
                continue
            hint = close_matches(k, _OPTION_KEY)
            raise TypeError(
                f"unknown simulate() option {k!r}; valid: {', '.join(_OPTION_KEY)}"
                + (f" (did you mean {' or '.join(repr(h) for h in hint)}?)" if hint else "")
            )
        key = _OPTION_KEY[k]
        if k == "output_dt" and v is None:
            out["output_every_step"] = True
            continue
        if v is None:
            continue  # h_init None: the solver's choice
        if k == "solver":
            v = str(v)
        elif k == "max_steps":
            v = int(v)
        elif k in ("locate_events", "locate_kinks"):
            v = bool(v)
        else:
            v = float(v)
        out[key] = v
    return out


def to_document(
    obj: Scenario | TrainModel,
    options: Mapping[str, Any] | None = None,
    *,
    name: str | None = None,
    title: str | None = None,
    description: str | None = None,
) -> dict[str, Any]:
    """The explicit-form scenario of ``obj`` as a plain dict (what :func:`dumps` writes)."""
    if isinstance(obj, Scenario):
        model = obj.model
        if options is None:
            options = obj.options
        title = obj.title if title is None else title
        description = obj.description if description is None else description
    elif isinstance(obj, TrainModel):
        model = obj
    else:
        raise TypeError(f"expected a Scenario or a TrainModel, got {type(obj).__name__}")
    doc: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "name": model.name if name is None else name,
        "title": title or None,
        "description": description or None,
        "gravity_mps2": float(model.gravity),
    }
    cars = []
    for c in model.cars:
        d: dict[str, Any] = {"name": c.name}
        if c.train:
            d["train"] = c.train
        d.update(mass_kg=float(c.mass), speed_mps=float(c.velocity), braked=bool(c.braked), friction=c.friction)
        cars.append(d)
    doc["cars"] = cars
    if model.friction:
        fr: dict[str, Any] = {}
        for k in sorted(model.friction):
            f = model.friction[k]
            fr[k] = {
                "speed_mps": [float(x) for x in f.speed],
                "mu": [float(x) for x in f.mu],
                "static_mu": None if f.static_mu is None else float(f.static_mu),
            }
        doc["friction"] = fr
    doc["interfaces"] = [
        {"name": i.name, "rear": i.rear, "front": i.front, "assembly": _node_doc(i.assembly)} for i in model.interfaces
    ]
    if options:
        doc["solver"] = solver_table(options)
    return doc


def dumps(
    obj: Scenario | TrainModel,
    options: Mapping[str, Any] | None = None,
    *,
    name: str | None = None,
    title: str | None = None,
    description: str | None = None,
) -> str:
    """The explicit-form scenario of a :class:`Scenario` or a :class:`TrainModel` (with
    simulate() keyword ``options``) as TOML text. SI keys, floats written exactly, so
    ``loads(dumps(m)).model == m``."""
    doc = to_document(obj, options, name=name, title=title, description=description)
    src = getattr(obj, "file", None)
    head = "couplersim scenario, explicit form (SI units); see docs/scenario-format.md"
    if src:
        head += f"\nwritten from {src}"
    return dumps_toml(doc, head)


def dump(
    obj: Scenario | TrainModel,
    path: str | os.PathLike[str],
    options: Mapping[str, Any] | None = None,
    *,
    overwrite: bool = False,
    name: str | None = None,
    title: str | None = None,
    description: str | None = None,
) -> Path:
    """Write the explicit form of ``obj`` to ``path`` atomically (a temporary file in the
    same folder, then renamed). An existing file is never replaced unless ``overwrite``
    (:class:`FileExistsError`). Returns the path written."""
    text = dumps(obj, options, name=name, title=title, description=description)
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"{target} exists; pass overwrite=True to replace it")
    folder = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a scenario is an ordinary file
        if overwrite:
            os.replace(tmp, target)
        else:
            try:
                os.link(tmp, target)  # fails if the target appeared meanwhile: never clobbers
            except FileExistsError:
                raise FileExistsError(f"{target} exists; pass overwrite=True to replace it") from None
            except OSError:  # no hard links on this file system
                if target.exists():
                    raise FileExistsError(f"{target} exists; pass overwrite=True to replace it") from None
                os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


__all__ = ["dump", "dumps", "to_document", "solver_table"]
