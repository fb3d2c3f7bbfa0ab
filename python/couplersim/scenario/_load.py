"""Reading scenario files (consist form and explicit form) into model objects."""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import units
from ..errors import ModelError
from ..model import WALL, Car, Friction, Gap, Interface, Node, Series, TrainModel
from ._errors import MISSING, KeyPath, ScenarioError
from ._fields import Field, Source, parse_toml, parse_toml_text, read_table
from ._library import Library, _leaves, build_friction, check_unique_names

SCHEMA_VERSION = 1
COLLISION_KINDS = ("train_to_train", "train_to_wall", "mass_to_rig")
#: Default stiffness of the contact where trains meet (or meet the wall / the rig), N/m.
CONTACT_STIFFNESS = 5e9
#: Name of the test mass of a ``mass_to_rig`` scenario.
TEST_MASS = "mass"

# plausibility limits for warnings
MAX_SPEED_KMH = 200.0
MASS_RANGE_T = (5.0, 150.0)
MAX_MU = 0.5
MAX_DURATION_S = 60.0

TOP_FIELDS: list[Field] = [
    Field("schema_version", None, "int", doc="format version (1)"),
    Field("name", None, "string", doc="short name (default: the file stem)"),
    Field("title", None, "string", doc="one-line title"),
    Field("description", None, "string", doc="free text"),
    Field("library", None, "strings", doc="library folders, relative to this file, searched in order"),
    Field("gravity", "acceleration", sign="positive", doc="gravity (default 9.81)"),
    Field("collision", None, "table"),
    Field("trains", None, "any"),
    Field("solver", None, "table"),
    Field("cars", None, "any"),
    Field("friction", None, "table"),
    Field("interfaces", None, "any"),
]

COLLISION_FIELDS: list[Field] = [
    Field("kind", None, "string", required=True, enum=COLLISION_KINDS),
    Field("speed", "speed", required=True, sign="nonneg", doc="initial speed of the moving train / test mass"),
    Field("moving", None, "string", doc="name of the moving train"),
    Field("standing", None, "string", doc="name of the standing train (train_to_train)"),
    Field("clearance", "length", default=0.0, sign="nonneg", doc="initial gap where the trains (or train and wall) meet"),
    Field("contact_stiffness", "stiffness", default=CONTACT_STIFFNESS, sign="positive",
          doc="stiffness of that contact (default 5000 kN/mm)"),
    Field("mass", "mass", sign="positive", doc="test mass (mass_to_rig)"),
    Field("rig", None, "string", doc="library component or assembly the test mass hits (mass_to_rig)"),
]

TRAIN_FIELDS: list[Field] = [
    Field("name", None, "string", required=True, doc="train name; cars are <name>1, <name>2, ..."),
    Field("cars", None, "any", required=True, doc="car types, leading car first"),
    Field("braked", None, "bool", default=False, doc="wheel-rail friction acts"),
    Field("friction", None, "string", doc="library friction curve"),
    Field("end_coupler", None, "string", doc="library assembly at the leading end"),
    Field("intermediate_coupler", None, "string", doc="library assembly between the cars"),
    Field("intermediate_coupler_at", None, "table", doc="per-interface override: {\"1\" = \"...\"}"),
]

CAR_ENTRY_FIELDS: list[Field] = [
    Field("type", None, "string", doc="library car type"),
    Field("mass", "mass", sign="positive", doc="car mass (overrides the type's)"),
    Field("body_end", None, "string", doc="car_body item at both ends (overrides the type's)"),
]

SOLVER_FIELDS: list[Field] = [
    Field("method", None, "string", enum=("rk4", "dopri5"), doc="integrator"),
    Field("dt", "time", sign="positive", doc="rk4 step"),
    Field("duration", "time", sign="positive", doc="simulated time"),
    Field("output_dt", "time", sign="positive", doc="output sampling interval"),
    Field("output_every_step", None, "bool", doc="sample every accepted step instead of output_dt"),
    Field("rtol", None, sign="positive", doc="dopri5 relative tolerance"),
    Field("atol", None, sign="positive", doc="dopri5 absolute tolerance (m, m/s)"),
    Field("max_steps", None, "int", sign="positive", doc="budget of step attempts"),
    Field("locate_events", None, "bool", doc="land steps on regime switches"),
    Field("locate_kinks", None, "bool", doc="also land steps on the kinks of tabulated curves"),
    Field("kink_min_change", None, sign="nonneg", doc="smallest relative change of slope that makes a knot a kink"),
    Field("event_tol", "time", sign="positive", doc="event location tolerance"),
    Field("h_max", "time", sign="positive", doc="dopri5 largest step"),
    Field("h_min", "time", sign="positive", doc="dopri5 smallest step"),
    Field("h_init", "time", sign="positive", doc="dopri5 first step"),
]

#: solver table field -> simulate() keyword
SOLVER_OPTION: dict[str, str] = {
    "method": "solver",
    "dt": "dt",
    "duration": "t_end",
    "output_dt": "output_dt",
    "rtol": "rtol",
    "atol": "atol",
    "max_steps": "max_steps",
    "locate_events": "locate_events",
    "locate_kinks": "locate_kinks",
    "kink_min_change": "kink_min_change",
    "event_tol": "event_tol",
    "h_max": "h_max",
    "h_min": "h_min",
    "h_init": "h_init",
}

EXPLICIT_CAR_FIELDS: list[Field] = [
    Field("name", None, "string", required=True),
    Field("train", None, "string", default=""),
    Field("mass", "mass", required=True, sign="positive"),
    Field("speed", "speed", default=0.0, doc="initial speed, + in the track direction"),
    Field("braked", None, "bool", default=False),
    Field("friction", None, "string", doc="name of a [friction.*] table (or a library friction item)"),
]

INTERFACE_FIELDS: list[Field] = [
    Field("name", None, "string", doc="default <rear>-<front>"),
    Field("rear", None, "string", required=True, doc="car behind, or 'wall'"),
    Field("front", None, "string", required=True, doc="car ahead, or 'wall'"),
    Field("assembly", None, "any", required=True, doc="node: series, parallel, component or inline element"),
]


@dataclass
class Scenario:
    """A loaded scenario: the model (SI) and the options of :func:`couplersim.simulate`.

    * ``model`` — :class:`couplersim.TrainModel`
    * ``options`` — keyword arguments for ``simulate(model, **options)`` (only those the file
      sets; the rest take simulate's defaults)
    * ``name``, ``title``, ``description`` — from the file (``name`` defaults to its stem)
    * ``file`` — absolute path of the file (None when read from text)
    * ``form`` — ``"consist"`` or ``"explicit"``
    * ``collision`` — ``kind``, ``speed_kmh``, ``moving``, ``standing``, ``clearance_mm``,
      ``contact_stiffness_kN_per_mm`` (and ``mass_t``, ``rig`` for ``mass_to_rig``); for the
      explicit form ``kind == "explicit"`` with the highest car speed
    * ``trains`` — one dict per train: ``name``, ``cars`` (car names, leading car first),
      ``types`` (car types; None for inline cars), ``braked``, ``friction``, ``moving``,
      ``speed_kmh``
    * ``warnings`` — implausible values (not errors)
    * ``library`` — the library folders searched, in order
    * ``components`` — ``"interface/element"`` -> the library item file it came from
    * ``source`` — the scenario text exactly as read and parsed (what a results folder's
      ``scenario.toml`` holds, whatever happens to the file later); None when not read from text
    """

    model: TrainModel
    options: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    title: str = ""
    description: str = ""
    file: str | None = None
    form: str = "explicit"
    collision: dict[str, Any] = field(default_factory=dict)
    trains: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    library: list[str] = field(default_factory=list)
    components: dict[str, str] = field(default_factory=dict)
    source: str | None = field(default=None, repr=False)

    def simulate(self, **overrides: Any) -> Any:
        """``couplersim.simulate(self.model, **self.options, **overrides)``."""
        from ..simulation import simulate

        return simulate(self.model, **{**self.options, **overrides})

    def dumps(self) -> str:
        """The explicit form of this scenario as TOML text."""
        from ._dump import dumps

        return dumps(self)

    def dump(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the explicit form to ``path`` (see :func:`couplersim.scenario.dump`)."""
        from ._dump import dump

        return dump(self, path, overwrite=overwrite)


# --------------------------------------------------------------------------- entry points


def load(
    path: str | os.PathLike[str],
    *,
    library: Iterable[str | os.PathLike[str]] = (),
    reference: bool = True,
) -> Scenario:
    """Read the scenario file ``path`` (consist or explicit form).

    Library items are searched in ``library`` (extra folders), the file's own ``library``
    folders (relative to it), the folders of :envvar:`COUPLERSIM_LIBRARY` and the reference
    library (unless ``reference=False``). Raises :class:`ScenarioError`; never writes.
    """
    p = Path(path).expanduser().resolve()
    doc, src = parse_toml(p)
    return _build(doc, src, list(library), reference)


def loads(
    text: str,
    *,
    file: str | os.PathLike[str] | None = None,
    base_dir: str | os.PathLike[str] | None = None,
    library: Iterable[str | os.PathLike[str]] = (),
    reference: bool = True,
) -> Scenario:
    """Read a scenario from TOML ``text``. ``file`` names it in messages (and is its
    location); relative paths are relative to ``base_dir`` (default: the folder of ``file``,
    else the working directory)."""
    fp = Path(file).expanduser().resolve() if file is not None else None
    doc = parse_toml_text(text, fp)
    bd = Path(base_dir).resolve() if base_dir is not None else None
    src = Source(fp, text, bd)
    return _build(doc, src, list(library), reference)


# --------------------------------------------------------------------------- building


def _build(doc: dict[str, Any], src: Source, extra: list[Any], reference: bool) -> Scenario:
    top = read_table(src, (), doc, TOP_FIELDS, what="scenario")
    if top["schema_version"] is not None and top["schema_version"] != SCHEMA_VERSION:
        raise src.error(("schema_version",), top["schema_version"], f"{SCHEMA_VERSION}", reason="unsupported format version")
    folders: list[Path] = [Path(f) for f in extra]
    for i, f in enumerate(top["library"] or []):
        folder = (src.base_dir / f).resolve()
        if not folder.is_dir():
            raise src.error(("library", i), f, f"a library folder (relative to {src.base_dir})", reason=f"{folder} is not a folder")
        folders.append(folder)
    lib = Library(folders, reference=reference)
    warnings: list[str] = []
    for m in lib.missing:
        if m != _reference_path() or not reference:
            warnings.append(f"library folder {m} (from {_env_name()}) does not exist; skipped")
    consist = top["collision"] is not None or top["trains"] is not None
    explicit = top["cars"] is not None or top["interfaces"] is not None or top["friction"] is not None
    if consist and explicit:
        k = "cars" if top["cars"] is not None else "interfaces" if top["interfaces"] is not None else "friction"
        raise src.error(
            (k,), doc[k], "either the consist form ([collision], [[trains]]) or the explicit form ([[cars]], [[interfaces]])",
            reason="the two forms are mixed",
        )
    if not consist and not explicit:
        raise ScenarioError(
            src.file, "collision", MISSING, "[collision] with [[trains]] (consist form) or [[cars]] with [[interfaces]] (explicit form)",
            reason="the scenario describes no model",
        )
    name = top["name"] if top["name"] is not None else (src.file.stem if src.file is not None else "")
    if top["name"] is not None or name:
        _check_name(src, name, given=top["name"] is not None)
    gravity = top["gravity"] if top["gravity"] is not None else 9.81
    b = _Builder(src, lib, warnings)
    if consist:
        model, collision, trains = b.consist(doc, top, name, gravity)
    else:
        model, collision, trains = b.explicit(doc, top, name, gravity)
    options = _solver_options(src, top["solver"], warnings)
    b.validate(model)
    components = {}
    for iface in model.interfaces:
        for leaf in _leaves(iface.assembly):
            origin = lib.origins.get(id(leaf))
            if origin is not None and origin[0] is leaf and origin[1] != src.file:
                components[f"{iface.name}/{leaf.name}"] = str(origin[1])
    return Scenario(
        model=model,
        options=options,
        name=name,
        title=top["title"] or "",
        description=top["description"] or "",
        file=str(src.file) if src.file is not None else None,
        form="consist" if consist else "explicit",
        collision=collision,
        trains=trains,
        warnings=warnings,
        library=[str(f) for f in lib.folders],
        components=components,
        source=src.text,
    )


#: characters no file name may hold on common systems (Windows forbids these; '/' everywhere)
_BAD_NAME_CHARS = set('/\\<>:"|?*')
_RESERVED_NAMES = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}
#: at most this many bytes (UTF-8), leaving room in a 255-byte file name for the temporary
#: folder's ``.<name>.tmp-<pid>``
MAX_NAME_BYTES = 200


def name_problem(name: str) -> str | None:
    """What keeps ``name`` from being a plain folder name (``results/<name>`` of
    ``couplersim run``), or None when it is one."""
    bad = sorted({c for c in name if c in _BAD_NAME_CHARS or ord(c) < 32 or ord(c) == 127})
    if not name:
        return "the name is empty"
    if bad:
        return "it holds " + ", ".join(repr(c) for c in bad)
    if name.startswith("."):
        return "it starts with '.' (a hidden or parent folder)"
    if name != name.strip() or name.endswith("."):
        return "it starts or ends with a space, or ends with '.'"
    if name.split(".")[0].upper() in _RESERVED_NAMES:
        return f"'{name.split('.')[0]}' is a reserved device name on Windows"
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        return f"it is longer than {MAX_NAME_BYTES} bytes"
    return None


def _check_name(src: Source, name: str, given: bool) -> None:
    """The scenario's name names its results folder: refuse anything but a plain folder name."""
    problem = name_problem(name)
    if problem is None:
        return
    expected = "a plain folder name (not empty, not starting with '.', without / \\ < > : \" | ? * or control characters)"
    if given:
        raise src.error(("name",), name, expected, reason=f"not usable as the results folder name: {problem}")
    raise ScenarioError(src.file, "name", MISSING, expected, line=None,
                        reason=f"the default name, the file stem {name!r}, is not usable as the results folder name ({problem}): give name = \"...\"")


def _reference_path() -> Path:
    from ._library import reference_library_path

    return reference_library_path().resolve()


def _env_name() -> str:
    from ._library import LIBRARY_ENV

    return f"the scenario or ${LIBRARY_ENV}"


def _solver_options(src: Source, table: Any, warnings: list[str]) -> dict[str, Any]:
    if table is None:
        return {}
    vals = read_table(src, ("solver",), table, SOLVER_FIELDS, what="solver table")
    opts: dict[str, Any] = {}
    for fname, opt in SOLVER_OPTION.items():
        if vals[fname] is not None:
            opts[opt] = vals[fname]
    if vals["output_every_step"]:
        if vals["output_dt"] is not None:
            k = vals["_keys"]["output_dt"]
            raise src.error(("solver", k), table[k], "either output_dt or output_every_step = true", reason="both are given")
        opts["output_dt"] = None
    _check_solver_options(src, table, vals["_keys"], opts)
    t_end = opts.get("t_end")
    if t_end is not None and t_end > MAX_DURATION_S:
        k = vals["_keys"]["duration"]
        warnings.append(f"{src.where(('solver', k))} = {table[k]}: implausible duration {t_end:g} s (above {MAX_DURATION_S:g} s)")
    return opts


def _check_solver_options(src: Source, table: dict[str, Any], keys: dict[str, str], opts: dict[str, Any]) -> None:
    """Refuse solver options that contradict each other (taking simulate's defaults for those
    not given), which the core would accept and then fail on, or silently ignore."""
    from ..simulation import solver_options

    o = solver_options(**opts)
    given = {f: keys[f] for f in keys if f in SOLVER_OPTION}

    def value(f: str) -> str:
        return f"{given[f]} = {table[given[f]]}" if f in given else f"{f} {o[SOLVER_OPTION[f]]:g} s (the default)"

    def refuse(f: str, expected: str, reason: str) -> None:
        raise src.error(("solver", given[f]), table[given[f]], expected, reason=reason)

    if "rtol" in given and o["rtol"] >= 1.0:
        refuse("rtol", "a relative tolerance below 1 (e.g. 1e-6)", "a tolerance of 100 % or more controls nothing")
    # (the step sizes are dopri5's: RK4 takes dt and ignores them)
    if o["method"] == "dopri5" and o["h_min"] > o["h_max"]:
        f = "h_min" if "h_min" in given else "h_max"
        refuse(f, "h_min at most h_max", f"the smallest step is above the largest ({value('h_min')}, {value('h_max')})")
    if o["method"] == "dopri5" and "h_init" in given and not o["h_min"] <= o["h_init"] <= o["h_max"]:
        refuse("h_init", "a first step between h_min and h_max", f"it is outside [{o['h_min']:g} s, {o['h_max']:g} s] ({value('h_min')}, {value('h_max')})")
    # (a run shorter than the default interval is sampled at its ends: refused only where asked for)
    if "output_dt" in given and o["output_dt"] is not None and o["output_dt"] > o["t_end"]:
        refuse("output_dt", "an output interval at most the duration", f"the output interval is longer than the run ({value('output_dt')}, {value('duration')})")


def _members(node: Node) -> list[Node]:
    return list(node.members) if isinstance(node, Series) else [node]


def _prefix(nodes: Iterable[Node], prefix: str) -> None:
    for n in nodes:
        for leaf in _leaves(n):
            leaf.name = prefix + leaf.name


_TRAIN_NAME = re.compile(r"^[A-Za-z0-9_]+$")


class _Builder:
    def __init__(self, src: Source, lib: Library, warnings: list[str]) -> None:
        self.src = src
        self.lib = lib
        self.warnings = warnings
        #: model path prefix -> scenario key path (for mapping core errors back)
        self.where: dict[str, KeyPath] = {}

    # -- warnings

    def warn(self, path: KeyPath, value: Any, text: str, src: Source | None = None) -> None:
        s = src or self.src
        self.warnings.append(f"{s.where(path)} = {value!r}: {text}")

    def check_mass(self, car: str, mass: float, path: KeyPath, src: Source | None = None, value: Any = None) -> None:
        lo, hi = MASS_RANGE_T
        t = mass / units.tonne
        if not lo <= t <= hi:
            self.warn(path, value if value is not None else t, f"implausible mass of car {car}: {t:g} t (outside {lo:g}-{hi:g} t)", src)

    def check_speed(self, what: str, v: float, path: KeyPath, value: Any) -> None:
        kmh = abs(v) / units.kmh
        if kmh > MAX_SPEED_KMH:
            self.warn(path, value, f"implausible speed of {what}: {kmh:g} km/h (above {MAX_SPEED_KMH:g} km/h)")

    def check_friction(self, name: str, f: Friction, path: KeyPath) -> None:
        top = max([*f.mu, f.static_mu or 0.0])
        if top > MAX_MU:
            file = self.lib.file(name) if name in self.lib else None
            where = f" ({file})" if file is not None else ""
            self.warn(path, name, f"implausible friction coefficient {top:g} in curve '{name}'{where} (above {MAX_MU:g})")

    # -- consist form

    def consist(self, doc: dict[str, Any], top: dict[str, Any], name: str, gravity: float) -> tuple[TrainModel, dict[str, Any], list[dict[str, Any]]]:
        src, lib = self.src, self.lib
        if top["collision"] is None:
            raise ScenarioError(src.file, "collision", MISSING, "a [collision] table (kind, speed_kmh, ...)", reason="the consist form needs it",
                                line=src.line(("trains",)))
        c = read_table(src, ("collision",), top["collision"], COLLISION_FIELDS, what="collision table")
        keys = c["_keys"]
        kind = c["kind"]
        v = c["speed"]
        contact = Gap(c["clearance"], c["contact_stiffness"], name="contact")
        raw_c = top["collision"]

        def eng(fname: str, sfx: str) -> float:
            """The value in unit ``sfx``: as written when the file uses that unit."""
            k = keys.get(fname)
            if k == f"{fname}_{sfx}":
                return float(raw_c[k])
            return units.from_si(c[fname], sfx)

        info: dict[str, Any] = {
            "kind": kind,
            "speed_kmh": eng("speed", "kmh"),
            "speed_mps": v,
            "clearance_mm": eng("clearance", "mm"),
            "contact_stiffness_kN_per_mm": eng("contact_stiffness", "kN_per_mm"),
        }
        sp_key = keys["speed"]
        self.check_speed("the collision", v, ("collision", sp_key), top["collision"][sp_key])
        if kind == "mass_to_rig":
            for k in ("moving", "standing"):
                if c[k] is not None:
                    raise src.error(("collision", k), c[k], "no trains in a mass_to_rig scenario", reason=f"{k} is not used by mass_to_rig")
            if top["trains"] is not None:
                raise src.error(("trains",), "[[trains]]", "no [[trains]]: mass_to_rig has one test mass (collision.mass_t)", reason="mass_to_rig takes no trains")
            for k in ("mass", "rig"):
                if c[k] is None:
                    f = next(f for f in COLLISION_FIELDS if f.name == k)
                    raise ScenarioError(src.file, ("collision", k), MISSING, f.expected_keys(), reason="mass_to_rig needs it",
                                        line=src.line(("collision",)))
            mk = keys["mass"]
            self.check_mass(TEST_MASS, c["mass"], ("collision", mk), value=top["collision"][mk])
            rig = lib.node(c["rig"], src=src, path=("collision", "rig"))
            assembly = Series(contact, *_members(rig))
            check_unique_names(src, ("collision", "rig"), assembly, f"interface '{TEST_MASS}-{WALL}'")
            car = Car(TEST_MASS, c["mass"], velocity=v)
            info.update(moving=None, standing=None, mass_t=eng("mass", "t"), rig=c["rig"])
            model = TrainModel(cars=[car], interfaces=[Interface(f"{TEST_MASS}-{WALL}", TEST_MASS, WALL, assembly)], name=name, gravity=gravity)
            return model, info, []
        for k in ("mass", "rig"):
            if c[k] is not None:
                kk = keys[k]
                raise src.error(("collision", kk), top["collision"][kk], "no test mass / rig (they belong to kind = \"mass_to_rig\")",
                                reason=f"{kk} is only used by mass_to_rig")
        raw_trains = top["trains"]
        if raw_trains is None:
            raise ScenarioError(src.file, "trains", MISSING, "[[trains]] tables", reason=f"a {kind} scenario needs trains",
                                line=src.line(("collision",)))
        if not isinstance(raw_trains, list) or not raw_trains or not all(isinstance(t, dict) for t in raw_trains):
            raise src.error(("trains",), raw_trains, "one or more [[trains]] tables", reason="not a list of tables")
        trains = [self.train(i, t) for i, t in enumerate(raw_trains)]
        names = [t["name"] for t in trains]
        need = 2 if kind == "train_to_train" else 1
        if len(trains) != need:
            raise src.error(("trains",), names, f"{need} train{'s' if need > 1 else ''} for kind = \"{kind}\"", reason=f"{len(trains)} given")
        moving = c["moving"] if c["moving"] is not None else names[0]
        if moving not in names:
            raise src.error(("collision", "moving"), moving, "the name of a train", reason="unknown train", names=names)
        if kind == "train_to_train":
            others = [n for n in names if n != moving]
            standing = c["standing"] if c["standing"] is not None else others[0]
            if standing not in names:
                raise src.error(("collision", "standing"), standing, "the name of a train", reason="unknown train", names=names)
            if standing == moving:
                raise src.error(("collision", "standing"), standing, "the other train", reason="the standing train is the moving one", names=others)
        else:
            standing = None
            if c["standing"] is not None:
                raise src.error(("collision", "standing"), c["standing"], "no standing train into a wall", reason="standing is not used by train_to_wall")
        info.update(moving=moving, standing=standing)
        by_name = {t["name"]: t for t in trains}
        seen: dict[str, str] = {}
        cars: list[Car] = []
        friction: dict[str, Friction] = {}
        for t in trains:
            speed = v if t["name"] == moving else 0.0
            t["moving"] = t["name"] == moving
            t["speed_kmh"] = info["speed_kmh"] if speed else 0.0
            if t["friction_obj"] is not None:
                friction[t["friction"]] = t["friction_obj"]
            for j, (cname, mass) in enumerate(zip(t["cars"], t["masses"])):
                if cname in seen:
                    raise src.error(("trains", t["index"], "name"), t["name"], "train names that give distinct car names",
                                    reason=f"car name '{cname}' is also a car of train '{seen[cname]}'")
                seen[cname] = t["name"]
                cars.append(Car(cname, mass, velocity=speed, braked=t["braked"], friction=t["friction"], train=t["name"]))
        a = by_name[moving]
        interfaces: list[Interface] = []
        # the moving train, from its rear car to its leading car
        for i in range(len(a["cars"]) - 1, 0, -1):
            interfaces.append(self.coupling(a, i, rear=i + 1, front=i))
        # where the trains meet / the wall
        a1 = a["cars"][0]
        end_a = self.coupler(a, "end_coupler")
        if kind == "train_to_train":
            b = by_name[standing]  # type: ignore[index]
            b1 = b["cars"][0]
            end_b = self.coupler(b, "end_coupler")
            _prefix(end_a, f"{a1}.")
            _prefix(end_b, f"{b1}.")
            # end couplers are listed head first: A's reads backwards in track order
            members = self.body(a, 0) + end_a[::-1] + [contact] + end_b + self.body(b, 0)
            iname = f"{a1}-{b1}"
            node = Series(*members)
            check_unique_names(src, ("trains", a["index"], "end_coupler"), node, f"interface '{iname}'")
            interfaces.append(Interface(iname, a1, b1, node))
            for i in range(1, len(b["cars"])):
                interfaces.append(self.coupling(b, i, rear=i, front=i + 1))
        else:
            members = self.body(a, 0) + end_a[::-1] + [contact]
            iname = f"{a1}-{WALL}"
            node = Series(*members)
            check_unique_names(src, ("trains", a["index"], "end_coupler"), node, f"interface '{iname}'")
            interfaces.append(Interface(iname, a1, WALL, node))
        model = TrainModel(cars=cars, interfaces=interfaces, friction=friction, name=name, gravity=gravity)
        public = [
            {k: t[k] for k in ("name", "cars", "types", "braked", "friction", "moving", "speed_kmh")}
            for t in trains
        ]
        return model, info, public

    def train(self, i: int, raw: dict[str, Any]) -> dict[str, Any]:
        src, lib = self.src, self.lib
        path: KeyPath = ("trains", i)
        t = read_table(src, path, raw, TRAIN_FIELDS, what="train")
        tname = t["name"]
        if not _TRAIN_NAME.match(tname) or tname in (WALL, TEST_MASS):
            raise src.error(path + ("name",), tname, "letters, digits and '_' (not 'wall' or 'mass')", reason="not a valid train name")
        cars_raw = t["cars"]
        if not isinstance(cars_raw, list) or not cars_raw:
            raise src.error(path + ("cars",), cars_raw, "a non-empty list of car types (leading car first)", reason="not a non-empty list")
        names, types, masses, bodies = [], [], [], []
        for j, entry in enumerate(cars_raw):
            cp = path + ("cars", j)
            cname = f"{tname}{j + 1}"
            mass_value: Any = None
            mass_path = cp
            msrc: Source = src
            if isinstance(entry, str):
                ct = lib.car(entry, src=src, path=cp)
                mass, body, ctype = ct.mass, ct.body_end, entry
                body_path: KeyPath = cp
                mass_path, msrc, mass_value = (ct.mass_key,), lib.car_source(entry), ct.mass_value
            elif isinstance(entry, dict):
                e = read_table(src, cp, entry, CAR_ENTRY_FIELDS, what="car")
                ctype = e["type"]
                body_path = cp + ("body_end",)
                if ctype is not None:
                    ct = lib.car(ctype, src=src, path=cp + ("type",))
                    mass = e["mass"] if e["mass"] is not None else ct.mass
                    body = e["body_end"] if e["body_end"] is not None else ct.body_end
                    if e["body_end"] is None:
                        body_path = cp + ("type",)
                else:
                    if e["mass"] is None:
                        raise src.error(cp, entry, "type = \"<car type>\" or mass_t / mass_kg", reason="a car needs a type or a mass")
                    mass, body = e["mass"], e["body_end"]
                if e["mass"] is not None:
                    k = e["_keys"]["mass"]
                    mass_path, mass_value = cp + (k,), entry[k]
            else:
                raise src.error(cp, entry, "a car type (string) or an inline table { type = ..., mass_t = ... }", reason="not a car")
            self.check_mass(cname, mass, mass_path, msrc, mass_value)
            names.append(cname)
            types.append(ctype)
            masses.append(mass)
            bodies.append((body, body_path))
        fr = None
        if t["friction"] is not None:
            fr = lib.friction(t["friction"], src=src, path=path + ("friction",))
            self.check_friction(t["friction"], fr, path + ("friction",))
        elif t["braked"]:
            raise src.error(path + ("braked",), True, "friction = \"<library friction curve>\" with braked = true",
                            reason="a braked train needs a friction curve", names=lib.names("friction"), matches=[])
        n = len(names)
        at_raw = t["intermediate_coupler_at"] or {}
        at: dict[int, str] = {}
        for k, val in at_raw.items():
            kp = path + ("intermediate_coupler_at", k)
            valid = [str(x) for x in range(1, n)]
            if k not in valid:
                raise src.error(kp, val, f"an interface number 1..{n - 1} (1 = between cars 1 and 2) as the key",
                                reason=f"'{k}' is not an interface of this {n}-car train", names=valid, matches=[])
            if not isinstance(val, str):
                raise src.error(kp, val, "the name of a library assembly", reason="not a name")
            at[int(k)] = val
        if n > 1 and t["intermediate_coupler"] is None and len(at) < n - 1:
            raise ScenarioError(src.file, path + ("intermediate_coupler",), MISSING, "the name of a library assembly",
                                reason=f"a {n}-car train needs the coupler between its cars", line=src.line(path))
        return {
            "index": i,
            "name": tname,
            "cars": names,
            "types": types,
            "masses": masses,
            "bodies": bodies,
            "braked": t["braked"],
            "friction": t["friction"],
            "friction_obj": fr,
            "end_coupler": t["end_coupler"],
            "intermediate_coupler": t["intermediate_coupler"],
            "at": at,
        }

    def body(self, t: dict[str, Any], j: int) -> list[Node]:
        body, bpath = t["bodies"][j]
        if body is None:
            return []
        el = self.lib.body_end(body, src=self.src, path=bpath)
        el.name = f"{t['cars'][j]}.{el.name}"
        return [el]

    def coupler(self, t: dict[str, Any], key: str) -> list[Node]:
        name = t[key]
        if name is None:
            return []
        return _members(self.lib.node(name, src=self.src, path=("trains", t["index"], key)))

    def coupling(self, t: dict[str, Any], i: int, *, rear: int, front: int) -> Interface:
        """Interface number ``i`` (between cars i and i+1) of train ``t``; ``rear``/``front``
        are 1-based car numbers."""
        src = self.src
        cpath: KeyPath
        if i in t["at"]:
            cname, cpath = t["at"][i], ("trains", t["index"], "intermediate_coupler_at", str(i))
        else:
            cname, cpath = t["intermediate_coupler"], ("trains", t["index"], "intermediate_coupler")
        coupler = _members(self.lib.node(cname, src=src, path=cpath))
        r, fr = t["cars"][rear - 1], t["cars"][front - 1]
        node = Series(*(self.body(t, rear - 1) + coupler + self.body(t, front - 1)))
        iname = f"{r}-{fr}"
        check_unique_names(src, cpath, node, f"interface '{iname}'")
        return Interface(iname, r, fr, node)

    # -- explicit form

    def explicit(self, doc: dict[str, Any], top: dict[str, Any], name: str, gravity: float) -> tuple[TrainModel, dict[str, Any], list[dict[str, Any]]]:
        src, lib = self.src, self.lib
        for k in ("cars", "interfaces"):
            if top[k] is None:
                raise ScenarioError(src.file, k, MISSING, f"[[{k}]] tables", reason="the explicit form needs them")
            if not isinstance(top[k], list) or not all(isinstance(x, dict) for x in top[k]) or not top[k]:
                raise src.error((k,), top[k], f"one or more [[{k}]] tables", reason="not a list of tables")
        friction: dict[str, Friction] = {}
        for fname, table in (top["friction"] or {}).items():
            fp: KeyPath = ("friction", fname)
            if isinstance(table, dict) and "component" in table:
                vals = read_table(src, fp, table, [Field("component", None, "string", required=True)], what="friction reference")
                friction[fname] = lib.friction(vals["component"], src=src, path=fp + ("component",))
            else:
                if not isinstance(table, dict):
                    raise src.error(fp, table, "a friction table (speed_mps, mu, static_mu)", reason="not a table")
                friction[fname] = build_friction(src, fp, table, item=False)
            self.check_friction(fname, friction[fname], fp)
        cars: list[Car] = []
        names: list[str] = []
        for i, raw in enumerate(top["cars"]):
            cp: KeyPath = ("cars", i)
            c = read_table(src, cp, raw, EXPLICIT_CAR_FIELDS, what="car")
            cname = c["name"]
            if cname in names or cname == WALL or not cname:
                raise src.error(cp + ("name",), cname, "a unique car name other than 'wall'", reason="name used twice" if cname in names else "not a valid car name")
            if c["braked"] and c["friction"] is None:
                raise src.error(cp + ("braked",), True, "friction = \"<name>\" for a braked car", reason="a braked car needs a friction curve",
                                names=list(friction), matches=[])
            fr = c["friction"]
            if fr is not None and fr not in friction:
                if fr in lib and lib.kind(fr) == "friction":
                    friction[fr] = lib.friction(fr, src=src, path=cp + ("friction",))
                    self.check_friction(fr, friction[fr], cp + ("friction",))
                else:
                    valid = sorted(set(friction) | set(lib.names("friction")))
                    raise src.error(cp + ("friction",), fr, "a [friction.<name>] table of this file or a library friction curve",
                                    reason="unknown friction curve", names=valid)
            mk, sk = c["_keys"]["mass"], c["_keys"].get("speed")
            self.check_mass(cname, c["mass"], cp + (mk,), value=raw[mk])
            if sk is not None:
                self.check_speed(f"car {cname}", c["speed"], cp + (sk,), raw[sk])
            cars.append(Car(cname, c["mass"], velocity=c["speed"], braked=c["braked"], friction=fr, train=c["train"]))
            names.append(cname)
        interfaces: list[Interface] = []
        inames: list[str] = []
        for i, raw in enumerate(top["interfaces"]):
            ip: KeyPath = ("interfaces", i)
            f = read_table(src, ip, raw, INTERFACE_FIELDS, what="interface")
            for k in ("rear", "front"):
                if f[k] != WALL and f[k] not in names:
                    raise src.error(ip + (k,), f[k], "a car name or 'wall'", reason="unknown car", names=names + [WALL])
            if f["rear"] == f["front"]:
                raise src.error(ip + ("front",), f["front"], "a car other than the rear one (or 'wall')", reason="an interface joins two different cars")
            iname = f["name"] if f["name"] is not None else f"{f['rear']}-{f['front']}"
            if iname in inames or not iname:
                raise src.error(ip + ("name",), iname, "a unique interface name", reason="name used twice" if iname else "empty name")
            node = lib.build_node(src, ip + ("assembly",), f["assembly"])
            check_unique_names(src, ip + ("assembly",), node, f"interface '{iname}'")
            interfaces.append(Interface(iname, f["rear"], f["front"], node))
            inames.append(iname)
        model = TrainModel(cars=cars, interfaces=interfaces, friction=friction, name=name, gravity=gravity)
        trains: dict[str, dict[str, Any]] = {}
        for car in cars:
            t = trains.setdefault(car.train, {"name": car.train, "cars": [], "types": [], "braked": True, "friction": car.friction,
                                              "moving": False, "speed_kmh": 0.0})
            t["cars"].append(car.name)
            t["types"].append(None)
            t["braked"] = t["braked"] and car.braked
            if abs(car.velocity) / units.kmh > abs(t["speed_kmh"]):
                t["speed_kmh"] = car.velocity / units.kmh
            t["moving"] = t["moving"] or car.velocity != 0.0
        vmax = max((abs(c.velocity) for c in cars), default=0.0)
        moving = next((t["name"] for t in trains.values() if t["moving"]), None)
        standing = next((t["name"] for t in trains.values() if not t["moving"]), None)
        info = {"kind": "explicit", "speed_kmh": vmax / units.kmh, "speed_mps": vmax, "moving": moving, "standing": standing}
        return model, info, list(trains.values())

    # -- the core's check

    def validate(self, model: TrainModel) -> None:
        try:
            model.validate()
        except ModelError as e:
            if isinstance(e, ScenarioError):
                raise
            path = getattr(e, "path", "") or ""
            reason = getattr(e, "reason", None) or str(e)
            value = _value_at(model, path)
            extra = ""
            line = None
            m = re.match(r"interfaces\[(\d+)\]", path)
            if m and int(m.group(1)) < len(model.interfaces):
                iface = model.interfaces[int(m.group(1))]
                extra = f" (interface '{iface.name}'"
                em = re.search(r"\[([^\]]*[^\]\d][^\]]*)\]", path[m.end():])
                if em:
                    ename = em.group(1)
                    extra += f", element '{ename}'"
                    for leaf in _leaves(iface.assembly):
                        if leaf.name == ename:
                            origin = self.lib.origins.get(id(leaf))
                            if origin is not None and origin[0] is leaf and origin[1] != self.src.file:
                                extra += f", from library item {origin[1]}"
                            break
                extra += ")"
                line = self.src.line(("interfaces", int(m.group(1))))
            raise ScenarioError(
                self.src.file, path or None, value, "a model the simulation core accepts",
                reason=f"{reason}{extra}", line=line,
            ) from None


_TOKEN = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]|\[([^\]]+)\]")


def _value_at(model: TrainModel, path: str) -> Any:
    """The value at a core model path (``interfaces[2].assembly.series[1][name].k_eq``), or
    MISSING."""
    cur: Any = model.to_dict()
    try:
        for m in _TOKEN.finditer(path):
            key, idx, ename = m.groups()
            if isinstance(cur, dict) and "element" in cur and len(cur) == 1:
                cur = cur["element"]
            if key is not None:
                if isinstance(cur, dict) and key not in cur and "model" in cur:
                    cur = cur["model"]
                cur = cur[key]
            elif idx is not None:
                cur = cur[int(idx)]
            elif ename is not None:
                if isinstance(cur, dict) and "element" in cur:
                    cur = cur["element"]
                if isinstance(cur, dict) and cur.get("name") == ename:
                    pass  # the element itself; a following key descends into its model
                elif isinstance(cur, dict) and ename in cur:
                    cur = cur[ename]
        if isinstance(cur, dict) and ("element" in cur or "model" in cur):
            # the path ends at an element: name it rather than dump its parameters
            return cur.get("element", cur).get("name", MISSING)
        return cur
    except (KeyError, IndexError, TypeError):
        return MISSING


__all__ = ["Scenario", "load", "loads", "SCHEMA_VERSION", "CONTACT_STIFFNESS", "TEST_MASS"]
