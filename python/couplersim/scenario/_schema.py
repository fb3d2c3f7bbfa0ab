"""JSON Schema (draft 2020-12) of scenario files and library item files, generated from the
same field lists the reader uses, so the two cannot drift apart."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

from ..model import ELEMENT_KINDS
from ._fields import Field
from ._library import (
    CAR_FIELDS,
    CATEGORY,
    CSV_TABLES,
    ELEMENT_FIELDS,
    FRICTION_FIELDS,
    PROVENANCE_FIELDS,
    default_category,
)
from ._load import (
    CAR_ENTRY_FIELDS,
    COLLISION_FIELDS,
    EXPLICIT_CAR_FIELDS,
    INTERFACE_FIELDS,
    SCHEMA_VERSION,
    SOLVER_FIELDS,
    TOP_FIELDS,
    TRAIN_FIELDS,
)

DRAFT = "https://json-schema.org/draft/2020-12/schema"


def _ref(name: str) -> dict[str, Any]:
    return {"$ref": f"#/$defs/{name}"}


def _value(f: Field) -> dict[str, Any]:
    number: dict[str, Any] = {"type": "number"}
    if f.sign == "positive":
        number["exclusiveMinimum"] = 0
    elif f.sign == "nonneg":
        number["minimum"] = 0
    t = f.type
    if t == "number":
        s = dict(number)
    elif t == "numbers":
        s = {"type": "array", "items": number, "minItems": 2}
    elif t == "grid":
        s = {"type": "array", "items": {"type": "array", "items": number, "minItems": 2}, "minItems": 2}
    elif t == "int":
        s = {"type": "integer"}
        if f.sign == "positive":
            s["minimum"] = 1
    elif t == "bool":
        s = {"type": "boolean"}
    elif t == "string":
        s = {"type": "string"}
        if f.enum is not None:
            s["enum"] = list(f.enum)
    elif t == "strings":
        s = {"anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}]}
    elif t == "table":
        s = {"type": "object"}
    else:
        s = {}
    if f.doc:
        s["description"] = f.doc
    return s


def _object(
    fields: Sequence[Field],
    overrides: dict[str, dict[str, Any]] | None = None,
    *,
    description: str | None = None,
    required_all: bool = True,
) -> dict[str, Any]:
    """An object schema: one property per accepted key (unit suffixes spelled out), no other
    keys, required fields present in exactly one unit, optional ones in at most one."""
    overrides = overrides or {}
    props: dict[str, Any] = {}
    required: list[str] = []
    all_of: list[dict[str, Any]] = []
    for f in fields:
        keys = f.keys()
        for k in keys:
            props[k] = copy.deepcopy(overrides.get(f.name, _value(f)))
        if f.required and required_all:
            if len(keys) == 1:
                required.append(keys[0])
            else:
                all_of.append({"oneOf": [{"required": [k]} for k in keys]})
        elif len(keys) > 1:
            all_of.append({"not": {"required": list(keys)}})
    s: dict[str, Any] = {"type": "object", "properties": props, "additionalProperties": False}
    if description:
        s["description"] = description
    if required:
        s["required"] = required
    if all_of:
        s["allOf"] = all_of
    return s


def _curve_rule(kind: str, fields: Sequence[Field]) -> list[dict[str, Any]]:
    """CSV key xor the inline lists (all of them)."""
    if kind not in CSV_TABLES:
        return []
    csv_key = CSV_TABLES[kind][0]
    lists = [f for f in fields if f.type in ("numbers", "grid")]
    inline = {"allOf": [{"anyOf": [{"required": [k]} for k in f.keys()]} for f in lists]}
    any_list = {"anyOf": [{"required": [k]} for f in lists for k in f.keys()]}
    return [{"oneOf": [{"required": [csv_key], "not": any_list}, inline]}]


def _element(kind: str, *, item: bool) -> dict[str, Any]:
    params = ELEMENT_FIELDS[kind]
    fields = list(params) + [CATEGORY]
    if kind in CSV_TABLES:
        fields.append(Field(CSV_TABLES[kind][0], None, "string", doc="CSV file, relative to this file"))
    s = _object(fields, required_all=True)
    s["properties"]["kind"] = {"const": kind}
    if item:
        s["properties"]["description"] = {"type": "string"}
        s["properties"]["provenance"] = _ref("provenance")
        s["description"] = f"library item: {kind} element (category default '{default_category(kind)}')"
    else:
        s["properties"]["name"] = {"type": "string", "pattern": "^[^/]+$", "description": "unique within the interface"}
        s["description"] = f"inline {kind} element"
    s["required"] = ["kind"] + s.get("required", [])
    s.setdefault("allOf", []).extend(_curve_rule(kind, params))
    return s


def _friction(*, item: bool) -> dict[str, Any]:
    fields = list(FRICTION_FIELDS) + [Field("curve", None, "string", doc="CSV file (speed_kmh|speed_mps, mu)")]
    s = _object(fields)
    s.setdefault("allOf", []).extend(_curve_rule("friction", FRICTION_FIELDS))
    if item:
        s["properties"]["kind"] = {"const": "friction"}
        s["properties"]["description"] = {"type": "string"}
        s["properties"]["provenance"] = _ref("provenance")
        s["required"] = ["kind"]
    return s


def _defs() -> dict[str, Any]:
    d: dict[str, Any] = {}
    d["provenance"] = _object(PROVENANCE_FIELDS, {"facts": {}, "reasoning": {}, "calibrated": {}, "source": {}, "notes": {}},
                              description="where the data come from; reconstructed items say what they reproduce")
    group = {"type": "array", "minItems": 1, "items": _ref("node")}
    d["series"] = {"type": "object", "properties": {"series": group}, "required": ["series"], "additionalProperties": False}
    d["parallel"] = {"type": "object", "properties": {"parallel": group}, "required": ["parallel"], "additionalProperties": False}
    d["component_ref"] = {
        "type": "object",
        "properties": {"component": {"type": "string"}, "name": {"type": "string", "pattern": "^[^/]+$"}},
        "required": ["component"],
        "additionalProperties": False,
        "description": "a library item, optionally renamed",
    }
    for kind in ELEMENT_KINDS:
        d[f"element_{kind}"] = _element(kind, item=False)
        d[f"item_{kind}"] = _element(kind, item=True)
    d["element"] = {"oneOf": [_ref(f"element_{k}") for k in ELEMENT_KINDS], "description": "an inline element"}
    d["node"] = {
        "description": "a component name, a series or parallel group, a component reference or an inline element",
        "anyOf": [{"type": "string"}, _ref("series"), _ref("parallel"), _ref("component_ref"), _ref("element")],
    }
    asm = {
        "type": "object",
        "properties": {
            "kind": {"const": "assembly"},
            "description": {"type": "string"},
            "provenance": _ref("provenance"),
            "series": group,
            "parallel": group,
        },
        "required": ["kind"],
        "additionalProperties": False,
        "oneOf": [{"required": ["series"]}, {"required": ["parallel"]}],
        "description": "library item: members in series or in parallel",
    }
    d["item_assembly"] = asm
    car = _object(CAR_FIELDS, description="library item: a car type")
    car["properties"].update(kind={"const": "car"}, description={"type": "string"}, provenance=_ref("provenance"))
    car["required"] = ["kind"] + car.get("required", [])
    d["item_car"] = car
    d["item_friction"] = _friction(item=True)
    d["library_item"] = {
        "description": "one library item file (the file stem is its name)",
        "oneOf": [_ref(f"item_{k}") for k in list(ELEMENT_KINDS) + ["assembly", "car", "friction"]],
    }
    coll = _object(COLLISION_FIELDS, description="what collides with what")
    mass_keys = Field("mass", "mass").keys()
    coll["allOf"].append({
        "if": {"properties": {"kind": {"const": "mass_to_rig"}}, "required": ["kind"]},
        "then": {"required": ["rig"], "anyOf": [{"required": [k]} for k in mass_keys]},
        "else": {"not": {"anyOf": [{"required": [k]} for k in ["rig", *mass_keys]]}},
    })
    d["collision"] = coll
    entry = _object(CAR_ENTRY_FIELDS, description="a car: inline table (keys given override the type's)")
    entry.setdefault("allOf", []).append({"anyOf": [{"required": ["type"]}] + [{"required": [k]} for k in mass_keys]})
    d["car_entry"] = entry
    d["train"] = _object(TRAIN_FIELDS, {
        "cars": {"type": "array", "minItems": 1, "items": {"anyOf": [{"type": "string"}, _ref("car_entry")]},
                 "description": "car types (or inline cars), leading car first"},
        "intermediate_coupler_at": {"type": "object", "patternProperties": {"^[1-9][0-9]*$": {"type": "string"}},
                                    "additionalProperties": False,
                                    "description": "per-interface coupler, keyed by interface number (1 = between cars 1 and 2)"},
    }, description="a train of the consist form")
    d["solver"] = _object(SOLVER_FIELDS, description="options of couplersim.simulate")
    d["solver"]["allOf"].append({"not": {"required": ["output_every_step"], "anyOf": [{"required": [k]} for k in Field("output_dt", "time").keys()]}})
    d["car"] = _object(EXPLICIT_CAR_FIELDS, description="a car of the explicit form")
    d["friction_entry"] = {"anyOf": [
        {"type": "object", "properties": {"component": {"type": "string"}}, "required": ["component"], "additionalProperties": False},
        _friction(item=False),
    ]}
    d["interface"] = _object(INTERFACE_FIELDS, {"assembly": _ref("node")}, description="an interface of the explicit form")
    return d


def _scenario_root(defs: dict[str, Any]) -> dict[str, Any]:
    root = _object(TOP_FIELDS, {
        "schema_version": {"const": SCHEMA_VERSION},
        "collision": _ref("collision"),
        "trains": {"type": "array", "minItems": 1, "items": _ref("train")},
        "solver": _ref("solver"),
        "cars": {"type": "array", "minItems": 1, "items": _ref("car")},
        "friction": {"type": "object", "additionalProperties": _ref("friction_entry")},
        "interfaces": {"type": "array", "minItems": 1, "items": _ref("interface")},
    })
    root["oneOf"] = [
        {"title": "consist form", "required": ["collision"],
         "not": {"anyOf": [{"required": ["cars"]}, {"required": ["interfaces"]}, {"required": ["friction"]}]}},
        {"title": "explicit form", "required": ["cars", "interfaces"],
         "not": {"anyOf": [{"required": ["collision"]}, {"required": ["trains"]}]}},
    ]
    return root


def schema(which: str = "scenario") -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario file (``which="scenario"``, the
    default) or of a library item file (``"library_item"``). Both carry all definitions
    under ``$defs`` (``$defs/library_item`` is the item schema in the scenario one)."""
    defs = _defs()
    s: dict[str, Any]
    if which == "scenario":
        s = {"$schema": DRAFT, "title": f"couplersim scenario (schema_version {SCHEMA_VERSION})"}
        s.update(_scenario_root(defs))
    elif which == "library_item":
        s = {"$schema": DRAFT, "title": "couplersim library item", "$ref": "#/$defs/library_item"}
    else:
        raise ValueError(f"which must be 'scenario' or 'library_item', got {which!r}")
    s["$defs"] = defs
    return s


__all__ = ["schema"]
