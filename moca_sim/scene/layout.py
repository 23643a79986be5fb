"""Room shells: rectangular and L-shaped footprints of realistic sizes, walls and door ways."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from moca_sim.scene.geometry import Rect
from moca_sim.scene.spec import Opening, Wall

#: Room extents (width range, depth range) in metres and the chance of an L-shaped footprint.
ROOM_SIZES = {
    "Kitchen": ((4.0, 6.0), (3.6, 5.2), 0.35),
    "LivingRoom": ((4.8, 7.0), (4.0, 6.0), 0.35),
    "Bedroom": ((3.8, 5.4), (3.6, 5.0), 0.25),
    "Bathroom": ((2.6, 3.6), (2.3, 3.2), 0.0),
}
WALL_THICKNESS = 0.12
DOOR_WIDTH = 0.9
DOOR_HEIGHT = 2.1
DOOR_CLEARANCE = 1.0


@dataclass(frozen=True)
class WallSide:
    """One straight wall of the footprint: where it runs and which way the room lies."""

    index: int
    start: tuple[float, float]
    end: tuple[float, float]

    @cached_property
    def length(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    @cached_property
    def direction(self) -> tuple[float, float]:
        return ((self.end[0] - self.start[0]) / self.length, (self.end[1] - self.start[1]) / self.length)

    @cached_property
    def normal(self) -> tuple[float, float]:
        """The unit normal pointing into the room (the room is on the wall's left)."""
        dx, dy = self.direction
        return (-dy, dx)

    def point(self, offset: float, inward: float = 0.0) -> tuple[float, float]:
        """The point ``offset`` along the wall from its start and ``inward`` into the room."""
        (dx, dy), (nx, ny) = self.direction, self.normal
        return (self.start[0] + dx * offset + nx * inward, self.start[1] + dy * offset + ny * inward)

    def band(self, a: float, b: float, depth: float, inward: float = 0.0) -> Rect:
        """The rectangle over wall offsets ``a..b`` from ``inward`` to ``inward + depth`` into the room
        (walls are axis-aligned, so two opposite corners define it)."""
        (x0, y0), (x1, y1) = self.point(a, inward), self.point(b, inward + depth)
        return Rect(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))


@dataclass(frozen=True)
class Shell:
    """The empty room: footprint polygon, its walls, the door way and the notch of an L.

    A room of a house may have more door ways (``extra_doors``: (side, offset) pairs) and its
    walls the house's thickness.
    """

    width: float
    depth: float
    polygon: tuple[tuple[float, float], ...]
    sides: tuple[WallSide, ...]
    notch: Rect | None
    door_side: int
    door_offset: float
    ceiling_height: float
    extra_doors: tuple[tuple[int, float], ...] = ()
    wall_thickness: float = WALL_THICKNESS

    @property
    def doors(self) -> tuple[tuple[int, float], ...]:
        """Every door way, (side, offset along it)."""
        return ((self.door_side, self.door_offset), *self.extra_doors)

    def inside(self, rect: Rect) -> bool:
        """Whether a rectangle lies within the footprint."""
        if not Rect(0.0, 0.0, self.width, self.depth).contains(rect):
            return False
        return self.notch is None or not self.notch.overlaps(rect)

    def point_inside(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether a point lies in the footprint at least ``margin`` from every wall."""
        return self.inside(Rect(x - margin, y - margin, x + margin, y + margin))

    def door_clearance(self, door: tuple[int, float] | None = None) -> Rect:
        """The floor in front of a door way (the first one unless told) that must stay free."""
        side_index, offset = door or (self.door_side, self.door_offset)
        side = self.sides[side_index]
        return side.band(offset - 0.15, offset + DOOR_WIDTH + 0.15, DOOR_CLEARANCE)

    def walls(self) -> tuple[Wall, ...]:
        """The SceneSpec walls, the door ways as openings in their walls."""
        out = []
        for side in self.sides:
            offsets = sorted(offset for index, offset in self.doors if index == side.index)
            openings = tuple(Opening(round(offset, 3), DOOR_WIDTH, DOOR_HEIGHT) for offset in offsets)
            out.append(Wall(side.start, side.end, self.ceiling_height, self.wall_thickness, openings))
        return tuple(out)


def make_shell(room_type: str, rng: np.random.Generator, scale: tuple[float, float] = (1.0, 1.0)) -> Shell:
    """Draw a footprint (rectangle or L), its walls and a door way for ``room_type``.

    ``scale`` multiplies the low and the high end of the room type's width and depth ranges
    (:data:`ROOM_SIZES`): smaller or larger rooms for a curriculum.
    """
    (w0, w1), (d0, d1), p_l = ROOM_SIZES[room_type]
    lo, hi = scale
    w, d = grid_length(rng.uniform(w0 * lo, w1 * hi)), grid_length(rng.uniform(d0 * lo, d1 * hi))
    notch = None
    if rng.random() < p_l:
        a, b = grid_length(rng.uniform(0.25, 0.4) * w), grid_length(rng.uniform(0.25, 0.4) * d)
        notch = Rect(w - a, d - b, w, d)
        polygon = ((0.0, 0.0), (w, 0.0), (w, d - b), (w - a, d - b), (w - a, d), (0.0, d))
    else:
        polygon = ((0.0, 0.0), (w, 0.0), (w, d), (0.0, d))
    sides = tuple(WallSide(i, polygon[i], polygon[(i + 1) % len(polygon)]) for i in range(len(polygon)))
    candidates = [s.index for s in sides if s.length >= DOOR_WIDTH + 0.9]
    door_side = int(rng.choice(candidates))
    length = sides[door_side].length
    door_offset = round(float(rng.uniform(0.35, length - DOOR_WIDTH - 0.35)), 2)
    height = round(float(rng.uniform(2.5, 2.8)), 2)
    return Shell(w, d, polygon, sides, notch, door_side, door_offset, height)


def rect_shell(width: float, depth: float, doors: tuple[tuple[int, float], ...], ceiling_height: float,
               wall_thickness: float = WALL_THICKNESS) -> Shell:
    """A rectangular room ``width × depth`` with its corner at the origin and door ways at ``doors``
    ((side, offset) pairs; sides 0–3 run along y = 0, x = width, y = depth, x = 0, counter-clockwise)."""
    polygon = ((0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth))
    sides = tuple(WallSide(i, polygon[i], polygon[(i + 1) % 4]) for i in range(4))
    (side, offset), *extra = doors
    return Shell(width, depth, polygon, sides, None, side, offset, ceiling_height, tuple(extra), wall_thickness)


def grid_length(v: float) -> float:
    """Round a room extent to whole 0.25 m grid steps, so the grid fits the room exactly."""
    return float(round(v / 0.25) * 0.25)
