"""The house generator: ``generate_house(seed, rooms, style_split) -> SceneSpec``.

A house is 2 to 8 rectangular rooms on a seeded floor plan, joined by door ways: two or three
rooms in a row, each opening into the next; from four rooms on, a hallway with the other rooms
on both sides of it, each opening into the hallway. Neighbouring rooms lie :data:`GAP` apart,
which their two walls (each :data:`HOUSE_WALL` thick) fill back to back, and a door way is an
opening through both walls, 0.9 m wide, so one navigation grid runs through the whole house.

Each room is furnished by its type's recipe (:mod:`moca_sim.scene.recipes`, a hallway by its own)
in its own frame, exactly as a single room is, with its door ways kept clear and reachable, then
moved to its place in the house: objectIds are made again from the house's coordinates (unique
across the house), each room's materials are named ``room<k>/<name>`` and the plain materials
instances share (metal, glass, ...) are the house's.

Last, some door ways get a door (:func:`place_doors`, :data:`DOOR_CHANCE`): a ``Door`` fixture in the
passage (:mod:`moca_sim.catalog.shapes.doors`), hinged at one jamb, opening into one of its two rooms
(a room off the hallway, never the hallway, where two open leaves face to face would close it), closed
or open at the start (:data:`OPEN_CHANCE`). Its swing lies in the 1 m its room keeps clear inside the door
way and clear of every drawer and door that opens into it (the other jamb, or the other room, is tried
first); a door whose open leaf would cut a door way or put a fixture out of reach is left out. Doors draw from
generators of their own, so a house's rooms and furniture are what they were before houses had doors.
Generation is a pure function of ``(seed, rooms, style_split)``: every choice draws from generators
seeded from them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from moca_sim.catalog.materials import MaterialSpec, check_split, draw_style, room_palette
from moca_sim.errors import InvalidValueError
from moca_sim.scene.doors import swept_rect
from moca_sim.scene.generate import MAX_ATTEMPTS, RoomBuilder, reachable_fixtures
from moca_sim.scene.navgrid import open_nav_grid
from moca_sim.scene.layout import DOOR_HEIGHT, DOOR_WIDTH, ROOM_SIZES, grid_length, rect_shell
from moca_sim.scene.spec import (DOOR_CLASS, HOUSE, HOUSE_SPEC_VERSION, Doorway, Instance, Light, Room, SceneSpec,
                                 Wall, inside_polygon, room_material)

#: The fewest and the most rooms a house has (its hallway counts as a room).
MIN_ROOMS, MAX_ROOMS = 2, 8
#: From this many rooms on, the rooms open off a hallway.
HALLWAY_FROM = 4
#: The distance between two neighbouring rooms' footprints (m): two walls back to back, one grid step.
GAP = 0.25
HOUSE_WALL = GAP / 2
HALLWAY_WIDTH = 1.5
#: A door way keeps this far (m) from the corners of the walls it opens.
DOOR_MARGIN = 0.35
#: Materials instances take by their role's own name: one for the whole house.
SHARED_MATERIALS = ("metal", "dark", "light", "glass", "stone")
#: The chance that a door way has a door, and that a door starts open.
DOOR_CHANCE, OPEN_CHANCE = 0.6, 0.5
#: How many shapes (hinge sides) a door way's door tries, and how far (m) its swing keeps from another's.
DOOR_SHAPES, SWING_MARGIN = 4, 0.02
_ROOM_INDEX = {"Kitchen": 0, "LivingRoom": 1, "Bedroom": 2, "Bathroom": 3, "Hallway": 4}


def house_id(seed: int, rooms: int, style_split: str) -> str:
    """The house's scene id, e.g. ``House5_17_unseen``."""
    return f"House{rooms}_{seed}_{style_split}"


def check_room_count(rooms: object) -> int:
    """``rooms`` if it is a whole number of rooms in :data:`MIN_ROOMS`..:data:`MAX_ROOMS`, else an error naming
    the range."""
    if isinstance(rooms, bool) or not isinstance(rooms, (int, np.integer)) or not MIN_ROOMS <= rooms <= MAX_ROOMS:
        raise InvalidValueError(f"a house has {MIN_ROOMS} to {MAX_ROOMS} rooms (its hallway included), got {rooms!r}")
    return int(rooms)


@dataclass
class PlannedRoom:
    """A room of the floor plan: where its corner lies, its size and its door ways in its own frame."""

    name: str
    room_type: str
    x0: float
    y0: float
    width: float
    depth: float
    doors: list[tuple[int, float]] = dataclasses.field(default_factory=list)
    interior: set[int] = dataclasses.field(default_factory=set)


def generate_house(seed: int, rooms: int = 5, style_split: str = "seen") -> SceneSpec:
    """Generate a furnished house of ``rooms`` rooms (2–8, a hallway included from 4 on).

    The same ``(seed, rooms, style_split)`` always give the same bytes; ``style_split`` is ``seen``
    or ``unseen`` as for rooms (held-out textures and colours in every room).
    """
    rooms = check_room_count(rooms)
    check_split(style_split)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    unseen = style_split == "unseen"
    rng = np.random.default_rng([seed, rooms, unseen, 77])
    plan, doorways = plan_house(rooms, rng)
    ceiling = round(float(rng.uniform(2.5, 2.8)), 2)
    shared = room_palette(rng, style_split)
    materials: dict[str, MaterialSpec] = {name: shared[name] for name in SHARED_MATERIALS}
    walls: list[Wall] = []
    lights: list[Light] = []
    fixtures: list[Instance] = []
    objects: list[Instance] = []
    ids: set[str] = set()
    palettes: list[dict[str, MaterialSpec]] = []
    for k, planned in enumerate(plan):
        room = furnish_room(planned, ceiling, style_split, [seed, rooms, unseen, k, _ROOM_INDEX[planned.room_type]])
        palettes.append(room.palette)
        ox, oy = planned.x0, planned.y0
        for name, material in room.palette.items():
            if name not in SHARED_MATERIALS:
                materials[room_material(k, name)] = material
        walls += [dataclasses.replace(w, start=_moved(w.start, ox, oy), end=_moved(w.end, ox, oy))
                  for w in room.shell.walls()]
        lights += [dataclasses.replace(light, pos=(round(light.pos[0] + ox, 3), round(light.pos[1] + oy, 3),
                                                   light.pos[2]))
                   for light in room.lights() if not light.directional]
        moved = _move_instances(room.fixtures + room.objects, k, ox, oy, ids)
        fixtures += moved[:len(room.fixtures)]
        objects += moved[len(room.fixtures):]
    x0 = min(p.x0 for p in plan)
    y0 = min(p.y0 for p in plan)
    x1 = max(p.x0 + p.width for p in plan)
    y1 = max(p.y0 + p.depth for p in plan)
    key = Light((round((x0 + x1) / 2, 3), round((y0 + y1) / 2, 3), ceiling + 2.0), (0.3, 0.2, -1.0),
                (0.45, 0.45, 0.42), directional=True)
    spec = SceneSpec(
        version=HOUSE_SPEC_VERSION,
        scene_id=house_id(seed, rooms, style_split),
        room_type=HOUSE,
        seed=seed,
        style_split=style_split,
        footprint=((x0, y0), (x1, y0), (x1, y1), (x0, y1)),
        walls=tuple(walls),
        ceiling_height=ceiling,
        materials=materials,
        lights=(key, *lights),
        fixtures=tuple(fixtures),
        objects=tuple(objects),
        rooms=tuple(Room(p.name, p.room_type, _rect(p)) for p in plan),
        doorways=tuple(doorways),
    )
    return place_doors(spec, palettes, [seed, rooms, unseen])


# --- the floor plan ------------------------------------------------------------------------
def plan_house(rooms: int, rng: np.random.Generator) -> tuple[list[PlannedRoom], list[Doorway]]:
    """Draw the rooms' types, sizes and places and the door ways between them."""
    hallway = rooms >= HALLWAY_FROM
    types = _room_types(rooms - hallway, rng)
    named = _names(types)
    planned = []
    for name, room_type in zip(named, types, strict=True):
        (w0, w1), (d0, d1), _ = ROOM_SIZES[room_type]
        width, depth = grid_length(rng.uniform(w0, w1)), grid_length(rng.uniform(d0, d1))
        planned.append(PlannedRoom(name, room_type, 0.0, 0.0, width, depth))
    if not hallway:
        return planned, _row(planned, rng)
    return _around_hallway(planned, rng)


def _room_types(count: int, rng: np.random.Generator) -> list[str]:
    """``count`` room types: ALFRED's four once each (a random few of them for a small house), then more
    bedrooms and bathrooms, in a random order."""
    base = ["LivingRoom", "Kitchen", "Bedroom", "Bathroom"]
    if count <= len(base):
        chosen = [base[int(i)] for i in sorted(rng.choice(len(base), size=count, replace=False))]
    else:
        chosen = base + [str(rng.choice(["Bedroom", "Bedroom", "Bathroom"])) for _ in range(count - len(base))]
    return [chosen[int(i)] for i in rng.permutation(len(chosen))]


def _names(types: list[str]) -> list[str]:
    """Room names: the type, numbered from the second of a type on (``Bedroom``, ``Bedroom 2``)."""
    seen: dict[str, int] = {}
    names = []
    for t in types:
        seen[t] = seen.get(t, 0) + 1
        names.append(t if seen[t] == 1 else f"{t} {seen[t]}")
    return names


def _door_at(rng: np.random.Generator, lo: float, hi: float) -> float:
    """Where a door way's first jamb goes along a shared span ``lo..hi`` (on a 5 cm step)."""
    a, b = lo + DOOR_MARGIN, hi - DOOR_MARGIN - DOOR_WIDTH
    if b < a:
        raise RuntimeError(f"no room for a door way between {lo} and {hi}")
    return round(float(np.round(rng.uniform(a, b) / 0.05) * 0.05), 2)


def _row(planned: list[PlannedRoom], rng: np.random.Generator) -> list[Doorway]:
    """Rooms side by side along x, their floors level with y = 0, each opening into the next."""
    x = 0.0
    for p in planned:
        p.x0 = x
        x += p.width + GAP
    doorways = []
    for a, b in zip(planned, planned[1:]):
        y = _door_at(rng, 0.0, min(a.depth, b.depth))
        a.doors.append((1, y))  # side 1 runs up x = width
        b.doors.append((3, round(b.depth - y - DOOR_WIDTH, 2)))  # side 3 runs down x = 0
        a.interior.add(1)
        b.interior.add(3)
        xa, xb = a.x0 + a.width, b.x0
        y1 = round(y + DOOR_WIDTH, 4)
        doorways.append(Doorway((a.name, b.name), ((xa, y), (xa, y1)), ((xb, y), (xb, y1))))
    return doorways


def _around_hallway(planned: list[PlannedRoom], rng: np.random.Generator) -> tuple[list[PlannedRoom], list[Doorway]]:
    """A hallway along x from the origin, the rooms below (first half) and above it, each opening into it."""
    below = planned[: (len(planned) + 1) // 2]
    above = planned[len(below):]
    for row in (below, above):
        x = 0.0
        for p in row:
            p.x0 = x
            x += p.width + GAP
    length = max(sum(p.width for p in row) + GAP * (len(row) - 1) for row in (below, above))
    hall = PlannedRoom("Hallway", "Hallway", 0.0, 0.0, length, HALLWAY_WIDTH)
    doorways = []
    for row, facing in ((below, 2), (above, 0)):
        for k, p in enumerate(row):
            x = _door_at(rng, p.x0, p.x0 + p.width)
            if facing == 2:  # below: the room's side 2 runs from (width, depth) back to (0, depth)
                p.y0 = -GAP - p.depth
                p.doors.append((2, round(p.x0 + p.width - x - DOOR_WIDTH, 2)))
                hall.doors.append((0, x))
                y_room, y_hall = -GAP, 0.0
            else:  # above: the room's side 0 runs from (0, 0) to (width, 0)
                p.y0 = HALLWAY_WIDTH + GAP
                p.doors.append((0, round(x - p.x0, 2)))
                hall.doors.append((2, round(length - x - DOOR_WIDTH, 2)))
                y_room, y_hall = HALLWAY_WIDTH + GAP, HALLWAY_WIDTH
            p.interior.add(facing)
            if k > 0:
                p.interior.add(3)
            if k < len(row) - 1:
                p.interior.add(1)
            x1 = round(x + DOOR_WIDTH, 4)
            doorways.append(Doorway((p.name, hall.name), ((x, y_room), (x1, y_room)), ((x, y_hall), (x1, y_hall))))
    hall.interior = {0, 2}
    return [hall, *planned], doorways


def _rect(p: PlannedRoom) -> tuple[tuple[float, float], ...]:
    x0, y0, x1, y1 = p.x0, p.y0, round(p.x0 + p.width, 4), round(p.y0 + p.depth, 4)
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


# --- furnishing ----------------------------------------------------------------------------
def furnish_room(planned: PlannedRoom, ceiling: float, style_split: str, seed: list[int]) -> RoomBuilder:
    """Furnish one room in its own frame by its type's recipe, with its door ways clear.

    A layout is kept when it holds every fixture the room's tasks need, the agent can reach each
    of them, and stand just inside each door way; else the next attempt's generator draws another.
    """
    from moca_sim.scene import recipes

    required = recipes.REQUIRED.get(planned.room_type, set())
    problem = ""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([*seed, attempt])
        shell = rect_shell(planned.width, planned.depth, tuple(planned.doors), ceiling, HOUSE_WALL)
        room = RoomBuilder(planned.room_type, shell, room_palette(rng, style_split), rng)
        room.interior_sides = frozenset(planned.interior)
        recipes.RECIPES[planned.room_type](room)
        missing = sorted(required - {f.object_type for f in room.fixtures})
        unreachable = [] if missing else room.unreachable_fixtures()
        blocked = [] if missing or unreachable else _blocked_doors(room)
        if not (missing or unreachable or blocked):
            if planned.room_type != "Hallway":
                room.spawn_objects({})
            return room
        problem = f"lacked {missing}, could not reach {unreachable} or stand inside door ways {blocked}"
    raise RuntimeError(f"{planned.name}: no layout in {MAX_ATTEMPTS} attempts (the last {problem})")


def _blocked_doors(room: RoomBuilder) -> list[tuple[int, float]]:
    """The door ways with no grid cell just inside them (one step in from the middle of the opening)."""
    from moca_sim.scene.navgrid import GRID_STEP, build_nav_grid

    grid = build_nav_grid(room.spec(0, "seen"))
    out = []
    for side_index, offset in room.shell.doors:
        side = room.shell.sides[side_index]
        inside = [side.point(a, GRID_STEP) for a in np.arange(offset + 0.2, offset + DOOR_WIDTH - 0.2 + 1e-9, 0.05)]
        cells = {(round(x / GRID_STEP), round(y / GRID_STEP)) for x, y in inside}
        if not any(c in grid for c in cells):
            out.append((side_index, offset))
    return out


def _moved(p: tuple[float, float], ox: float, oy: float) -> tuple[float, float]:
    return (round(p[0] + ox, 4), round(p[1] + oy, 4))


def _move_instances(instances: list[Instance], room: int, ox: float, oy: float, ids: set[str]) -> list[Instance]:
    """Move a room's instances to the house: positions, objectIds from them (unique in ``ids``), parents and
    styles (the room's own materials by their house names)."""
    renamed: dict[str, str] = {}
    moved = []
    for inst in instances:
        pos = (round(inst.pos[0] + ox, 4), round(inst.pos[1] + oy, 4), inst.pos[2])
        base = f"{inst.object_type}|{pos[0]:+06.2f}|{pos[2]:+06.2f}|{pos[1]:+06.2f}"
        oid, n = base, 1
        while oid in ids:
            oid, n = f"{base}|{n}", n + 1
        ids.add(oid)
        renamed[inst.object_id] = oid
        style = {role: name if name in SHARED_MATERIALS else room_material(room, name)
                 for role, name in inst.style.items()}
        moved.append(dataclasses.replace(inst, object_id=oid, pos=pos, style=style))
    return [dataclasses.replace(inst, parent=renamed[inst.parent]) if inst.parent is not None else inst
            for inst in moved]


# --- doors --------------------------------------------------------------------------------
def place_doors(spec: SceneSpec, palettes: list[dict[str, MaterialSpec]], seed: list[int]) -> SceneSpec:
    """``spec`` (a house without doors) with a door in some of its door ways.

    Door way ``k`` draws from its own generator (``seed`` + ``[78, k]``) whether it gets a door
    (:data:`DOOR_CHANCE`), whether that starts open (:data:`OPEN_CHANCE`), the room it opens into (of a
    room and the hallway, the room), a few shape seeds (each says which jamb it hinges at) and its style
    (from that room's palette, ``palettes[i]``). The first of those doors whose leaf sweeps clear of every
    cabinet door, drawer and house door already placed (:func:`~moca_sim.scene.doors.swept_rect`; in a row
    of rooms, the other room is tried next) is the door way's; none: no door. The doors are kept if, all open, the grid
    still walks through every door way and reaches every fixture it reached without them; else they are
    tried one by one and those that spoil either are left out.
    """
    before = _reachable_fixtures(spec, open_nav_grid(spec))
    sweeps = [r for inst in spec.fixtures if (r := swept_rect(inst)) is not None]
    chosen: list[tuple[int, Instance]] = []
    for k in range(len(spec.doorways)):
        for door in _doors_for(spec, k, palettes, np.random.default_rng([*seed, 78, k])):
            swing = swept_rect(door)
            if not any(swing.overlaps(other, SWING_MARGIN) for other in sweeps):
                chosen.append((k, door))
                sweeps.append(swing)
                break
    if not chosen:
        return spec
    spec_all = _with_doors(spec, chosen)
    if _doors_fit(spec_all, before):
        return spec_all
    kept: list[tuple[int, Instance]] = []
    for door in chosen:
        if _doors_fit(_with_doors(spec, [*kept, door]), before):
            kept.append(door)
    return _with_doors(spec, kept)


def _doors_for(spec: SceneSpec, k: int, palettes: list[dict[str, MaterialSpec]],
               rng: np.random.Generator) -> list[Instance]:
    """The doors door way ``k`` may have, best first (none if it draws no door): the room it opens into drawn
    (a hallway's door way: its room), each of :data:`DOOR_SHAPES` shape seeds, then the other room."""
    has, opens, side = rng.random() < DOOR_CHANCE, rng.random() < OPEN_CHANCE, int(rng.integers(2))
    shape_seeds = [int(rng.integers(2**31)) for _ in range(DOOR_SHAPES)]
    way = spec.doorways[k]
    names = [r.name for r in spec.rooms]
    rooms = [names.index(r) for r in way.rooms]
    hall = [i for i in rooms if spec.rooms[i].room_type == "Hallway"]
    fronts = [next(i for i in rooms if i not in hall)] if hall else [rooms[side], rooms[1 - side]]
    styles = {front: {role: name if name in SHARED_MATERIALS else room_material(front, name)
                      for role, name in draw_style(rng, palettes[front]).items()} for front in fronts}
    if not has:
        return []
    x0, y0, x1, y1 = way.rect
    cx, cy = round((x0 + x1) / 2, 4), round((y0 + y1) / 2, 4)
    along_x = abs(way.side_a[0][0] - way.side_b[0][0]) > 1e-9  # the passage runs along x (rooms side by side)
    size = (round(y1 - y0, 4), round(x1 - x0, 4), DOOR_HEIGHT) if along_x else (round(x1 - x0, 4),
                                                                                round(y1 - y0, 4), DOOR_HEIGHT)
    oid = f"{DOOR_CLASS}|{cx:+06.2f}|{0.0:+06.2f}|{cy:+06.2f}"
    out = []
    for front in fronts:
        fx = [p[0] for p in spec.rooms[front].footprint]
        fy = [p[1] for p in spec.rooms[front].footprint]
        if along_x:  # the door's front (local +y, where it opens) faces the room it opens into
            yaw = 270.0 if (min(fx) + max(fx)) / 2 > cx else 90.0
        else:
            yaw = 0.0 if (min(fy) + max(fy)) / 2 > cy else 180.0
        out += [Instance(oid, DOOR_CLASS, (cx, cy, 0.0), yaw, size, shape_seed, styles[front],
                         state={"isOpen": bool(opens)}) for shape_seed in shape_seeds]
    return out


def _with_doors(spec: SceneSpec, chosen: list[tuple[int, Instance]]) -> SceneSpec:
    """``spec`` with the doors ``chosen`` ((door way index, Door)) among its fixtures and named by their door ways."""
    by_way = {k: door for k, door in chosen}
    ways = tuple(dataclasses.replace(w, door=by_way[k].object_id) if k in by_way else w
                 for k, w in enumerate(spec.doorways))
    return dataclasses.replace(spec, fixtures=(*spec.fixtures, *(door for _, door in chosen)), doorways=ways)


def _doors_fit(spec: SceneSpec, before: set[str]) -> bool:
    """Whether, every door open, the grid walks through every door way and reaches the fixtures in ``before``."""
    grid = open_nav_grid(spec)
    return check_house(spec, grid).ok and before <= _reachable_fixtures(spec, grid)


def _reachable_fixtures(spec: SceneSpec, grid) -> set[str]:
    """The floor fixtures one can act on whose front's middle a grid cell lies within :data:`REACH` of (as
    :meth:`RoomBuilder.unreachable_fixtures` asks of a room)."""
    return reachable_fixtures(spec.fixtures, grid.points)


# --- checks --------------------------------------------------------------------------------
@dataclass(frozen=True)
class HouseReport:
    """What :func:`check_house` found: rooms with no grid cell, door ways the agent cannot walk through."""

    unreachable_rooms: tuple[str, ...]
    blocked_doorways: tuple[tuple[str, str], ...]

    @property
    def ok(self) -> bool:
        return not (self.unreachable_rooms or self.blocked_doorways)


def check_house(spec: SceneSpec, grid) -> HouseReport:
    """Whether the navigation grid (one connected component with every door open,
    :func:`moca_sim.scene.navgrid.open_nav_grid`; or a grid with some doors shut, whose door ways it then
    reports blocked) reaches into every room and walks through every door way: from a cell inside one of
    its rooms, over cells of its passage, to a cell inside the other."""
    step = grid.step
    cells = set(grid.cells)

    def inside(room: Room, c: tuple[int, int]) -> bool:
        return _strictly_inside(room.footprint, c[0] * step, c[1] * step)

    by_name = {room.name: room for room in spec.rooms}
    unreachable = tuple(room.name for room in spec.rooms if not any(inside(room, c) for c in cells))
    blocked = []
    for door in spec.doorways:
        x0, y0, x1, y1 = door.rect
        passage = {c for c in cells if x0 - 1e-9 <= c[0] * step <= x1 + 1e-9 and y0 - 1e-9 <= c[1] * step <= y1 + 1e-9}
        a, b = (by_name[name] for name in door.rooms)
        frontier = [c for c in passage if any(inside(a, n) for n in grid.neighbours(c))]
        reached = set(frontier)
        while frontier:
            c = frontier.pop()
            for n in grid.neighbours(c):
                if n in passage and n not in reached:
                    reached.add(n)
                    frontier.append(n)
        if not any(inside(b, n) for c in reached for n in grid.neighbours(c)):
            blocked.append(door.rooms)
    return HouseReport(unreachable, tuple(blocked))


def _strictly_inside(polygon, x: float, y: float) -> bool:
    """Whether a point lies inside a polygon and on none of its edges."""
    return inside_polygon(polygon, x, y, tol=0.0) and not any(
        abs((x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)) < 1e-9
        and min(x0, x1) - 1e-9 <= x <= max(x0, x1) + 1e-9 and min(y0, y1) - 1e-9 <= y <= max(y0, y1) + 1e-9
        for (x0, y0), (x1, y1) in zip(polygon, (*polygon[1:], polygon[0]), strict=True))
