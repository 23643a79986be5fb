"""Which rooms of a house can be seen from a point: through the door ways, in the floor plan.

Walls run from the floor to the ceiling and a door way is an opening through the two walls
between neighbouring rooms, so a room beyond a door way can be seen from a point only along the
directions that pass both of its jambs' openings (the room's and its neighbour's): the arc of
directions narrows through each door way in turn (the classic portal test, in 2D). What is
returned is a superset of what a camera there can see (heights are ignored), so hiding every
other room changes no pixel of a frame, and a frame of a house costs about what its visible
rooms cost. A door way whose door is shut (``closed``: the doors' objectIds) is a wall to sight: its
leaf and frame close every line through it (:mod:`moca_sim.catalog.shapes.doors`), so what stands in the
room beyond cannot show; the walls lining the passage still may, in the gaps beside the leaf.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from moca_sim.scene.spec import EDGE_TOL, SceneSpec, inside_polygon

#: A full circle of directions: no narrowing yet.
FULL = (-math.inf, math.inf)
TAU = 2 * math.pi


@dataclass(frozen=True)
class Portal:
    """One way through a door way: from room ``src`` into room ``dst`` past two openings (segment pairs), the
    one in ``src``'s wall first; ``door`` the objectId of the door in the door way (None: none)."""

    src: int
    dst: int
    openings: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    rect: tuple[float, float, float, float]
    door: str | None = None


def portals(spec: SceneSpec) -> list[Portal]:
    """Both ways through every door way of a house."""
    names = [room.name for room in spec.rooms]
    out = []
    for door in spec.doorways:
        a, b = (names.index(r) for r in door.rooms)
        openings = (door.side_a, door.side_b)
        out += [Portal(a, b, openings, door.rect, door.door), Portal(b, a, openings[::-1], door.rect, door.door)]
    return out


def rooms_at(spec: SceneSpec, x: float, y: float) -> set[int]:
    """The rooms a point lies in: the room whose footprint holds it, both rooms of a door way it stands in."""
    here = {k for k, room in enumerate(spec.rooms) if inside_polygon(room.footprint, x, y)}
    names = [room.name for room in spec.rooms]
    for door in spec.doorways:
        x0, y0, x1, y1 = door.rect
        if x0 - EDGE_TOL <= x <= x1 + EDGE_TOL and y0 - EDGE_TOL <= y <= y1 + EDGE_TOL:
            here |= {names.index(r) for r in door.rooms}
    return here


def visible_rooms(spec: SceneSpec, x: float, y: float, arc: tuple[float, float] = FULL,
                  ways: list[Portal] | None = None, closed: Collection[str] = ()) -> frozenset[int]:
    """The rooms of a house whose walls can be seen from ``(x, y)`` looking along ``arc`` (see :func:`sight`)."""
    return sight(spec, x, y, arc, ways, closed)[0]


def sight(spec: SceneSpec, x: float, y: float, arc: tuple[float, float] = FULL,
          ways: list[Portal] | None = None,
          closed: Collection[str] = ()) -> tuple[frozenset[int], dict[int, list[tuple[float, float]]]]:
    """The rooms of a house that can be seen from ``(x, y)`` looking along the directions in ``arc``
    (radians, counter-clockwise from +x, ``lo <= hi``; :data:`FULL` for every direction).

    Returns the rooms whose walls may be seen and, for each room, the arcs of directions along which
    what stands in it may be seen. The rooms the point lies in always count, with all of ``arc``;
    from each, a direction that passes a door way's first opening sees the next room's walls
    (they line the passage), and the directions that pass both openings (:func:`portals`, or
    ``ways`` computed once) see into that room and go on through it to the ones beyond; none passes a
    door way whose door is shut (its objectId in ``closed``), though the passage's walls still show in the
    gaps beside its leaf. A point nowhere in the house sees every room along every direction.
    """
    ways = portals(spec) if ways is None else ways
    start = rooms_at(spec, x, y)
    if not start:
        every = range(len(spec.rooms))
        return frozenset(every), {k: [FULL] for k in every}
    seen = set(start)
    arcs: dict[int, list[tuple[float, float]]] = {room: [arc] for room in start}
    stack = [(room, arc, frozenset([room])) for room in sorted(start)]
    while stack:
        room, view, path = stack.pop()
        for way in ways:
            if way.src != room or way.dst in path:
                continue
            x0, y0, x1, y1 = way.rect
            if x0 - EDGE_TOL <= x <= x1 + EDGE_TOL and y0 - EDGE_TOL <= y <= y1 + EDGE_TOL:
                near = through = view  # standing in the passage: both rooms are in sight
            else:
                (a0, b0), (a1, b1) = way.openings
                near = _intersect(view, _arc(x, y, a0, b0))
                through = None if near is None else _intersect(near, _arc(x, y, a1, b1))
            if near is None:
                continue
            if way.door is not None and way.door in closed:
                through = None  # the shut leaf: the passage's walls show beside it, nothing beyond
            seen.add(way.dst)  # past its own opening: the passage, lined by the next room's walls, is in sight
            if through is not None:  # past both: the room beyond, and what lies beyond it
                arcs.setdefault(way.dst, []).append(through)
                stack.append((way.dst, through, path | {way.dst}))
    return frozenset(seen), arcs


def boxes_in_sight(x: float, y: float, boxes: np.ndarray, rooms: np.ndarray,
                   arcs: dict[int, list[tuple[float, float]]]) -> np.ndarray:
    """Which floor-plan boxes ``(N, 4)`` (x0, y0, x1, y1), each in room ``rooms[k]``, some direction from ``(x, y)``
    in that room's ``arcs`` (:func:`sight`) meets: those whose angular extent overlaps one of its room's arcs, and
    any box around the point. A box in no room (−1) always counts."""
    out = rooms < 0
    if not len(boxes):
        return out
    corners = np.stack([boxes[:, [0, 1]], boxes[:, [2, 1]], boxes[:, [2, 3]], boxes[:, [0, 3]]], axis=1)
    centre = np.arctan2((boxes[:, 1] + boxes[:, 3]) / 2 - y, (boxes[:, 0] + boxes[:, 2]) / 2 - x)
    rel = (np.arctan2(corners[..., 1] - y, corners[..., 0] - x) - centre[:, None] + np.pi) % TAU - np.pi
    lo, hi = centre + rel.min(axis=1), centre + rel.max(axis=1)
    near = ((boxes[:, 0] <= x) & (x <= boxes[:, 2]) & (boxes[:, 1] <= y) & (y <= boxes[:, 3])) | (hi - lo >= np.pi)
    for room, room_arcs in arcs.items():
        member = rooms == room
        hit = near.copy()
        for a0, a1 in room_arcs:
            if (a0, a1) == FULL:
                hit[:] = True
                break
            for turn in (-TAU, 0.0, TAU):
                hit |= (lo + turn <= a1) & (hi + turn >= a0)
        out |= member & hit
    return out


def _arc(x: float, y: float, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """The directions from ``(x, y)`` that cross the segment ``a``–``b`` (the shorter arc between its ends)."""
    ta = math.atan2(a[1] - y, a[0] - x)
    tb = math.atan2(b[1] - y, b[0] - x)
    d = (tb - ta + math.pi) % TAU - math.pi
    return (ta, ta + d) if d >= 0 else (tb, tb - d)


def _intersect(p: tuple[float, float], q: tuple[float, float]) -> tuple[float, float] | None:
    """The directions in both arcs (the span of their overlaps, so never less than the true answer), or None."""
    if p == FULL:
        return q
    if q == FULL:
        return p
    pieces = []
    for turn in (-TAU, 0.0, TAU):
        lo, hi = max(p[0], q[0] + turn), min(p[1], q[1] + turn)
        if lo <= hi:
            pieces.append((lo, hi))
    if not pieces:
        return None
    return (min(lo for lo, _ in pieces), max(hi for _, hi in pieces))
