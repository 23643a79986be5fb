"""SceneSpec: the plain, versioned, JSON-serialisable description of one room or one house.

A SceneSpec is the source of truth: generation produces it as a pure function of its inputs,
the MuJoCo model is derived from it (:mod:`moca_sim.scene.builder`), and a trajectory that
names a SceneSpec and its hash can always be rebuilt exactly.

A room is version 1. A house (:mod:`moca_sim.scene.house`) is version 2: the same fields, its
``room_type`` is ``"House"``, ``rooms`` lists each room's name, type and footprint and
``doorways`` the passages between them; a room's spec has neither field and is written exactly
as version 1 always was (the same bytes, the same hash). Version 3 is a house whose door ways may
hold a door (``Doorway.door``, the objectId of a ``Door`` fixture standing in the passage); a door
way without one is written as in version 2, so a version-2 house reads back to the same bytes.

Coordinates: metres, z up, the room's floor at z = 0. Yaw in degrees about +z; an instance's
local front (+y) points along (−sin yaw, cos yaw).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from moca_sim.catalog.materials import MaterialSpec
from moca_sim.errors import InvalidValueError, SpecError

#: The version of a single room's spec (no ``rooms``, no ``doorways``), unchanged since it was first written.
ROOM_SPEC_VERSION = 1
#: The first version of a house's spec: version 1's fields plus ``rooms`` and ``doorways``.
HOUSE_V2 = 2
#: The version of a house's spec this moca_sim writes: version 2's, its door ways naming their doors
#: (``Doorway.door``).
HOUSE_SPEC_VERSION = 3
#: The newest version this moca_sim writes; it reads every version in :data:`SPEC_VERSIONS`.
SPEC_VERSION = HOUSE_SPEC_VERSION
SPEC_VERSIONS = (ROOM_SPEC_VERSION, HOUSE_V2, HOUSE_SPEC_VERSION)
#: The class of a door in a house's door way (:data:`moca_sim.catalog.table.HOUSE_CLASSES`).
DOOR_CLASS = "Door"
#: A house's ``room_type``; its rooms have the types in :data:`HOUSE_ROOM_TYPES`.
HOUSE = "House"
#: The types a room of a house may have: ALFRED's four and a hallway.
HOUSE_ROOM_TYPES = ("Kitchen", "LivingRoom", "Bedroom", "Bathroom", "Hallway")
#: The states an instance may start in (:attr:`Instance.state`); any other is unset, i.e. False.
INITIAL_STATES = ("isOpen", "isToggled", "isDirty")
#: The largest magnitude of any number in a SceneSpec (metres, degrees, ...); MuJoCo overflows long before inf.
MAX_ABS = 1e6
#: The smallest extent (m) of an instance (the catalog's thinnest, a CD, is 4 mm); MuJoCo cannot weigh less.
MIN_SIZE = 0.001
#: The shortest light direction MuJoCo can normalise.
MIN_DIRECTION = 1e-6
#: Below this area (m²) a footprint is degenerate: no room fits in it.
MIN_FOOTPRINT_AREA = 1e-6
#: The widest a footprint may span (m): a house, not a city (its navigation grid is computed cell by cell).
MAX_FOOTPRINT_SPAN = 100.0
#: How far (m) a point may lie outside a polygon's edge and still count as inside it.
EDGE_TOL = 1e-6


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
class Room:
    """One room of a house: its name (``Bedroom 2``), its type (:data:`HOUSE_ROOM_TYPES`) and its floor polygon."""

    name: str
    room_type: str
    footprint: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Doorway:
    """A passage between two rooms of a house through the openings in their walls.

    ``side_a`` and ``side_b`` are the opening's two jambs on the footprint edge of ``rooms[0]``
    and of ``rooms[1]``; the passage's floor is the rectangle they span. ``door`` is the objectId of the
    door that stands in the passage (a ``Door`` fixture, version 3), None for an open door way.
    """

    rooms: tuple[str, str]
    side_a: tuple[tuple[float, float], tuple[float, float]]
    side_b: tuple[tuple[float, float], tuple[float, float]]
    door: str | None = None

    @property
    def rect(self) -> tuple[float, float, float, float]:
        """The passage's floor, ``(x0, y0, x1, y1)``."""
        xs = [p[0] for p in (*self.side_a, *self.side_b)]
        ys = [p[1] for p in (*self.side_a, *self.side_b)]
        return (min(xs), min(ys), max(xs), max(ys))

    @property
    def width(self) -> float:
        """The opening's width (m)."""
        return math.dist(*self.side_a)


@dataclass(frozen=True)
class SceneSpec:
    """A complete room or house: footprint, walls, materials, lights, fixtures and objects.

    A house's ``footprint`` is the rectangle around all its rooms, its ``walls`` each room's walls
    in turn (each room closed by its own, the two walls between neighbours back to back), and
    ``rooms`` and ``doorways`` say where each room lies and how they join.
    """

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
    rooms: tuple[Room, ...] = ()
    doorways: tuple[Doorway, ...] = ()

    @property
    def is_house(self) -> bool:
        """Whether this is a house of rooms (version 2 or 3) rather than one room."""
        return bool(self.rooms)

    def to_json(self) -> str:
        """The canonical JSON text: the same scene always gives the same bytes (a room's has no ``rooms`` or
        ``doorways``: the bytes version 1 always had; a door way without a door has no ``door``: the bytes
        version 2 had). Made once per SceneSpec and remembered (a house's takes about 0.1 s, and the simulator's
        build cache and every episode's scene hash ask for it at each reset): a SceneSpec, ``materials``
        included, is never changed in place; ``dataclasses.replace`` makes a changed one."""
        text = self.__dict__.get("_json")
        if text is None:
            data = dataclasses.asdict(self)
            if not self.rooms and not self.doorways:
                del data["rooms"], data["doorways"]
            for door in data.get("doorways", ()):
                if door["door"] is None:
                    del door["door"]
            text = json.dumps(data, sort_keys=True, indent=1)
            object.__setattr__(self, "_json", text)
        return text

    def __getstate__(self) -> dict:
        """What pickling keeps: the fields, not the remembered JSON text (made again where it is needed)."""
        return {k: v for k, v in self.__dict__.items() if k != "_json"}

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
    def read(path: str | Path) -> SceneSpec:
        """Read and validate a ``scene.json`` file; a file that cannot be read is an error naming it."""
        path = Path(path)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            reason = getattr(exc, "strerror", None) or exc
            raise InvalidValueError(f"scene file {path} cannot be read: {reason}") from None
        return SceneSpec.from_json(text)

    @staticmethod
    def from_json(text: str) -> SceneSpec:
        """Parse and validate; a wrong version or malformed field raises :class:`SpecError` naming it."""
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise SpecError("<document>", f"not valid JSON ({exc})") from None
        return SceneSpec.from_data(data)

    @staticmethod
    def from_data(data: object) -> SceneSpec:
        """Validate parsed JSON (a dict such as a trajectory file's ``scene.spec``) into a SceneSpec."""
        if not isinstance(data, dict):
            raise SpecError("<document>", "must be a JSON object")
        version = data.get("version")
        if isinstance(version, bool) or version not in SPEC_VERSIONS:
            raise SpecError("version", f"is {version!r}; this moca_sim reads versions "
                            f"{', '.join(map(str, SPEC_VERSIONS))} ({ROOM_SPEC_VERSION}: a room, "
                            f"{HOUSE_SPEC_VERSION}: a house)")
        if version == ROOM_SPEC_VERSION:
            for key in ("rooms", "doorways"):
                if key in data:
                    raise SpecError(key, f"is a field of a house (version {HOUSE_V2} or {HOUSE_SPEC_VERSION}), not "
                                    f"of a room (version {ROOM_SPEC_VERSION})")
        elif not data.get("rooms"):
            raise SpecError("rooms", f"a house (version {version}) must list its rooms")
        if version == HOUSE_V2:
            for k, door in enumerate(data.get("doorways") or ()):
                if isinstance(door, dict) and "door" in door:
                    raise SpecError(f"doorways[{k}].door", f"doors are a field of version {HOUSE_SPEC_VERSION}, "
                                    f"not of version {HOUSE_V2}")
        spec = _load(SceneSpec, data, "")
        spec.check()
        return spec

    def check(self) -> None:
        """Check the values, so that a scene that passes can be built: known room type, split, classes and
        textures; a footprint that encloses an area; walls, openings, lights and materials with sensible
        values; instances with positive sizes standing inside the footprint between floor and ceiling,
        unique objectIds and parents that exist. Raises :class:`SpecError` naming the first bad field."""
        from moca_sim.catalog.classes import ROOM_TYPES
        from moca_sim.catalog.materials import STYLE_SPLITS

        if self.rooms:
            if self.room_type != HOUSE:
                raise SpecError("room_type", f"a house's room_type is {HOUSE!r}, got {self.room_type!r}")
            self._check_house()
        elif self.room_type not in ROOM_TYPES:
            raise SpecError("room_type", f"{self.room_type!r} is not one of {', '.join(ROOM_TYPES)}")
        if self.style_split not in STYLE_SPLITS:
            raise SpecError("style_split", f"{self.style_split!r} is not one of {', '.join(STYLE_SPLITS)}")
        if self.seed < 0:
            raise SpecError("seed", f"must be a non-negative integer, got {self.seed}")
        _check_footprint(self.footprint)
        if self.ceiling_height <= 0:
            raise SpecError("ceiling_height", f"must be positive, got {self.ceiling_height}")
        for k, wall in enumerate(self.walls):
            _check_wall(wall, f"walls[{k}]")
        for k, light in enumerate(self.lights):
            if math.hypot(*light.dir) < MIN_DIRECTION:
                raise SpecError(f"lights[{k}].dir", f"must be a direction, got {list(light.dir)} (length under "
                                f"{MIN_DIRECTION:g})")
            if min(light.diffuse) < 0:
                raise SpecError(f"lights[{k}].diffuse", f"must be non-negative, got {list(light.diffuse)}")
        for name, material in self.materials.items():
            _check_material(material, f"materials.{name}")
        ids: set[str] = set()
        for group in ("fixtures", "objects"):
            for k, inst in enumerate(getattr(self, group)):
                self._check_instance(inst, f"{group}[{k}]", ids)
                ids.add(inst.object_id)
        for group in ("fixtures", "objects"):
            for k, inst in enumerate(getattr(self, group)):
                if inst.parent is not None and inst.parent not in ids:
                    raise SpecError(f"{group}[{k}].parent", f"{inst.parent!r} is not an objectId of this scene")

    def _check_house(self) -> None:
        """Check the rooms (unique names, known types, footprints within the house's) and the doorways
        (between two of its rooms, openings of positive width, a door that is a Door standing in the passage
        and in no other door way)."""
        names: set[str] = set()
        for k, room in enumerate(self.rooms):
            where = f"rooms[{k}]"
            if not room.name or room.name in names:
                raise SpecError(f"{where}.name", f"{room.name!r} must be a non-empty name no other room has")
            names.add(room.name)
            if room.room_type not in HOUSE_ROOM_TYPES:
                raise SpecError(f"{where}.room_type",
                                f"{room.room_type!r} is not one of {', '.join(HOUSE_ROOM_TYPES)}")
            try:
                _check_footprint(room.footprint)
            except SpecError as exc:
                raise SpecError(f"{where}.footprint", str(exc).split(": ", 1)[1]) from None
            outside = [list(p) for p in room.footprint if not inside_polygon(self.footprint, *p)]
            if outside:
                raise SpecError(f"{where}.footprint", f"corners {outside} lie outside the house's footprint")
        for k, door in enumerate(self.doorways):
            where = f"doorways[{k}]"
            unknown = [r for r in door.rooms if r not in names]
            if unknown or door.rooms[0] == door.rooms[1]:
                raise SpecError(f"{where}.rooms", f"{list(door.rooms)} must name two different rooms of "
                                f"{sorted(names)}")
            for side in ("side_a", "side_b"):
                a, b = getattr(door, side)
                if math.dist(a, b) <= 0:
                    raise SpecError(f"{where}.{side}", f"the opening has no width: {list(a)} to {list(b)}")
            if door.door is not None:
                self._check_door(door, where, {d.door for d in self.doorways[:k]})

    def _check_door(self, door: Doorway, where: str, before: set[str | None]) -> None:
        """A door way's door: a fixture of class :data:`DOOR_CLASS` standing in its passage, no other door way's."""
        found = next((f for f in self.fixtures if f.object_id == door.door), None)
        if found is None or found.object_type != DOOR_CLASS:
            raise SpecError(f"{where}.door", f"{door.door!r} is not the objectId of a {DOOR_CLASS} among the fixtures")
        if door.door in before:
            raise SpecError(f"{where}.door", f"{door.door!r} is the door of another door way too")
        x0, y0, x1, y1 = door.rect
        x, y, _ = found.pos
        if not (x0 - EDGE_TOL <= x <= x1 + EDGE_TOL and y0 - EDGE_TOL <= y <= y1 + EDGE_TOL):
            raise SpecError(f"{where}.door", f"{door.door!r} stands at ({x}, {y}), outside the door way's passage "
                            f"{[x0, y0, x1, y1]}")

    def _check_instance(self, inst: Instance, where: str, ids: set[str]) -> None:
        """Check one fixture or object; ``ids`` are the objectIds before it."""
        from moca_sim.catalog.classes import CLASSES

        if inst.object_type not in CLASSES:
            raise SpecError(f"{where}.object_type",
                            f"unknown class {inst.object_type!r}; valid classes: {', '.join(sorted(CLASSES))}")
        if inst.object_id in ids:
            raise SpecError(f"{where}.object_id", f"duplicate objectId {inst.object_id!r}")
        if not inst.object_id or "/" in inst.object_id:  # the builder names parts <objectId>/<k>
            raise SpecError(f"{where}.object_id", f"{inst.object_id!r} must be a non-empty name without '/', "
                            f"like '{inst.object_type}|+01.00|+00.90|+02.00'")
        if any(v < MIN_SIZE for v in inst.size):
            raise SpecError(f"{where}.size", f"sizes must be positive, at least {MIN_SIZE} m, got {list(inst.size)}")
        xs, ys = [p[0] for p in self.footprint], [p[1] for p in self.footprint]
        across = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        if max(inst.size[:2]) > across or inst.size[2] > self.ceiling_height:
            raise SpecError(f"{where}.size", f"{list(inst.size)} does not fit in the room (at most {across:.3g} m "
                            f"across and {self.ceiling_height} m high)")
        x, y, z = inst.pos
        if not inside_polygon(self.footprint, x, y):
            raise SpecError(f"{where}.pos", f"({x}, {y}) is outside the footprint {[list(p) for p in self.footprint]}")
        if not 0 <= z < self.ceiling_height:
            problem = "below the floor (z = 0)" if z < 0 else "not below the ceiling"
            raise SpecError(f"{where}.pos", f"height {z} is {problem}; it must be in [0, {self.ceiling_height})")
        if inst.shape_seed < 0:
            raise SpecError(f"{where}.shape_seed", f"must be a non-negative integer, got {inst.shape_seed}")
        unknown = set(inst.state) - set(INITIAL_STATES)
        if unknown:
            raise SpecError(f"{where}.state",
                            f"unknown states {sorted(unknown)}; valid states: {', '.join(INITIAL_STATES)}")
        missing = set(inst.style.values()) - set(self.materials)
        if missing:
            raise SpecError(f"{where}.style", f"names materials {sorted(missing)} that are not in materials")


def room_material(room: int, name: str) -> str:
    """The name of the material ``name`` of a house's room number ``room`` (``room2/floor``)."""
    return f"room{room}/{name}"


def room_at(spec: SceneSpec, x: float, y: float) -> int:
    """The index of the house's room whose footprint holds ``(x, y)``, else of the first room of the door way
    whose passage holds it, else −1 (a room's spec has no rooms: always −1)."""
    for k, room in enumerate(spec.rooms):
        if inside_polygon(room.footprint, x, y):
            return k
    names = [room.name for room in spec.rooms]
    for door in spec.doorways:
        x0, y0, x1, y1 = door.rect
        if x0 - EDGE_TOL <= x <= x1 + EDGE_TOL and y0 - EDGE_TOL <= y <= y1 + EDGE_TOL:
            return names.index(door.rooms[0])
    return -1


def polygon_area(polygon: tuple[tuple[float, float], ...]) -> float:
    """The area enclosed by a polygon (shoelace formula; positive whichever way it runs)."""
    n = len(polygon)
    twice = sum(polygon[k][0] * polygon[(k + 1) % n][1] - polygon[(k + 1) % n][0] * polygon[k][1] for k in range(n))
    return abs(twice) / 2


def inside_polygon(polygon: tuple[tuple[float, float], ...], x: float, y: float, tol: float = EDGE_TOL) -> bool:
    """Whether point (x, y) lies in a polygon (even-odd rule) or within ``tol`` of one of its edges."""
    inside = False
    n = len(polygon)
    for k in range(n):
        (x0, y0), (x1, y1) = polygon[k], polygon[(k + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
        dx, dy = x1 - x0, y1 - y0
        t = min(1.0, max(0.0, ((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy))) if dx or dy else 0.0
        if math.hypot(x0 + t * dx - x, y0 + t * dy - y) <= tol:
            return True
    return inside


def _check_footprint(footprint: tuple[tuple[float, float], ...]) -> None:
    if len(footprint) < 3:
        raise SpecError("footprint", f"needs at least 3 corners, got {len(footprint)}: {[list(p) for p in footprint]}")
    area = polygon_area(footprint)
    if area < MIN_FOOTPRINT_AREA:
        raise SpecError("footprint", f"is degenerate: its corners {[list(p) for p in footprint]} enclose an area of "
                        f"{area:g} m\N{SUPERSCRIPT TWO}")
    span = max(max(p[k] for p in footprint) - min(p[k] for p in footprint) for k in (0, 1))
    if span > MAX_FOOTPRINT_SPAN:
        raise SpecError("footprint", f"spans {span:g} m; at most {MAX_FOOTPRINT_SPAN:g} m is allowed")


def _check_wall(wall: Wall, where: str) -> None:
    length = math.dist(wall.start, wall.end)
    if length <= 0:
        raise SpecError(where, f"starts where it ends, at {list(wall.start)}")
    if wall.height <= 0 or wall.thickness <= 0:
        raise SpecError(where, f"height and thickness must be positive, got {wall.height} and {wall.thickness}")
    for k, op in enumerate(wall.openings):
        if op.width <= 0 or op.height <= 0:
            raise SpecError(f"{where}.openings[{k}]",
                            f"width and height must be positive, got {op.width} and {op.height}")
        if op.offset < 0 or op.offset + op.width > length + EDGE_TOL:
            raise SpecError(f"{where}.openings[{k}]", f"from {op.offset} to {op.offset + op.width} does not fit in the "
                            f"wall's length {length:g}")


def _check_material(material: MaterialSpec, where: str) -> None:
    from moca_sim.catalog.textures import texture_names

    for name, values in (("rgba", material.rgba), ("specular", (material.specular,)),
                         ("shininess", (material.shininess,))):
        if not all(0 <= v <= 1 for v in values):
            raise SpecError(f"{where}.{name}", f"must be in [0, 1], got {getattr(material, name)}")
    if min(material.texrepeat) <= 0:
        raise SpecError(f"{where}.texrepeat", f"must be positive, got {list(material.texrepeat)}")
    if material.texture is not None and material.texture not in texture_names():
        raise SpecError(f"{where}.texture", f"unknown texture {material.texture!r}; valid textures: "
                        f"{', '.join(sorted(texture_names()))}")


def _load(tp, value, path: str):
    """Convert JSON ``value`` to type ``tp``, raising SpecError(path) where it does not fit."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise SpecError(path or "<document>", f"must be an object, got {type(value).__name__}")
        hints = _type_hints(tp)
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
        return tuple(_load(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if origin is dict:
        key_t, val_t = typing.get_args(tp)
        if not isinstance(value, dict):
            raise SpecError(path, f"must be an object, got {type(value).__name__}")
        return {str(k): _load(val_t, v, f"{path}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(path, f"must be a number, got {value!r}")
        if not abs(value) <= MAX_ABS:  # NaN too
            raise SpecError(path, f"must be a finite number of magnitude at most {MAX_ABS:g}, got {value!r:.40}")
        return float(value)
    if tp in (int, str, bool):
        if not isinstance(value, tp) or (tp is int and isinstance(value, bool)):
            raise SpecError(path, f"must be {tp.__name__}, got {value!r}")
        return value
    raise SpecError(path, f"has an unsupported type {tp}")


@functools.cache
def _type_hints(tp: type) -> dict[str, object]:
    """A dataclass's field types (evaluating them is the slow part of parsing, so once per class)."""
    return typing.get_type_hints(tp)


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name
