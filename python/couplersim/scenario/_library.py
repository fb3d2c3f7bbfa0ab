"""Component libraries: folders of TOML item files (one item a file, the file stem its name),
with curves as CSV tables; and building model objects from items and inline tables."""

from __future__ import annotations

import copy
import os
import tomllib
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from ..model import ELEMENT_KINDS, CarBody, Category, Friction, Node, Parallel, Series, _Element
from ._errors import MISSING, KeyPath, ScenarioError, close_matches
from ._fields import (
    Column,
    ColumnSpec,
    Field,
    Source,
    check_grid,
    check_same_length,
    inline_column,
    key_of,
    parse_toml,
    read_csv,
    read_table,
)

#: Environment variable with extra library folders (os.pathsep-separated), searched after a
#: scenario's own ``library`` folders and before the reference library.
LIBRARY_ENV = "COUPLERSIM_LIBRARY"

ELEMENT_ITEM_KINDS: tuple[str, ...] = tuple(ELEMENT_KINDS)
ITEM_KINDS: tuple[str, ...] = ELEMENT_ITEM_KINDS + ("assembly", "car", "friction")
#: kinds an assembly member / a coupler / a rig may be
NODE_KINDS: tuple[str, ...] = ELEMENT_ITEM_KINDS + ("assembly",)


def reference_library_path() -> Path:
    """The built-in reference component library, ``<repo>/library/reference`` (it may not
    exist in an installed package; it is then skipped)."""
    return Path(__file__).resolve().parents[3] / "library" / "reference"


# --------------------------------------------------------------------------- field specs

S = "stiffness"
F = "force"
L = "length"

#: Parameters of each element kind: the fields of the couplersim.model class, with units.
ELEMENT_FIELDS: dict[str, list[Field]] = {
    "linear_spring": [Field("k", S, required=True, sign="positive", doc="stiffness")],
    "gap": [
        Field("gap", L, required=True, doc="initial gap (negative: preloaded)"),
        Field("k", S, required=True, sign="positive", doc="contact stiffness"),
    ],
    "crush": [
        Field("force", F, required=True, sign="positive", doc="crush force"),
        Field("k", S, required=True, sign="positive", doc="regularising stiffness"),
    ],
    "linear_damper": [Field("c", "damping", required=True, sign="positive", doc="F = c·v")],
    "quadratic_damper": [Field("c", "damping2", required=True, sign="positive", doc="F = c·v·|v|")],
    "rubber_buffer": [
        Field("deflection", L, "numbers", sign="nonneg", doc="deflection grid, from 0"),
        Field("loading", F, "numbers", sign="finite", doc="loading (compression) force"),
        Field("unloading", F, "numbers", sign="finite", doc="unloading (extension) force"),
        Field("k_eq", S, required=True, sign="positive", doc="neutral-line slope (equivalent stiffness)"),
        Field("k_solid", S, required=True, sign="positive", doc="solid stiffness beyond the stroke"),
        Field("k_tension", S, required=True, sign="positive", doc="stiffness in tension"),
    ],
    "hydraulic_buffer": [
        Field("stroke", L, "numbers", sign="nonneg", doc="stroke grid, from 0"),
        Field("velocity", "speed", "numbers", sign="nonneg", doc="velocity grid, from 0"),
        Field("force", F, "grid", sign="finite", doc="force[velocity][stroke]"),
        Field("return_damping", "damping", required=True, sign="positive", doc="damping of the return stroke"),
        Field("extrapolation", None, "string", default="quadratic", enum=("quadratic", "linear", "clamp"),
              doc="beyond the highest tested velocity"),
    ],
    "deformation_tube": [
        Field("k", S, required=True, sign="positive", doc="elastic stiffness"),
        Field("trigger_force", F, required=True, sign="positive", doc="force that starts the deformation"),
        Field("plateau_stroke", L, "numbers", sign="nonneg", doc="plastic stroke grid, from 0"),
        Field("plateau_force", F, "numbers", sign="finite", doc="plateau force over the stroke"),
    ],
    "shear_bolt": [
        Field("k", S, required=True, sign="positive", doc="elastic stiffness"),
        Field("shear_force", F, required=True, sign="positive", doc="fracture force"),
        Field("free_travel", L, sign="nonneg", doc="free travel after fracture (omit: unlimited)"),
        Field("k_end", S, required=True, sign="positive", doc="end-stop stiffness after the free travel"),
    ],
    "car_body": [
        Field("crush", L, "numbers", sign="nonneg", doc="crush grid, from 0"),
        Field("force", F, "numbers", sign="finite", doc="collapse force, from 0"),
    ],
}

#: The CSV key of the kinds with curves: (key, columns, column -> model field)
CSV_TABLES: dict[str, tuple[str, tuple[ColumnSpec, ...], dict[str, str]]] = {
    "rubber_buffer": (
        "curve",
        (ColumnSpec("deflection", L), ColumnSpec("loading", F), ColumnSpec("unloading", F)),
        {"deflection": "deflection", "loading": "loading", "unloading": "unloading"},
    ),
    "hydraulic_buffer": (
        "map",
        (ColumnSpec("stroke", L), ColumnSpec("velocity", "speed"), ColumnSpec("force", F)),
        {"stroke": "stroke", "velocity": "velocity", "force": "force"},
    ),
    "deformation_tube": (
        "plateau",
        (ColumnSpec("stroke", L), ColumnSpec("force", F)),
        {"stroke": "plateau_stroke", "force": "plateau_force"},
    ),
    "car_body": (
        "curve",
        (ColumnSpec("crush", L), ColumnSpec("force", F)),
        {"crush": "crush", "force": "force"},
    ),
    "friction": (
        "curve",
        (ColumnSpec("speed", "speed"), ColumnSpec("mu", None)),
        {"speed": "speed", "mu": "mu"},
    ),
}

FRICTION_FIELDS: list[Field] = [
    Field("speed", "speed", "numbers", sign="nonneg", doc="sliding-speed grid, from 0"),
    Field("mu", None, "numbers", sign="nonneg", doc="friction coefficient"),
    Field("static_mu", None, "number", sign="nonneg", doc="static limit (default: mu at 0; not below it)"),
]

CAR_FIELDS: list[Field] = [
    Field("mass", "mass", required=True, sign="positive", doc="car mass"),
    Field("body_end", None, "string", doc="car_body item used at both ends"),
]

PROVENANCE_FIELDS: list[Field] = [
    Field("reconstructed", None, "bool"),
    Field("facts", None, "any"),
    Field("reasoning", None, "any"),
    Field("calibrated", None, "any"),
    Field("source", None, "any"),
    Field("notes", None, "any"),
]

META_FIELDS: list[Field] = [
    Field("kind", None, "string", required=True, enum=ITEM_KINDS),
    Field("description", None, "string"),
    Field("provenance", None, "table"),
]

CATEGORY = Field("category", None, "string", enum=("coupler", "car_body"))


def default_category(kind: str) -> str:
    return "car_body" if kind == "car_body" else "coupler"


# --------------------------------------------------------------------------- items


@dataclass
class CarType:
    """A library ``car`` item: ``mass`` (kg) and the ``car_body`` item at both ends."""

    name: str
    mass: float
    body_end: str | None
    file: Path | None = None
    #: the key the mass was given with (``mass_t``) and its value there, for messages
    mass_key: str = "mass_kg"
    mass_value: Any = None


def _leaves(node: Node) -> Iterator[_Element]:
    if isinstance(node, (Series, Parallel)):
        for m in node.members:
            yield from _leaves(m)
    else:
        yield node


def _check_provenance(src: Source, path: KeyPath, value: Any) -> None:
    if value is not None:
        read_table(src, path, value, PROVENANCE_FIELDS, what="provenance table")


def build_curves(src: Source, path: KeyPath, kind: str, vals: dict[str, Any], table: dict[str, Any]) -> dict[str, Any]:
    """Fill the curve fields of ``vals`` from the CSV table (key ``curve``/``map``/``plateau``)
    or check the inline lists; run the Python-side curve checks (sorted, monotonic, unloading
    below loading ...) naming the file, column and row. Returns the model parameters."""
    fields = ELEMENT_FIELDS.get(kind, FRICTION_FIELDS if kind == "friction" else [])
    list_fields = [f for f in fields if f.type in ("numbers", "grid")]
    cols: dict[str, Column] = {}
    csv_key = CSV_TABLES.get(kind, (None,))[0]
    ref = table.get(csv_key) if csv_key else None
    if csv_key and csv_key in table:
        given = [key_of(vals, f.name) for f in list_fields if vals.get(f.name) is not None]
        if given:
            raise src.error(
                path + (given[0],), table[given[0]], f"either {csv_key} = '<file>.csv' or the inline lists, not both",
                reason=f"{csv_key} is given too",
            )
        _, specs, to_field = CSV_TABLES[kind]
        read, csv_file = read_csv(src, path + (csv_key,), ref, specs)
        if kind == "hydraulic_buffer":
            return _hydraulic_from_long(read, csv_file)
        for cname, fname in to_field.items():
            cols[fname] = read[cname]
    elif list_fields:
        for f in list_fields:
            if vals.get(f.name) is None:
                hint = f"{csv_key} = '<file>.csv' or " if csv_key else ""
                raise ScenarioError(
                    src.file, path + (f.name,), MISSING, hint + f.expected_keys(),
                    reason="the curve is missing" + (f": give a CSV table ({csv_key}) or the inline lists" if csv_key else ""),
                    line=src.line(path) if path else None,
                )
        for f in list_fields:
            k = key_of(vals, f.name)
            if f.type == "grid":
                continue
            cols[f.name] = inline_column(src, path, k, vals[f.name], table[k])
    params: dict[str, Any] = {}
    if kind == "rubber_buffer":
        d, lo, un = cols["deflection"], cols["loading"], cols["unloading"]
        check_grid(d)
        check_same_length(d, lo)
        check_same_length(d, un)
        for i in range(len(d.values)):
            if i > 0 and not lo.values[i] > lo.values[i - 1]:
                raise lo.error(i, f"a force above {lo.raw[i - 1]}", reason="the loading curve must increase strictly with deflection")
            if i > 0 and un.values[i] < un.values[i - 1]:
                raise un.error(i, f"a force of at least {un.raw[i - 1]}", reason="the unloading curve must not decrease with deflection")
            if un.values[i] > lo.values[i]:
                raise un.error(
                    i, f"at most the loading force {lo.raw[i]} at this deflection",
                    reason="the unloading curve lies above the loading curve",
                )
            if un.values[i] < 0.0:
                raise un.error(i, "a force >= 0", reason="the unloading force must not be negative")
        k_eq = vals.get("k_eq")
        if k_eq is not None:
            # the neutral line must be at least as steep as every curve segment (as the core checks)
            s_max, at = 0.0, (0, lo)
            for i in range(len(d.values) - 1):
                dx = d.values[i + 1] - d.values[i]
                for col in (lo, un):
                    sl = (col.values[i + 1] - col.values[i]) / dx
                    if sl > s_max:
                        s_max, at = sl, (i, col)
            if k_eq < s_max * (1.0 - 1e-12):
                i, col = at
                k = key_of(vals, "k_eq")
                where = f"data rows {i + 1}-{i + 2} of {col.src.name}" if col.csv else f"{col.name}[{i}]..[{i + 1}]"
                raise src.error(
                    path + (k,), table[k], f"at least {s_max / 1e6:.6g} kN/mm",
                    reason=f"the neutral line must be at least as steep as the curves it joins, but {col.name} rises at "
                    f"{s_max / 1e6:.6g} kN/mm ({where})",
                )
        params.update(deflection=d.values, loading=lo.values, unloading=un.values)
    elif kind == "deformation_tube":
        st, fo = cols["plateau_stroke"], cols["plateau_force"]
        check_grid(st)
        check_same_length(st, fo)
        for i, fv in enumerate(fo.values):
            if not fv > 0:
                raise fo.error(i, "a force > 0", reason="plateau forces must be positive")
        trig = vals.get("trigger_force")
        if trig is not None and trig < fo.values[0]:
            k = key_of(vals, "trigger_force")
            raise src.error(
                path + (k,), table[k], f"at least the plateau's start ({fo.raw[0]} in {fo.name})",
                reason="the trigger force is below the plateau force",
            )
        params.update(plateau_stroke=st.values, plateau_force=fo.values)
    elif kind == "car_body":
        cr, fo = cols["crush"], cols["force"]
        check_grid(cr)
        check_same_length(cr, fo)
        if fo.values[0] != 0.0:
            raise fo.error(0, "0 (the collapse curve starts at (0, 0))", reason="the first force must be 0")
        if not fo.values[1] > 0.0:
            raise fo.error(1, "a force > 0", reason="the first segment (the elastic stiffness) must rise")
        k_el = fo.values[1] / cr.values[1]
        for i in range(1, len(cr.values) - 1):
            sl = (fo.values[i + 1] - fo.values[i]) / (cr.values[i + 1] - cr.values[i])
            if sl > k_el * (1.0 + 1e-12):
                raise fo.error(
                    i + 1, f"a segment no steeper than the first (elastic) one, {k_el / 1e6:.6g} kN/mm",
                    reason=f"the collapse curve rises at {sl / 1e6:.6g} kN/mm up to this point",
                )
        params.update(crush=cr.values, force=fo.values)
    elif kind == "friction":
        sp, mu = cols["speed"], cols["mu"]
        check_grid(sp)
        check_same_length(sp, mu)
        for i, m in enumerate(mu.values):
            if not 0.0 <= m < 2.0:
                raise mu.error(i, "a friction coefficient in [0, 2)", reason="out of range")
        params.update(speed=sp.values, mu=mu.values)
    elif kind == "hydraulic_buffer":
        st, ve = cols["stroke"], cols["velocity"]
        check_grid(st)
        check_grid(ve)
        fk = key_of(vals, "force")
        grid = vals["force"]
        if len(grid) != len(ve.values):
            raise src.error(path + (fk,), table[fk], f"{len(ve.values)} rows, one per velocity", reason=f"{len(grid)} rows given")
        for j, row in enumerate(grid):
            if len(row) != len(st.values):
                raise src.error(path + (fk, j), table[fk][j], f"{len(st.values)} values, one per stroke", reason=f"{len(row)} given")
        _check_hydraulic(grid, st.values, lambda j, i: src.error(path + (fk, j, i), table[fk][j][i], _HYD_EXPECT, reason=_HYD_REASON))
        params.update(stroke=st.values, velocity=ve.values, force=grid)
    return params


_HYD_EXPECT = "a force above the one at the next lower velocity (same stroke)"
_HYD_REASON = "the force must increase with velocity"


def _check_hydraulic(grid: list[list[float]], strokes: list[float], err: Any) -> None:
    for j in range(1, len(grid)):
        for i in range(len(strokes)):
            if not grid[j][i] > grid[j - 1][i]:
                raise err(j, i)
    for i, f in enumerate(grid[0]):
        if f < 0.0:
            raise err(0, i)


def _hydraulic_from_long(cols: dict[str, Column], csv_file: Path) -> dict[str, Any]:
    """The long-format map (one row per grid point: stroke, velocity, force) as a full grid."""
    st, ve, fo = cols["stroke"], cols["velocity"], cols["force"]
    if not st.values:
        raise ScenarioError(csv_file, None, reason="the map has no data rows", expected="one row per (stroke, velocity) grid point")
    strokes = sorted(set(st.values))
    velocities = sorted(set(ve.values))
    seen: dict[tuple[float, float], int] = {}
    for r in range(len(st.values)):
        key = (st.values[r], ve.values[r])
        if key in seen:
            raise fo.error(
                r, "one row per (stroke, velocity) point",
                reason=f"stroke {st.raw[r]} at velocity {ve.raw[r]} is given twice (also data row {seen[key] + 1})",
            )
        seen[key] = r
    for v in velocities:
        for s in strokes:
            if (s, v) not in seen:
                raise ScenarioError(
                    csv_file, None, MISSING, "a full grid: every stroke at every velocity",
                    reason=f"the point {st.name} = {_fmt_si(s, st)}, {ve.name} = {_fmt_si(v, ve)} is missing",
                    line=st.header_line,
                )
    if strokes[0] != 0.0:
        raise st.error(st.values.index(strokes[0]), "0 (strokes start at 0)", reason="the smallest stroke must be 0")
    if velocities[0] != 0.0:
        raise ve.error(ve.values.index(velocities[0]), "0 (the static row at velocity 0)", reason="the smallest velocity must be 0")
    if len(strokes) < 2 or len(velocities) < 2:
        raise ScenarioError(csv_file, None, MISSING, "at least 2 strokes and 2 velocities", reason="the map is too small", line=st.header_line)
    grid = [[fo.values[seen[(s, v)]] for s in strokes] for v in velocities]

    def err(j: int, i: int) -> ScenarioError:
        r = seen[(strokes[i], velocities[j])]
        return fo.error(r, _HYD_EXPECT if j > 0 else "a force >= 0", reason=_HYD_REASON if j > 0 else "the static force must not be negative")

    _check_hydraulic(grid, strokes, err)
    return {"stroke": strokes, "velocity": velocities, "force": grid}


def _fmt_si(v_si: float, col: Column) -> str:
    from .. import units

    sp = units.split_unit(col.name)
    return repr(units.from_si(v_si, sp[1])) if sp else repr(v_si)


def build_element(
    src: Source,
    path: KeyPath,
    table: dict[str, Any],
    *,
    name: str | None,
    item: bool,
) -> _Element:
    """An element from a library item (``item``: ``name`` is the file stem; ``description``
    and ``provenance`` allowed) or an inline table (``name`` key, default the kind)."""
    raw_kind = table.get("kind", MISSING)
    if raw_kind is MISSING:
        raise ScenarioError(
            src.file, path + ("kind",), MISSING, "one of " + ", ".join(ELEMENT_ITEM_KINDS),
            reason="an element needs its kind", line=src.line(path) if path else None,
        )
    if raw_kind not in ELEMENT_KINDS:
        kinds = ITEM_KINDS if item else ELEMENT_ITEM_KINDS
        raise src.error(path + ("kind",), raw_kind, "an element kind", reason="unknown kind", names=kinds)
    kind = str(raw_kind)
    fields = list(ELEMENT_FIELDS[kind])
    fields += [CATEGORY]
    if item:
        fields += META_FIELDS
    else:
        fields += [Field("kind", None, "string", required=True), Field("name", None, "string")]
    csv_key = CSV_TABLES.get(kind, (None,))[0]
    if csv_key:
        fields.append(Field(csv_key, None, "string", doc="CSV file"))
    vals = read_table(src, path, table, fields, what=f"{kind} element")
    if item:
        _check_provenance(src, path + ("provenance",), vals.get("provenance"))
    el_name = name if item else (vals.get("name") or kind)
    if not el_name or "/" in el_name:
        raise src.error(path + ("name",), el_name, "a name without '/'", reason="not a valid element name")
    params = {f.name: vals[f.name] for f in ELEMENT_FIELDS[kind] if f.type not in ("numbers", "grid")}
    params.update(build_curves(src, path, kind, vals, table))
    category = vals.get("category") or default_category(kind)
    cls = ELEMENT_KINDS[kind]
    return cls(**params, name=el_name, category=cast(Category, category))


def build_friction(src: Source, path: KeyPath, table: dict[str, Any], *, item: bool) -> Friction:
    fields = list(FRICTION_FIELDS) + [Field("curve", None, "string", doc="CSV file")]
    if item:
        fields += META_FIELDS
    vals = read_table(src, path, table, fields, what="friction curve")
    if item:
        _check_provenance(src, path + ("provenance",), vals.get("provenance"))
    params = build_curves(src, path, "friction", vals, table)
    static_mu = vals.get("static_mu")
    if static_mu is not None and params["mu"] and static_mu < params["mu"][0]:
        # below the sliding friction at rest, a car that stops would slide on and stop again
        raise src.error(path + ("static_mu",), static_mu, f"at least the sliding friction at rest (mu at 0 m/s, {params['mu'][0]:g})")
    return Friction(speed=params["speed"], mu=params["mu"], static_mu=static_mu)


# --------------------------------------------------------------------------- the library


class Library:
    """The component library a scenario draws on: folders searched in order (the first item
    of a name wins). ``Library()`` is :envvar:`COUPLERSIM_LIBRARY`'s folders then the
    reference library; ``Library(["my/lib"])`` searches ``my/lib`` first.

    >>> lib = Library(["tests/python/data/library"])      # doctest: +SKIP
    >>> lib.names("car")                                  # doctest: +SKIP
    ['M', 'T', 'Tc']
    >>> lib.node("end_coupler")                           # a Series of model elements  # doctest: +SKIP
    """

    def __init__(self, folders: Iterable[str | os.PathLike[str]] = (), *, env: bool = True, reference: bool = True) -> None:
        wanted: list[Path] = [Path(f) for f in folders]
        if env:
            wanted += [Path(p) for p in os.environ.get(LIBRARY_ENV, "").split(os.pathsep) if p.strip()]
        if reference:
            wanted.append(reference_library_path())
        self.folders: list[Path] = []
        #: folders asked for that do not exist (the reference library may be among them)
        self.missing: list[Path] = []
        for f in wanted:
            r = f.expanduser().resolve()
            if r in self.folders or r in self.missing:
                continue
            (self.folders if r.is_dir() else self.missing).append(r)
        self._files: dict[str, Path] = {}
        self._dups: dict[str, list[Path]] = {}
        for folder in self.folders:
            here: dict[str, Path] = {}
            for p in sorted(folder.rglob("*.toml")):
                if any(part.startswith(".") for part in p.relative_to(folder).parts):
                    continue
                name = p.stem
                if name in here:
                    self._dups.setdefault(name, [here[name]]).append(p)
                    continue
                here[name] = p
                self._files.setdefault(name, p)
        self._raw: dict[str, tuple[dict[str, Any], Source]] = {}
        self._kinds: dict[str, str | None] = {}
        self._built: dict[str, Any] = {}
        #: id(element) -> (element, library file) for the elements handed out
        self.origins: dict[int, tuple[Any, Path]] = {}

    # -- index

    def __contains__(self, name: object) -> bool:
        return name in self._files

    def __iter__(self) -> Iterator[str]:
        return iter(sorted(self._files))

    def __len__(self) -> int:
        return len(self._files)

    def __repr__(self) -> str:
        return f"Library({[str(f) for f in self.folders]!r}, {len(self)} items)"

    def file(self, name: str) -> Path:
        """The item file of ``name`` (KeyError if there is none)."""
        return self._files[name]

    def kind(self, name: str) -> str | None:
        """The ``kind`` of item ``name`` (None if unreadable or missing)."""
        if name not in self._kinds:
            kind = None
            try:
                with open(self._files[name], "rb") as fh:
                    k = tomllib.load(fh).get("kind")
                kind = k if isinstance(k, str) else None
            except (OSError, tomllib.TOMLDecodeError, KeyError):
                pass
            self._kinds[name] = kind
        return self._kinds[name]

    def names(self, kind: str | Sequence[str] | None = None) -> list[str]:
        """All item names, or those of ``kind`` (a kind or several)."""
        if kind is None:
            return sorted(self._files)
        kinds = (kind,) if isinstance(kind, str) else tuple(kind)
        return sorted(n for n in self._files if self.kind(n) in kinds)

    def item(self, name: str) -> dict[str, Any]:
        """The parsed TOML of item ``name`` (a copy)."""
        return copy.deepcopy(self._load(name, None, ())[0])

    def _load(self, name: str, src: Source | None, path: KeyPath) -> tuple[dict[str, Any], Source]:
        if name not in self._raw:
            if name in self._dups:
                files = self._dups[name]
                raise ScenarioError(
                    src.file if src else files[0], path or None, name, "one item file per name in a library folder",
                    reason="ambiguous: " + " and ".join(str(f) for f in files),
                    line=src.line(path) if src else None,
                )
            doc, isrc = parse_toml(self._files[name])
            self._raw[name] = (doc, isrc)
        return self._raw[name]

    # -- resolving names

    def _resolve(self, name: Any, kinds: Sequence[str], src: Source | None, path: KeyPath, what: str) -> tuple[dict[str, Any], Source, str]:
        valid = self.names(kinds)
        if not isinstance(name, str):
            raise ScenarioError(
                src.file if src else None, path, name, f"the name of a {what} (a string)",
                reason="not a name", line=src.line(path) if src else None,
            )
        if name not in self._files:
            where = ", ".join(str(f) for f in self.folders) or "no library folder"
            raise ScenarioError(
                src.file if src else None, path, name, f"a {what} in the library ({where})",
                reason=f"unknown {what}", line=src.line(path) if src else None,
                names=valid, matches=close_matches(name, valid),
            )
        doc, isrc = self._load(name, src, path)
        kind = doc.get("kind")
        if kind not in kinds:
            if "kind" not in doc or kind not in ITEM_KINDS:
                read_table(isrc, (), doc, META_FIELDS + [Field(k, None, "any") for k in doc if k not in ("kind", "description", "provenance")], what="library item")
            kinds_text = "an element or assembly item" if tuple(kinds) == NODE_KINDS else "kind " + " or ".join(kinds)
            raise ScenarioError(
                src.file if src else None, path, name, f"a {what} ({kinds_text})",
                reason=f"'{name}' ({isrc.name}) is a {kind}", line=src.line(path) if src else None,
                names=valid, matches=close_matches(name, valid),
            )
        return doc, isrc, str(kind)

    def _register(self, node: Any, file: Path) -> None:
        for leaf in _leaves(node):
            if id(leaf) not in self.origins:
                self.origins[id(leaf)] = (leaf, file)

    def node(self, name: str, *, src: Source | None = None, path: KeyPath = (), _stack: tuple[str, ...] = ()) -> Node:
        """The model node of an element or assembly item (a fresh copy; element names are the
        item names, or as given in the assembly)."""
        if name in _stack:
            raise ScenarioError(
                src.file if src else None, path, name, "an assembly that does not contain itself",
                reason="circular reference: " + " -> ".join(_stack + (name,)), line=src.line(path) if src else None,
            )
        doc, isrc, kind = self._resolve(name, NODE_KINDS, src, path, "component")
        key = "node:" + name
        if key not in self._built:
            if kind == "assembly":
                built: Any = self._assembly(name, doc, isrc, _stack + (name,))
            else:
                built = build_element(isrc, (), doc, name=name, item=True)
                self._register(built, isrc.file)  # type: ignore[arg-type]
            self._built[key] = built
        return self._copy(self._built[key])

    def _copy(self, node: Any) -> Any:
        new = copy.deepcopy(node)
        for old_leaf, new_leaf in zip(_leaves(node), _leaves(new)):
            origin = self.origins.get(id(old_leaf))
            if origin is not None:
                self.origins[id(new_leaf)] = (new_leaf, origin[1])
        return new

    def _assembly(self, name: str, doc: dict[str, Any], src: Source, stack: tuple[str, ...]) -> Node:
        fields = META_FIELDS + [Field("series", None, "any"), Field("parallel", None, "any")]
        vals = read_table(src, (), doc, fields, what="assembly")
        _check_provenance(src, ("provenance",), vals.get("provenance"))
        given = [k for k in ("series", "parallel") if vals.get(k) is not None]
        if len(given) != 1:
            raise ScenarioError(
                src.file, given[1] if given else "series", MISSING if not given else doc[given[1]],
                "exactly one of series = [...] or parallel = [...]",
                reason="an assembly lists its members in series or in parallel",
                line=src.line((given[1],)) if len(given) > 1 else None,
            )
        node = self.build_node(src, (), {given[0]: doc[given[0]]}, stack)
        check_unique_names(src, (given[0],), node, f"assembly '{name}'")
        return node

    def car(self, name: Any, *, src: Source | None = None, path: KeyPath = ()) -> CarType:
        """The ``car`` item ``name``."""
        doc, isrc, _ = self._resolve(name, ("car",), src, path, "car type")
        key = "car:" + name
        if key not in self._built:
            vals = read_table(isrc, (), doc, CAR_FIELDS + META_FIELDS, what="car")
            _check_provenance(isrc, ("provenance",), vals.get("provenance"))
            body = vals.get("body_end")
            if body is not None:
                self._resolve(body, ("car_body",), isrc, ("body_end",), "car_body item")
            mk = vals["_keys"]["mass"]
            self._built[key] = CarType(name, vals["mass"], body, isrc.file, mk, doc[mk])
        return copy.copy(self._built[key])

    def car_source(self, name: str) -> Source:
        """The parsed source of car item ``name`` (after :meth:`car`)."""
        return self._load(name, None, ())[1]

    def friction(self, name: Any, *, src: Source | None = None, path: KeyPath = ()) -> Friction:
        """The ``friction`` item ``name``."""
        doc, isrc, _ = self._resolve(name, ("friction",), src, path, "friction curve")
        key = "friction:" + name
        if key not in self._built:
            self._built[key] = build_friction(isrc, (), doc, item=True)
        return copy.deepcopy(self._built[key])

    def body_end(self, name: Any, *, src: Source | None = None, path: KeyPath = ()) -> CarBody:
        """The ``car_body`` item ``name`` as an element."""
        self._resolve(name, ("car_body",), src, path, "car_body item")
        return self.node(name, src=src, path=path)  # type: ignore[return-value]

    # -- assembly nodes

    def build_node(self, src: Source, path: KeyPath, spec: Any, stack: tuple[str, ...] = ()) -> Node:
        """A node from its TOML form: a component name, ``{series = [...]}``,
        ``{parallel = [...]}``, ``{component = "...", name = "..."}`` or an inline element
        ``{kind = "...", name = "...", ...}``."""
        if isinstance(spec, str):
            return self.node(spec, src=src, path=path, _stack=stack)
        if not isinstance(spec, dict):
            raise src.error(path, spec, _NODE_EXPECTED, reason="not a node")
        for group in ("series", "parallel"):
            if group in spec:
                extra = [k for k in spec if k != group]
                if extra:
                    raise src.error(path + (extra[0],), spec[extra[0]], f"only '{group}' in a {group} group", reason=f"unknown key '{extra[0]}'")
                members = spec[group]
                if not isinstance(members, list) or not members:
                    raise src.error(path + (group,), members, "a non-empty list of nodes", reason="not a non-empty list")
                built = [self.build_node(src, path + (group, i), m, stack) for i, m in enumerate(members)]
                return Series(*built) if group == "series" else Parallel(*built)
        if "component" in spec:
            vals = read_table(src, path, spec, [Field("component", None, "string", required=True), Field("name", None, "string")], what="component reference")
            node = self.node(vals["component"], src=src, path=path + ("component",), _stack=stack)
            if vals.get("name") is not None:
                if isinstance(node, (Series, Parallel)):
                    raise src.error(path + ("name",), vals["name"], "no name (the members of an assembly keep their own names)",
                                    reason=f"'{vals['component']}' is an assembly")
                if not vals["name"] or "/" in vals["name"]:
                    raise src.error(path + ("name",), vals["name"], "a name without '/'", reason="not a valid element name")
                node.name = vals["name"]
            return node
        if "kind" in spec:
            el = build_element(src, path, spec, name=None, item=False)
            if src.file is not None:
                self._register(el, src.file)
            return el
        keys = list(spec)
        raise src.error(path, spec, _NODE_EXPECTED, reason="not a node" + (f" (keys: {', '.join(keys)})" if keys else " (empty table)"))


_NODE_EXPECTED = (
    "a component name, { series = [...] }, { parallel = [...] }, { component = \"<name>\", name = \"...\" } "
    "or an inline element { kind = \"...\", name = \"...\", ... }"
)


def check_unique_names(src: Source, path: KeyPath, node: Node, where: str) -> None:
    seen: set[str] = set()
    for leaf in _leaves(node):
        if leaf.name in seen:
            raise src.error(
                path, leaf.name, f"element names unique within {where}",
                reason=f"element name '{leaf.name}' is used twice; rename one with {{ component = \"...\", name = \"...\" }}",
            )
        seen.add(leaf.name)


__all__ = [
    "Library",
    "CarType",
    "reference_library_path",
    "LIBRARY_ENV",
    "ITEM_KINDS",
    "NODE_KINDS",
    "ELEMENT_FIELDS",
    "CSV_TABLES",
    "FRICTION_FIELDS",
    "CAR_FIELDS",
    "PROVENANCE_FIELDS",
    "META_FIELDS",
    "CATEGORY",
    "build_element",
    "build_friction",
    "check_unique_names",
    "default_category",
]
