"""Building train models in Python.

Everything is in SI units (kg, m, s, N, N/m, N·s/m); use :mod:`couplersim.units` to write
engineering values (``60 * units.tonne``, ``10 * units.kmh``, ``800 * units.kN``).

The classes mirror the Rust core's model description one to one. :meth:`TrainModel.to_dict`
produces exactly the core's serde JSON form and :meth:`TrainModel.from_dict` reads it back, so
``TrainModel.from_dict(m.to_dict()) == m``.

Sign convention: deflection is positive in compression (buff), force positive when
compressive, and the track coordinate is positive in the direction of motion of the moving
train. In an :class:`Interface`, ``rear`` is the car behind (lower track coordinate) and
``front`` the car ahead; its deflection is ``u_rear - u_front``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Literal, TypeAlias, Union

from .errors import model_error

Category: TypeAlias = Literal["coupler", "car_body"]
Extrapolation: TypeAlias = Literal["clamp", "linear", "quadratic"]

#: Name of the rigid wall in :attr:`Interface.rear` / :attr:`Interface.front`.
WALL = "wall"


def _floats(values: Iterable[Any]) -> list[float]:
    return [float(v) for v in values]


# --------------------------------------------------------------------------- elements


@dataclass
class _Element:
    """Common part of all elements: ``name`` (unique within its interface; defaults to the
    kind) and the energy ``category`` the element's work is booked under."""

    kind: ClassVar[str] = ""
    _lists: ClassVar[tuple[str, ...]] = ()
    _scalars: ClassVar[tuple[str, ...]] = ()

    name: str = field(default="", kw_only=True)
    category: Category = field(default="coupler", kw_only=True)

    def __post_init__(self) -> None:
        if not self.name:
            self.name = self.kind
        for key in self._scalars:
            setattr(self, key, float(getattr(self, key)))
        for key in self._lists:
            setattr(self, key, _floats(getattr(self, key)))

    def _model_fields(self) -> dict[str, Any]:
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name not in ("name", "category")
        }

    def to_dict(self) -> dict[str, Any]:
        """The core's ``NodeSpec::Element`` form: ``{"element": {"name", "category", "model"}}``."""
        model: dict[str, Any] = {"kind": self.kind}
        for key, value in self._model_fields().items():
            if isinstance(value, list):
                value = [list(v) if isinstance(v, list) else v for v in value]
            model[key] = value
        return {"element": {"name": self.name, "category": self.category, "model": model}}


@dataclass
class LinearSpring(_Element):
    """F = k·δ in compression and tension. ``k`` in N/m."""

    kind: ClassVar[str] = "linear_spring"
    _scalars: ClassVar[tuple[str, ...]] = ("k",)
    k: float


@dataclass
class Gap(_Element):
    """Contact: no force while δ < ``gap`` (m), k·(δ − gap) once closed; carries no tension."""

    kind: ClassVar[str] = "gap"
    _scalars: ClassVar[tuple[str, ...]] = ("gap", "k")
    gap: float
    k: float


@dataclass
class Crush(_Element):
    """Rigid-plastic constant-force crush at ``force`` (N), regularised by a stiff ``k`` (N/m)."""

    kind: ClassVar[str] = "crush"
    _scalars: ClassVar[tuple[str, ...]] = ("force", "k")
    force: float
    k: float


@dataclass
class LinearDamper(_Element):
    """F = c·v, ``c`` in N·s/m."""

    kind: ClassVar[str] = "linear_damper"
    _scalars: ClassVar[tuple[str, ...]] = ("c",)
    c: float


@dataclass
class QuadraticDamper(_Element):
    """F = c·v·|v|, ``c`` in N·s²/m²."""

    kind: ClassVar[str] = "quadratic_damper"
    _scalars: ClassVar[tuple[str, ...]] = ("c",)
    c: float


@dataclass
class RubberBuffer(_Element):
    """Hysteretic rubber buffer: ``loading`` / ``unloading`` forces (N) over ``deflection`` (m,
    starting at 0), neutral-line slope ``k_eq``, solid stiffness ``k_solid`` beyond the stroke
    and tension stiffness ``k_tension`` (all N/m)."""

    kind: ClassVar[str] = "rubber_buffer"
    _lists: ClassVar[tuple[str, ...]] = ("deflection", "loading", "unloading")
    _scalars: ClassVar[tuple[str, ...]] = ("k_eq", "k_solid", "k_tension")
    deflection: list[float]
    loading: list[float]
    unloading: list[float]
    k_eq: float
    k_solid: float
    k_tension: float


@dataclass
class HydraulicBuffer(_Element):
    """Hydraulic buffer: ``force[j][i]`` (N) at ``velocity[j]`` (m/s, first 0: the static
    preload/gas-spring row) and ``stroke[i]`` (m, first 0). Returns with ``return_damping``
    (N·s/m). Must sit in a :class:`Series` with an elastic element."""

    kind: ClassVar[str] = "hydraulic_buffer"
    _lists: ClassVar[tuple[str, ...]] = ("stroke", "velocity")
    _scalars: ClassVar[tuple[str, ...]] = ("return_damping",)
    stroke: list[float]
    velocity: list[float]
    force: list[list[float]]
    return_damping: float
    extrapolation: Extrapolation = "quadratic"

    def __post_init__(self) -> None:
        super().__post_init__()
        self.force = [_floats(row) for row in self.force]


@dataclass
class DeformationTube(_Element):
    """Deformation tube: elastic ``k`` (N/m) up to ``trigger_force`` (N), then plastic at
    ``plateau_force`` (N) over ``plateau_stroke`` (m, from 0); solid past the last stroke."""

    kind: ClassVar[str] = "deformation_tube"
    _lists: ClassVar[tuple[str, ...]] = ("plateau_stroke", "plateau_force")
    _scalars: ClassVar[tuple[str, ...]] = ("k", "trigger_force")
    k: float
    trigger_force: float
    plateau_stroke: list[float]
    plateau_force: list[float]


@dataclass
class ShearBolt(_Element):
    """Shear bolts: elastic ``k`` up to ``shear_force`` (N), then no force over ``free_travel``
    (m; None = unlimited), then an end stop ``k_end`` (N/m)."""

    kind: ClassVar[str] = "shear_bolt"
    _scalars: ClassVar[tuple[str, ...]] = ("k", "shear_force", "k_end")
    k: float
    shear_force: float
    free_travel: float | None
    k_end: float

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.free_travel is not None:
            self.free_travel = float(self.free_travel)


@dataclass
class CarBody(_Element):
    """Car-body end structure: collapse ``force`` (N) over ``crush`` (m), starting at (0, 0);
    the first segment's slope is the elastic stiffness. Category defaults to ``"car_body"``."""

    kind: ClassVar[str] = "car_body"
    _lists: ClassVar[tuple[str, ...]] = ("crush", "force")
    crush: list[float]
    force: list[float]
    category: Category = field(default="car_body", kw_only=True)


Element: TypeAlias = Union[
    LinearSpring,
    Gap,
    Crush,
    LinearDamper,
    QuadraticDamper,
    RubberBuffer,
    HydraulicBuffer,
    DeformationTube,
    ShearBolt,
    CarBody,
]

ELEMENT_KINDS: dict[str, type[_Element]] = {
    cls.kind: cls
    for cls in (
        LinearSpring,
        Gap,
        Crush,
        LinearDamper,
        QuadraticDamper,
        RubberBuffer,
        HydraulicBuffer,
        DeformationTube,
        ShearBolt,
        CarBody,
    )
}


# --------------------------------------------------------------------------- composition


class _Group:
    """Members of a composition, in order."""

    key: ClassVar[str] = ""
    members: tuple[Node, ...]

    def __init__(self, *members: Node) -> None:
        if len(members) == 1 and isinstance(members[0], (list, tuple)):
            members = tuple(members[0])
        for m in members:
            if not isinstance(m, (_Element, _Group)):
                raise TypeError(
                    f"{type(self).__name__} members must be elements, Series or Parallel, "
                    f"got {type(m).__name__}"
                )
        self.members = tuple(members)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Group) and type(other) is type(self) and other.members == self.members

    __hash__ = None  # type: ignore[assignment]  # compared by value, like the dataclasses

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(repr(m) for m in self.members)})"

    def __iter__(self) -> Iterator[Node]:
        return iter(self.members)

    def __len__(self) -> int:
        return len(self.members)

    def to_dict(self) -> dict[str, Any]:
        return {self.key: [m.to_dict() for m in self.members]}


class Series(_Group):
    """Members in series share one force; the joints between them carry no mass."""

    key: ClassVar[str] = "series"


class Parallel(_Group):
    """Members in parallel share one deflection; their forces add."""

    key: ClassVar[str] = "parallel"


Node: TypeAlias = Union[_Element, Series, Parallel]


def node_from_dict(d: Mapping[str, Any], path: str = "assembly") -> Node:
    """Read a node in the core's serde form (``{"element": ...}``, ``{"series": [...]}`` or
    ``{"parallel": [...]}``)."""
    if not isinstance(d, Mapping) or len(d) != 1:
        raise model_error(path, 'expected one of {"element": ...}, {"series": [...]}, {"parallel": [...]}')
    (key, value), = d.items()
    if key in ("series", "parallel"):
        if not isinstance(value, Sequence) or isinstance(value, str):
            raise model_error(f"{path}.{key}", "expected a list of nodes")
        members = [node_from_dict(m, f"{path}.{key}[{i}]") for i, m in enumerate(value)]
        return Series(*members) if key == "series" else Parallel(*members)
    if key != "element":
        raise model_error(path, f"unknown node '{key}'; expected 'element', 'series' or 'parallel'")
    return _element_from_dict(value, f"{path}.element")


def _element_from_dict(d: Mapping[str, Any], path: str) -> _Element:
    if not isinstance(d, Mapping) or "model" not in d:
        raise model_error(path, 'expected {"name", "category", "model": {"kind": ...}}')
    model = dict(d["model"])
    kind = model.pop("kind", None)
    cls = ELEMENT_KINDS.get(str(kind))
    if cls is None:
        raise model_error(f"{path}.model.kind", f"unknown element kind {kind!r}; known: {sorted(ELEMENT_KINDS)}")
    default_cat = "car_body" if cls is CarBody else "coupler"
    try:
        return cls(**model, name=d.get("name", ""), category=d.get("category", default_cat))
    except TypeError as e:
        raise model_error(f"{path}.model", f"bad fields for '{kind}': {e}") from None


# --------------------------------------------------------------------------- cars and model


@dataclass
class Friction:
    """Wheel–rail friction coefficient ``mu`` over sliding ``speed`` (m/s, from 0).
    ``static_mu`` (default: the value at zero speed) must be exceeded to start sliding."""

    speed: list[float]
    mu: list[float]
    static_mu: float | None = None

    def __post_init__(self) -> None:
        self.speed = _floats(self.speed)
        self.mu = _floats(self.mu)
        if self.static_mu is not None:
            self.static_mu = float(self.static_mu)

    def to_dict(self) -> dict[str, Any]:
        return {"speed": list(self.speed), "mu": list(self.mu), "static_mu": self.static_mu}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Friction:
        return cls(speed=d["speed"], mu=d["mu"], static_mu=d.get("static_mu"))


@dataclass
class Car:
    """A rigid car: ``mass`` (kg), initial ``velocity`` (m/s, positive in the track direction).
    A ``braked`` car slides on the friction curve named ``friction``."""

    name: str
    mass: float
    velocity: float = 0.0
    braked: bool = False
    friction: str | None = None
    train: str = ""

    def __post_init__(self) -> None:
        self.mass = float(self.mass)
        self.velocity = float(self.velocity)
        self.braked = bool(self.braked)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "train": self.train,
            "mass": self.mass,
            "velocity": self.velocity,
            "braked": self.braked,
            "friction": self.friction,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Car:
        return cls(
            name=d["name"],
            mass=d["mass"],
            velocity=d.get("velocity", 0.0),
            braked=d.get("braked", False),
            friction=d.get("friction"),
            train=d.get("train", ""),
        )


@dataclass
class Interface:
    """The load path between two cars, or a car and the wall (``"wall"``): ``rear`` is the car
    behind, ``front`` the one ahead; ``assembly`` an element, :class:`Series` or
    :class:`Parallel`."""

    name: str
    rear: str
    front: str
    assembly: Node

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "rear": self.rear, "front": self.front, "assembly": self.assembly.to_dict()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], path: str = "interface") -> Interface:
        return cls(
            name=d["name"],
            rear=d["rear"],
            front=d["front"],
            assembly=node_from_dict(d["assembly"], f"{path}.assembly"),
        )


def _first_non_finite(v: Any, path: str = "") -> tuple[str, float]:
    """The path (as the core writes it, ``cars[0].mass``) and value of the first float in
    ``v`` that is not finite; ("", nan) if none."""
    if isinstance(v, float) and not math.isfinite(v):
        return path, v
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, x in items:
        p, y = _first_non_finite(x, f"{path}[{k}]" if isinstance(k, int) else f"{path}.{k}" if path else str(k))
        if p:
            return p, y
    return "", math.nan


@dataclass
class TrainModel:
    """A complete model: cars, the interfaces between them and the named friction curves."""

    cars: list[Car]
    interfaces: list[Interface]
    friction: dict[str, Friction] = field(default_factory=dict)
    name: str = ""
    gravity: float = 9.81

    def __post_init__(self) -> None:
        self.cars = list(self.cars)
        self.interfaces = list(self.interfaces)
        self.friction = dict(self.friction)
        self.gravity = float(self.gravity)

    def to_dict(self) -> dict[str, Any]:
        """The core's ``ModelSpec`` in its serde JSON form."""
        return {
            "name": self.name,
            "gravity": self.gravity,
            "cars": [c.to_dict() for c in self.cars],
            "friction": {k: self.friction[k].to_dict() for k in sorted(self.friction)},
            "interfaces": [i.to_dict() for i in self.interfaces],
        }

    def to_json(self, indent: int | None = None) -> str:
        d = self.to_dict()
        try:
            return json.dumps(d, indent=indent, allow_nan=False)
        except ValueError:  # NaN or inf: JSON has neither, and the core would not say where
            path, v = _first_non_finite(d)
            raise model_error(path, f"must be a finite number, got {v}") from None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TrainModel:
        """Read the core's ``ModelSpec`` serde form (missing optional keys take the core's
        defaults)."""
        try:
            cars = [Car.from_dict(c) for c in d["cars"]]
            interfaces = [Interface.from_dict(f, f"interfaces[{i}]") for i, f in enumerate(d["interfaces"])]
            friction = {k: Friction.from_dict(v) for k, v in d.get("friction", {}).items()}
        except KeyError as e:
            raise model_error(str(e.args[0]), "a required key is missing") from None
        return cls(
            cars=cars,
            interfaces=interfaces,
            friction=friction,
            name=d.get("name", ""),
            gravity=d.get("gravity", 9.81),
        )

    @classmethod
    def from_json(cls, text: str) -> TrainModel:
        return cls.from_dict(json.loads(text))

    def car(self, name: str) -> Car:
        """The car called ``name``."""
        for c in self.cars:
            if c.name == name:
                return c
        raise KeyError(f"no car '{name}'; cars: {[c.name for c in self.cars]}")

    def interface(self, name: str) -> Interface:
        """The interface called ``name``."""
        for i in self.interfaces:
            if i.name == name:
                return i
        raise KeyError(f"no interface '{name}'; interfaces: {[i.name for i in self.interfaces]}")

    def validate(self) -> None:
        """Compile the model in the core; raises :class:`~couplersim.ModelError` when invalid."""
        from . import _core

        _core.validate_json(self.to_json())

    @property
    def initial_energy_j(self) -> float:
        """Initial kinetic energy, J."""
        return sum(0.5 * c.mass * c.velocity**2 for c in self.cars)


__all__ = [
    "WALL",
    "Category",
    "Element",
    "Node",
    "LinearSpring",
    "Gap",
    "Crush",
    "LinearDamper",
    "QuadraticDamper",
    "RubberBuffer",
    "HydraulicBuffer",
    "DeformationTube",
    "ShearBolt",
    "CarBody",
    "Series",
    "Parallel",
    "Friction",
    "Car",
    "Interface",
    "TrainModel",
    "node_from_dict",
]
