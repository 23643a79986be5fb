"""SceneSpec: the plain, versioned, JSON-serialisable description of one room.

A SceneSpec is the source of truth: generation produces it as a pure function of its inputs,
the MuJoCo model is derived from it (:mod:`moca_sim.scene.builder`), and a trajectory that
names a SceneSpec and its hash can always be rebuilt exactly.

Coordinates: metres, z up, the room's floor at z = 0. Yaw in degrees about +z; an instance's
local front (+y) points along (−sin yaw, cos yaw).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import types
import typing
from dataclasses import dataclass, field

from moca_sim.catalog.materials import MaterialSpec
from moca_sim.errors import SpecError

SPEC_VERSION = 1


@dataclass(frozen=True)
class Opening:
    """A gap in a wall (a door way): ``offset`` from the wall's start along it, its width and height."""

    offset: float
    width: float
    height: float


@dataclass(frozen=True)
class Wall:
    """A straight wall from ``start`` to ``end`` (floor plan), the room on its left-hand side."""

    start: tuple[float, float]
    end: tuple[float, float]
    height: float
    thickness: float
    openings: tuple[Opening, ...] = ()


@dataclass(frozen=True)
class Light:
    """A light: ``directional`` lights shine along ``dir``, others are point lights at ``pos``."""

    pos: tuple[float, float, float]
    dir: tuple[float, float, float]
    diffuse: tuple[float, float, float]
    directional: bool = False
    castshadow: bool = False


@dataclass(frozen=True)
class Instance:
    """One fixture or object of the room.

    ``pos`` is the bottom centre of its box in the world, ``size`` its full extents,
    ``shape_seed`` the seed its shape generator runs with, ``style`` its material roles.
    ``parent`` is the objectId of the fixture a part is mounted on or of the receptacle an
    object starts in; ``state`` its initial ALFRED state (``isOpen``, ``isDirty``, ...).
    """

    object_id: str
    object_type: str
    pos: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]
    shape_seed: int
    style: dict[str, str]
    parent: str | None = None
    state: dict[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class SceneSpec:
    """A complete room: footprint, walls, materials, lights, fixtures and objects."""

    version: int
    scene_id: str
    room_type: str
    seed: int
    style_split: str
    footprint: tuple[tuple[float, float], ...]
    walls: tuple[Wall, ...]
    ceiling_height: float
    materials: dict[str, MaterialSpec]
    lights: tuple[Light, ...]
    fixtures: tuple[Instance, ...]
    objects: tuple[Instance, ...]

    def to_json(self) -> str:
        """The canonical JSON text: the same scene always gives the same bytes."""
        return json.dumps(dataclasses.asdict(self), sort_keys=True, indent=1)

    def hash(self) -> str:
        """SHA-256 of the canonical JSON, the scene's fingerprint in trajectory files."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    @property
    def instances(self) -> tuple[Instance, ...]:
        """Fixtures then objects."""
        return self.fixtures + self.objects

    def instance(self, object_id: str) -> Instance:
        """The instance with this objectId."""
        for inst in self.instances:
            if inst.object_id == object_id:
                return inst
        raise KeyError(object_id)

    @staticmethod
    def from_json(text: str) -> SceneSpec:
        """Parse and validate; a wrong version or malformed field raises :class:`SpecError` naming it."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SpecError("<document>", f"not valid JSON ({exc})") from None
        if not isinstance(data, dict):
            raise SpecError("<document>", "must be a JSON object")
        if data.get("version") != SPEC_VERSION:
            raise SpecError("version", f"is {data.get('version')!r}; this moca_sim reads version {SPEC_VERSION}")
        spec = _load(SceneSpec, data, "")
        spec.check()
        return spec

    def check(self) -> None:
        """Check the values: known room type, split and classes, positive sizes, unique ids, parents that exist."""
        from moca_sim.catalog.classes import CLASSES, ROOM_TYPES
        from moca_sim.catalog.materials import STYLE_SPLITS

        if self.room_type not in ROOM_TYPES:
            raise SpecError("room_type", f"{self.room_type!r} is not one of {', '.join(ROOM_TYPES)}")
        if self.style_split not in STYLE_SPLITS:
            raise SpecError("style_split", f"{self.style_split!r} is not one of {', '.join(STYLE_SPLITS)}")
        ids = set()
        for group in ("fixtures", "objects"):
            for k, inst in enumerate(getattr(self, group)):
                where = f"{group}[{k}]"
                if inst.object_type not in CLASSES:
                    raise SpecError(f"{where}.object_type", f"unknown class {inst.object_type!r}; valid classes: {', '.join(sorted(CLASSES))}")
                if any(v <= 0 for v in inst.size):
                    raise SpecError(f"{where}.size", f"sizes must be positive, got {list(inst.size)}")
                if inst.object_id in ids:
                    raise SpecError(f"{where}.object_id", f"duplicate objectId {inst.object_id!r}")
                missing = set(inst.style.values()) - set(self.materials)
                if missing:
                    raise SpecError(f"{where}.style", f"names materials {sorted(missing)} that are not in materials")
                ids.add(inst.object_id)
        for group in ("fixtures", "objects"):
            for k, inst in enumerate(getattr(self, group)):
                if inst.parent is not None and inst.parent not in ids:
                    raise SpecError(f"{group}[{k}].parent", f"{inst.parent!r} is not an objectId of this scene")
        for k, wall in enumerate(self.walls):
            if wall.height <= 0 or wall.thickness <= 0:
                raise SpecError(f"walls[{k}]", "height and thickness must be positive")


def _load(tp, value, path: str):
    """Convert JSON ``value`` to type ``tp``, raising SpecError(path) where it does not fit."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise SpecError(path or "<document>", f"must be an object, got {type(value).__name__}")
        hints = typing.get_type_hints(tp)
        fields = {f.name: f for f in dataclasses.fields(tp)}
        unknown = set(value) - set(fields)
        if unknown:
            raise SpecError(_join(path, sorted(unknown)[0]), f"is not a field of {tp.__name__}")
        kwargs = {}
        for name, f in fields.items():
            sub = _join(path, name)
            if name not in value:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    raise SpecError(sub, "is missing")
                continue
            kwargs[name] = _load(hints[name], value[name], sub)
        try:
            return tp(**kwargs)
        except (TypeError, ValueError) as exc:
            raise SpecError(path or "<document>", str(exc)) from None
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        return _load(next(a for a in args if a is not type(None)), value, path)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list):
            raise SpecError(path, f"must be a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_load(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise SpecError(path, f"must have {len(args)} entries, got {len(value)}")
        return tuple(_load(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        key_t, val_t = typing.get_args(tp)
        if not isinstance(value, dict):
            raise SpecError(path, f"must be an object, got {type(value).__name__}")
        return {str(k): _load(val_t, v, f"{path}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(path, f"must be a number, got {value!r}")
        return float(value)
    if tp in (int, str, bool):
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise SpecError(path, f"must be {tp.__name__}, got {value!r}")
        return value
    raise SpecError(path, f"has an unsupported type {tp}")


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name
