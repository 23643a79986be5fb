"""The room generator: ``generate_scene(room_type, seed, style_split) -> SceneSpec``.

Generation is a pure function of its three inputs: one ``numpy`` generator seeded from them
draws the shell (:mod:`layout`), the palette (:mod:`moca_sim.catalog.materials`), the furniture
by the room type's recipe (:mod:`recipes`) and the small objects on and in the receptacles that
accept them. Every float is rounded, so the same inputs give byte-identical JSON.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.catalog.classes import alfred_tables, check_room_type, classes_in_room
from moca_sim.catalog.materials import MaterialSpec, check_split, draw_style, room_palette
from moca_sim.catalog.parts import Shape, Surface
from moca_sim.catalog.shapes.registry import make_shape
from moca_sim.errors import InvalidValueError
from moca_sim.scene.floorplan import FloorPlan, Spot
from moca_sim.scene.geometry import Rect, footprint, front_direction, to_world, yaw_matrix
from moca_sim.scene.layout import Shell, make_shell
from moca_sim.scene.spec import ROOM_SPEC_VERSION, Instance, Light, SceneSpec

_ROOM_INDEX = {"Kitchen": 0, "LivingRoom": 1, "Bedroom": 2, "Bathroom": 3}
#: Layouts drawn (each from its own sub-seed) until one holds every fixture the room requires.
MAX_ATTEMPTS = 20
#: How near the agent must be able to stand to the middle of a fixture's front (metres).
REACH = 1.0
#: Wall items that belong on an outside wall (in a house, never on a wall shared with another room).
OUTSIDE_WALL_ITEMS = ("Window", "Blinds", "Curtains")
#: How many small objects a room of each type holds, the required ones included, unless asked otherwise.
OBJECTS_PER_ROOM = {"Kitchen": 34, "LivingRoom": 26, "Bedroom": 24, "Bathroom": 18}


def scene_id(room_type: str, seed: int, style_split: str) -> str:
    """The scene's name, e.g. ``Kitchen_17_unseen``."""
    return f"{room_type}_{seed}_{style_split}"


def generate_scene(room_type: str, seed: int, style_split: str = "seen", require: dict[str, int] | None = None,
                   objects_seed: int | None = None, distractors: int | None = None, exactly: Collection[str] = (),
                   room_scale: tuple[float, float] = (1.0, 1.0)) -> SceneSpec:
    """Generate one furnished room of ``room_type`` (Kitchen, LivingRoom, Bedroom, Bathroom).

    ``require`` asks for at least that many instances of some object classes (a task's targets:
    1–4 copies of the object, its movable receptacle, a knife); they are placed first. A class
    that cannot be placed that often raises an error.

    ``objects_seed``, if given, draws the small objects from their own seed while the room, its
    fixtures and its materials stay those of ``seed``: the same floor plan, differently
    populated, as ALFRED's trials of one scene are.

    The difficulty knobs of curricula: ``distractors`` is how many small objects to spread after
    the required ones (as many as fit, up to that; None: the room type's usual number, filling
    the room to :data:`OBJECTS_PER_ROOM`); ``exactly`` names required classes the room then holds
    exactly as many of as required (the distractors add none); ``room_scale`` multiplies the low
    and high ends of the room type's size ranges (:func:`layout.make_shell`).

    A layout that misses a fixture the room's tasks need (:data:`recipes.REQUIRED`) is drawn
    again from the next sub-seed, so the result is still a pure function of the inputs.
    """
    from moca_sim.scene import recipes

    check_room_type(room_type)
    check_split(style_split)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError(f"seed must be a non-negative integer, got {seed!r}")
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([int(seed), _ROOM_INDEX[room_type], style_split == "unseen", attempt])
        room = RoomBuilder(room_type, make_shell(room_type, rng, room_scale), room_palette(rng, style_split), rng)
        recipes.RECIPES[room_type](room)
        placed = {f.object_type for f in room.fixtures}
        missing = sorted(recipes.REQUIRED[room_type] - placed)
        unreachable = [] if missing else room.unreachable_fixtures()
        if not missing and not unreachable:
            if objects_seed is not None:
                room.rng = np.random.default_rng([int(seed), _ROOM_INDEX[room_type], style_split == "unseen", attempt,
                                                  1, int(objects_seed)])
            room.spawn_objects(require or {}, distractors, exactly)
            return room.spec(int(seed), style_split)
    raise RuntimeError(f"{scene_id(room_type, seed, style_split)}: no layout in {MAX_ATTEMPTS} attempts "
                       f"(last one lacked {missing} or could not reach {unreachable})")


@dataclass
class PlacedSurface:
    """A surface of a placed instance, in world coordinates, and what already stands on it."""

    host: Instance
    surface: Surface
    center: tuple[float, float, float]
    yaw: float
    clearance: float
    taken: list[Rect] = field(default_factory=list)


class RoomBuilder:
    """The mutable state of one room while it is being furnished (used by the recipes)."""

    def __init__(self, room_type: str, shell: Shell, palette: dict[str, MaterialSpec], rng: np.random.Generator):
        self.room_type, self.shell, self.palette, self.rng = room_type, shell, palette, rng
        self.plan = FloorPlan(shell)
        self.fixtures: list[Instance] = []
        self.objects: list[Instance] = []
        self.surfaces: list[PlacedSurface] = []
        self.spots: dict[str, Spot] = {}
        self._ids: set[str] = set()
        self._shapes: dict[str, Shape] = {}
        #: Walls shared with another room of a house: no window (nor blinds or curtains) hangs on them.
        self.interior_sides: frozenset[int] = frozenset()

    # --- instances -------------------------------------------------------------------------
    def size_of(self, object_type: str) -> tuple[float, float, float]:
        """Draw a size for a class within its range."""
        return get_class(object_type).sample_size(self.rng)

    def add(self, object_type: str, pos, yaw: float, size, parent: str | None = None, state: dict | None = None,
            headroom: float = np.inf) -> Instance:
        """Add an instance (and, for a fixture, the parts its shape mounts) to the room.

        ``headroom`` is the free height above the instance's bottom where it stands (under a
        shelf, say): its own surfaces offer no more than that.
        """
        cls = get_class(object_type)
        pos = tuple(round(float(v), 4) for v in pos)
        yaw = float(round(yaw, 2) % 360)
        size = tuple(round(float(v), 4) for v in size)
        inst = Instance(
            object_id=self._object_id(object_type, pos),
            object_type=object_type,
            pos=pos,
            yaw=yaw,
            size=size,
            shape_seed=int(self.rng.integers(2**31)),
            style=draw_style(self.rng, self.palette),
            parent=parent,
            state=dict(state or _initial_state(cls, self.rng)),
        )
        shape = make_shape(object_type, size, inst.shape_seed)
        self._shapes[inst.object_id] = shape
        (self.objects if cls.kind == "object" else self.fixtures).append(inst)
        for surface in shape.surfaces:
            self._add_surface(inst, surface, (0.0, 0.0, 0.0), headroom)
        for link in shape.links:
            for surface in link.surfaces:
                self._add_surface(inst, surface, link.anchor, headroom)
        for mount in shape.mounts:
            self.add(mount.object_type, to_world(pos, yaw, mount.center), yaw, mount.size, parent=inst.object_id)
        return inst

    def shape(self, inst: Instance) -> Shape:
        """The shape an instance was generated with."""
        return self._shapes[inst.object_id]

    def _object_id(self, object_type: str, pos) -> str:
        base = f"{object_type}|{pos[0]:+06.2f}|{pos[2]:+06.2f}|{pos[1]:+06.2f}"
        oid, n = base, 1
        while oid in self._ids:
            oid, n = f"{base}|{n}", n + 1
        self._ids.add(oid)
        return oid

    def _add_surface(self, inst: Instance, surface: Surface, offset, headroom: float) -> None:
        local = tuple(a + b for a, b in zip(surface.center, offset))
        clearance = min(surface.clearance, headroom - local[2])
        self.surfaces.append(PlacedSurface(inst, surface, to_world(inst.pos, inst.yaw, local), inst.yaw, clearance))

    # --- placing fixtures ------------------------------------------------------------------
    def pick(self, spots: list[Spot]) -> Spot | None:
        """Draw one of the candidate spots, or None if there are none."""
        return spots[int(self.rng.integers(len(spots)))] if spots else None

    def place_at_wall(self, object_type: str, size=None, clear: float = 0.7, sides: list[int] | None = None,
                      prefer_corner: bool = False, state: dict | None = None) -> Instance | None:
        """Stand a fixture against a wall with a clear zone of depth ``clear`` in front of it."""
        size = size or self.size_of(object_type)
        spots = self.plan.wall_spots(size[0], size[1], clear, sides)
        if prefer_corner and spots:
            ends = [s for s in spots if s.span[0] < 0.1 or s.span[1] > self.shell.sides[s.side].length - 0.1]
            spots = ends or spots
        return self._take(object_type, self.pick(spots), size, state)

    def place_free(self, object_type: str, size=None, margin: float = 0.7, yaw: float | None = None) -> Instance | None:
        """Stand a fixture in the open with ``margin`` clear all round."""
        size = size or self.size_of(object_type)
        yaw = float(self.rng.choice([0.0, 90.0])) if yaw is None else yaw
        return self._take(object_type, self.pick(self.plan.free_spots(size[0], size[1], yaw, margin)), size)

    def _take(self, object_type: str, spot: Spot | None, size, state: dict | None = None) -> Instance | None:
        """Add a fixture at a spot found on the floor plan, recording what it takes."""
        if spot is None:
            return None
        inst = self.add(object_type, spot.pos, spot.yaw, size, state=state)
        mounts = self.shape(inst).mounts  # a shower screen on a bathtub's rim stands higher than the tub
        self.plan.take(spot, max([size[2]] + [m.center[2] + m.size[2] for m in mounts]))
        self.spots[inst.object_id] = spot
        return inst

    def place_beside(
        self, anchor: Instance, object_type: str, side: float, size=None, clear: float = 0.6
    ) -> Instance | None:
        """Stand a fixture against the same wall right beside ``anchor`` (``side`` −1 left, +1 right)."""
        size = size or self.size_of(object_type)
        rot = yaw_matrix(anchor.yaw)
        offset = side * (anchor.size[0] / 2 + size[0] / 2 + 0.03)
        back = -anchor.size[1] / 2 + size[1] / 2
        xy = rot @ np.array([offset, back]) + np.asarray(anchor.pos[:2])
        spot = self.spots.get(anchor.object_id)
        inst = self._place_rotated(object_type, (xy[0], xy[1], 0.0), anchor.yaw, size, clear)
        if inst is not None and spot is not None:
            self.spots[inst.object_id] = Spot(inst.pos, inst.yaw, self.spots[inst.object_id].footprint, None, spot.side)
        return inst

    def wall_side(self, inst: Instance) -> int | None:
        """The wall a fixture was stood against, if any."""
        spot = self.spots.get(inst.object_id)
        return None if spot is None else spot.side

    def place_in_front(self, anchor: Instance, object_type: str, gap: float, size=None, turn: float = 180.0,
                       behind: bool = False) -> Instance | None:
        """Stand a fixture in ``anchor``'s clear zone, ``gap`` from its front (or back), turned by ``turn``.

        A coffee table before a sofa, a chair at a desk or at either side of a table.
        """
        size = size or self.size_of(object_type)
        sign = -1.0 if behind else 1.0
        rot = yaw_matrix(anchor.yaw)
        xy = rot @ np.array([0.0, sign * (anchor.size[1] / 2 + gap + size[1] / 2)]) + np.asarray(anchor.pos[:2])
        yaw = anchor.yaw + turn + (180.0 if behind else 0.0)
        spot = self.spots.get(anchor.object_id)
        ignore = (spot.clearance,) if spot is not None and spot.clearance is not None else ()
        return self._place_rotated(object_type, (xy[0], xy[1], 0.0), yaw, size, 0.0, ignore)

    def _place_rotated(self, object_type, pos, yaw, size, clear, ignore: tuple[Rect, ...] = ()) -> Instance | None:
        fp = footprint(pos, yaw, size)
        clearance = None
        if clear > 0:
            fx, fy = front_direction(yaw)
            cpos = (pos[0] + fx * (size[1] + clear) / 2, pos[1] + fy * (size[1] + clear) / 2, 0.0)
            clearance = footprint(cpos, yaw, (size[0], clear, 0.0))
        if not self.plan.fits(fp, clearance, ignore_clear=ignore):
            return None
        return self._take(object_type, Spot(pos, yaw, fp, clearance), size)

    def place_on_wall(self, object_type: str, z_range: tuple[float, float], size=None, sides: list[int] | None = None,
                      below: float = 0.0) -> Instance | None:
        """Hang a wall item with its bottom edge at a height drawn from ``z_range``.

        ``below`` keeps that much wall free under it, for what will hang from it.
        """
        size = size or self.size_of(object_type)
        z0 = round(float(self.rng.uniform(*z_range)), 3)
        if self.interior_sides and object_type in OUTSIDE_WALL_ITEMS:
            sides = [s.index for s in self.shell.sides if s.index not in self.interior_sides
                     and (sides is None or s.index in sides)]
        spot = self.pick(self.plan.wall_item_spots(size[0], size[1], z0, z0 + size[2], sides, below))
        if spot is None:
            return None
        self.plan.take_wall_item(spot, z0 - below, z0 + size[2])
        inst = self.add(object_type, spot.pos, spot.yaw, size)
        self.spots[inst.object_id] = spot
        return inst

    def place_on(self, host: Instance, object_type: str, size=None, back: bool = True, parent: bool = True,
                 side_margin: float = 0.0) -> Instance | None:
        """Stand an appliance or object on one of ``host``'s open surfaces, facing its front.

        ``side_margin`` keeps it that far from the surface's ends (room for a door to swing).
        """
        size = size or self.size_of(object_type)
        for placed in self._host_surfaces(host):
            spot = self._surface_spot(placed, size, yaw=0.0, back=back, side_margin=side_margin)
            if spot is not None:
                inst = self.add(object_type, spot, placed.yaw, size, parent=host.object_id if parent else None)
                # what stands on a fixture makes it taller: wall items must clear it too
                self.plan.taken.append(footprint(inst.pos, inst.yaw, inst.size))
                self.plan.heights.append(inst.pos[2] + inst.size[2])
                return inst
        return None

    # --- small objects ---------------------------------------------------------------------
    def spawn_objects(self, require: dict[str, int], distractors: int | None = None,
                      exactly: Collection[str] = ()) -> None:
        """Spread the room's small objects over the receptacles that accept them.

        Required classes come first, as many as asked. Then ``distractors`` more (None: up to the
        room type's :data:`OBJECTS_PER_ROOM` in all): classes are visited in a seeded order,
        cycling, so every class of the room appears often; at most ``max_instances_per_class``
        copies of a class, and none of the classes in ``exactly``; movable receptacles that were
        placed may receive objects in turn.
        """
        pool = [c.name for c in classes_in_room(self.room_type, "object") if not c.name.endswith(("Sliced", "Cracked"))]
        cap = alfred_tables()["simulator_settings"]["max_instances_per_class"]
        counts = dict.fromkeys(pool, 0)
        for name, n in sorted(require.items()):
            cls = get_class(name)
            if cls.kind != "object":
                raise InvalidValueError(f"require asks for {name}, which is not a small object (it is a {cls.kind})")
            placed = 0
            for _ in range(8 * n):
                if placed >= n:
                    break
                placed += self._spawn_one(name)
            if placed < n:
                raise InvalidValueError(f"{self.room_type}: could place only {placed} of the {n} {name} required")
            counts[name] = placed
        for name in exactly:
            counts[name] = cap
        target = OBJECTS_PER_ROOM[self.room_type] if distractors is None else len(self.objects) + distractors
        order = list(self.rng.permutation(pool))
        attempts = 0
        while len(self.objects) < target and attempts < 4 * target:
            name = str(order[attempts % len(order)])
            attempts += 1
            if counts[name] >= cap:
                continue
            if self._spawn_one(name):
                counts[name] += 1

    def _spawn_one(self, object_type: str) -> bool:
        size = self.size_of(object_type)
        seed = int(self.rng.integers(2**31))
        shape = make_shape(object_type, size, seed)
        hangs = shape.rest_offset > 0.0  # towels start on their holders' bars, nowhere else
        swing = size[1] if any(link.joint == "hinge" for link in shape.links) else 0.0  # a lid opens upright
        hosts = [p for p in self.surfaces if object_type in get_class(p.host.object_type).accepts
                 and (p.surface.bar or not hangs) and (not swing or p.clearance >= size[2] + swing)]
        if not hosts:
            return False
        for i in self.rng.permutation(len(hosts)):
            placed = hosts[int(i)]
            yaw = 0.0 if placed.surface.bar else float(self.rng.choice([0.0, 90.0, 180.0, 270.0]))
            spot = self._surface_spot(placed, size, yaw, back=False, shape=shape)
            if spot is not None:
                headroom = placed.center[2] + placed.clearance - spot[2]
                self.add(object_type, spot, placed.yaw + yaw, size, parent=placed.host.object_id, headroom=headroom)
                return True
        return False

    def _host_surfaces(self, host: Instance) -> list[PlacedSurface]:
        return [p for p in self.surfaces if p.host is host and not p.surface.enclosed]

    def _surface_spot(self, placed: PlacedSurface, size, yaw: float, back: bool, shape: Shape | None = None,
                      side_margin: float = 0.0):
        """A free bottom-centre position for a ``size`` box on a placed surface, or None."""
        s = placed.surface
        w, d = (size[0], size[1]) if round(yaw) % 180 == 0 else (size[1], size[0])
        hanging = s.bar and shape is not None and shape.rest_offset > 0.0
        rest = shape.rest_offset if hanging else 0.0  # a towel over a bar hangs down both sides
        if (
            size[2] - rest > placed.clearance
            or w + 2 * side_margin > 2 * s.half[0]
            or (d > 2 * s.half[1] and not hanging)
        ):
            return None
        hx, hy = s.half[0] - w / 2 - side_margin, max(0.0, s.half[1] - d / 2)
        for _ in range(12):
            lx = float(self.rng.uniform(-hx, hx))
            # in a cabinet, drawer or fridge, things stand in its front half, where an agent that
            # opens it can see them from eye height (at the back of a low shelf they would be hidden)
            ly = -hy if back else (0.0 if hanging else float(self.rng.uniform(0.0 if s.enclosed else -hy, hy)))
            rect = Rect(lx - w / 2, ly - d / 2, lx + w / 2, ly + d / 2)
            if any(rect.overlaps(t, 0.01) for t in placed.taken):
                continue
            placed.taken.append(rect)
            rot = yaw_matrix(placed.yaw)
            xy = rot @ np.array([lx, ly]) + np.asarray(placed.center[:2])
            z = placed.center[2] - rest + 0.002
            return (float(xy[0]), float(xy[1]), z)
        return None

    def unreachable_fixtures(self) -> list[str]:
        """Floor fixtures the agent could not stand in front of (within ``REACH`` of their front's middle)."""
        from moca_sim.scene.navgrid import build_nav_grid

        reachable = reachable_fixtures(self.fixtures, build_nav_grid(self.spec(0, "seen")).points)
        return [k for k in floor_fixture_fronts(self.fixtures) if k not in reachable]

    # --- output ----------------------------------------------------------------------------
    def lights(self) -> tuple[Light, ...]:
        """A soft key light from above plus ceiling lamps spread over the room."""
        h = self.shell.ceiling_height
        out = [
            Light(
                (self.shell.width / 2, self.shell.depth / 2, h + 2.0),
                (0.3, 0.2, -1.0),
                (0.45, 0.45, 0.42),
                directional=True,
            )
        ]
        nx = 2 if self.shell.width > 4.5 else 1
        for i in range(nx):
            x = self.shell.width * (i + 0.5) / nx
            out.append(
                Light((round(x, 3), round(self.shell.depth / 2, 3), h - 0.3), (0.0, 0.0, -1.0), (0.35, 0.34, 0.3))
            )
        return tuple(out)

    def spec(self, seed: int, style_split: str) -> SceneSpec:
        """The finished SceneSpec."""
        return SceneSpec(
            version=ROOM_SPEC_VERSION,
            scene_id=scene_id(self.room_type, seed, style_split),
            room_type=self.room_type,
            seed=seed,
            style_split=style_split,
            footprint=self.shell.polygon,
            walls=self.shell.walls(),
            ceiling_height=self.shell.ceiling_height,
            materials=self.palette,
            lights=self.lights(),
            fixtures=tuple(self.fixtures),
            objects=tuple(self.objects),
        )


def _initial_state(cls, rng: np.random.Generator) -> dict[str, bool]:
    """ALFRED's initial state flags for a new instance of ``cls``."""
    state: dict[str, bool] = {}
    if cls.openable:
        state["isOpen"] = False
    if cls.toggleable:
        state["isToggled"] = False
    if cls.dirtyable:
        state["isDirty"] = bool(rng.random() < 0.3)
    return state



def single_instance_scene(object_type: str, seed: int = 0, style_split: str = "seen") -> SceneSpec:
    """A bare 4 m floor with one instance of ``object_type`` (and the parts it mounts) at its centre.

    Used to show and test each catalog class on its own; an object stands on the floor, a wall
    item hangs at 1 m as if on a wall.
    """
    cls = get_class(object_type)
    check_split(style_split)
    rng = np.random.default_rng([int(seed), 99])
    square = ((0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0))
    shell = Shell(4.0, 4.0, square, (), None, 0, 0.0, 2.6)
    room = RoomBuilder("Kitchen", shell, room_palette(rng, style_split), rng)
    size = cls.sample_size(rng)
    z = 1.0 if cls.kind == "wall" else 0.0
    room.add(object_type, (2.0, 2.0, z), 0.0, size)
    spec = room.spec(int(seed), style_split)
    return dataclasses.replace(spec, scene_id=f"{object_type}_{seed}_{style_split}", walls=())


def floor_fixture_fronts(fixtures) -> dict[str, np.ndarray]:
    """The middle of the front of each floor fixture one can act on (objectId -> (x, y)), where the agent
    stands to act on it."""
    fronts = {}
    for f in fixtures:
        cls = get_class(f.object_type)
        if f.parent is None and cls.kind == "fixture" and cls.interactable:
            fx, fy = front_direction(f.yaw)
            fronts[f.object_id] = np.array([f.pos[0] + fx * f.size[1] / 2, f.pos[1] + fy * f.size[1] / 2])
    return fronts


def reachable_fixtures(fixtures, points: np.ndarray) -> set[str]:
    """The floor fixtures (:func:`floor_fixture_fronts`) whose front lies within :data:`REACH` of a grid point."""
    return {k for k, front in floor_fixture_fronts(fixtures).items()
            if points.size and np.linalg.norm(points - front, axis=1).min() <= REACH}
