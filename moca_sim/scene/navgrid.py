"""The navigation grid: the 0.25 m lattice of floor positions where the agent can stand.

A position is standable when a disc of the agent's radius (0.2 m) around it lies inside the
footprint and clear of everything that stands on the floor; the grid keeps the connected
component (4-neighbour moves) around the room's centre, as ALFRED's reachable positions.

Doors (:mod:`moca_sim.scene.doors`) are taken in two steps, so that a door that opens or closes
changes only the cells its leaf takes: :func:`open_nav_grid` is the connected component with every
door open (each open leaf, square to its wall, is an obstacle like any other), and
:func:`with_doors` then takes out, for each closed door, the cells of its door way's passage and
those its closed leaf comes within the agent's radius of. A closed door thus blocks its door way
and an open one does not; the rooms beyond a closed door keep their cells (the agent may stand
there, and reaches them once the door is open again). :func:`build_nav_grid` is both steps, with
the doors as the spec says they start (or as ``doors=`` says they are).
"""

from __future__ import annotations

from collections import OrderedDict, deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.scene.doors import DOOR_KIND, door_states, doors, doorway_of, leaf_rect
from moca_sim.scene.geometry import Rect, footprint
from moca_sim.scene.spec import SceneSpec, inside_polygon

GRID_STEP = 0.25
AGENT_RADIUS = 0.2
FLOOR_CONTACT = 0.3  # things whose bottom is lower than this stand on the floor


@dataclass(frozen=True)
class NavGrid:
    """Standable, connected grid positions: ``cells[k] = (i, j)`` at ``(i·step, j·step)`` metres."""

    step: float
    cells: tuple[tuple[int, int], ...]

    @property
    def points(self) -> np.ndarray:
        """The positions in metres, (N, 2)."""
        return np.asarray(self.cells, dtype=float).reshape(-1, 2) * self.step

    def __contains__(self, cell: tuple[int, int]) -> bool:
        return cell in self._set

    @cached_property
    def _set(self) -> frozenset:
        return frozenset(self.cells)

    @cached_property
    def hops_memo(self) -> OrderedDict:
        """:func:`moca_sim.tasks.navigation.geodesic_hops`'s answers on this grid, by goal cells (the grid is
        immutable, so they hold for its life)."""
        return OrderedDict()

    @cached_property
    def pose_memo(self) -> OrderedDict:
        """:func:`moca_sim.expert.navigation.pose_distances`'s answers on this grid, by goal cell and rotation."""
        return OrderedDict()

    def neighbours(self, cell: tuple[int, int]) -> list[tuple[int, int]]:
        """The grid cells one step away that are standable."""
        i, j = cell
        s = self._set
        return [c for c in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)) if c in s]


def remembered(memo: OrderedDict, key, compute: Callable[[], dict], limit: int) -> Mapping:
    """``memo[key]``, computed by ``compute()`` the first time, read-only; ``memo`` keeps its last ``limit`` keys
    (a grid's memos: the grid is immutable, so an answer holds for its life)."""
    if key in memo:
        memo.move_to_end(key)
    else:
        memo[key] = compute()
        if len(memo) > limit:
            memo.popitem(last=False)
    return MappingProxyType(memo[key])


def floor_obstacles(spec: SceneSpec) -> list[Rect]:
    """Floor-plan boxes of everything that stands on the floor, each door's leaf where it stands open."""
    out = []
    for inst in spec.instances:
        kind = get_class(inst.object_type).kind
        if kind == DOOR_KIND:
            out.append(leaf_rect(inst, True))
        elif kind != "wall" and inst.pos[2] < FLOOR_CONTACT:
            out.append(footprint(inst.pos, inst.yaw, inst.size))
    return out


def _edge_distance(polygon, x: float, y: float) -> float:
    best = np.inf
    n = len(polygon)
    for k in range(n):
        p, q = np.asarray(polygon[k]), np.asarray(polygon[(k + 1) % n])
        t = np.clip(np.dot([x, y] - p, q - p) / np.dot(q - p, q - p), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(p + t * (q - p) - [x, y])))
    return best


#: Within this of the agent's radius, a vectorised distance is not trusted to decide a cell: the exact scalar
#: test decides, so the grid is the same to the last cell as one tested cell by cell.
_UNSURE = 1e-7


def _decided(distance: np.ndarray, radius: float, exact) -> np.ndarray:
    """Whether each distance (vectorised, good to ~1e-15) is ``>= radius``; those within :data:`_UNSURE` of it are
    settled by ``exact(k)``, the scalar distance of element ``k``."""
    clear = distance >= radius
    for k in np.flatnonzero(np.abs(distance - radius) < _UNSURE):
        clear[k] = exact(k) >= radius
    return clear


def build_nav_grid(spec: SceneSpec, radius: float = AGENT_RADIUS, step: float = GRID_STEP,
                   doors: Mapping[str, bool] | None = None) -> NavGrid:
    """Compute the grid of standable positions connected to the room's centre (a house's: to its first room's,
    through the door ways: see :func:`house_nav_grid`), less what closed doors block (:func:`with_doors`;
    ``doors`` maps a door's objectId to whether it is open, else each is as the spec says it starts)."""
    return with_doors(open_nav_grid(spec, radius, step), spec, door_states(spec, doors), radius)


def open_nav_grid(spec: SceneSpec, radius: float = AGENT_RADIUS, step: float = GRID_STEP) -> NavGrid:
    """The grid with every door open: standable positions (each open leaf an obstacle) connected to the room's
    centre, a house's to its first room's."""
    if spec.rooms:
        return house_nav_grid(spec, radius, step)
    obstacles = floor_obstacles(spec)
    xs = [p[0] for p in spec.footprint]
    ys = [p[1] for p in spec.footprint]
    ii, jj = np.meshgrid(np.arange(int(np.ceil(min(xs) / step)), int(np.floor(max(xs) / step)) + 1),
                         np.arange(int(np.ceil(min(ys) / step)), int(np.floor(max(ys) / step)) + 1), indexing="ij")
    cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
    points = cells * step
    corners = np.asarray(spec.footprint, dtype=float)
    edges = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
    ok = _decided(_segment_distance(points, edges), radius, lambda k: _edge_distance(spec.footprint, *points[k]))
    ok[ok] = [inside_polygon(spec.footprint, x, y, tol=0.0) for x, y in points[ok]]
    if obstacles and ok.any():
        boxes = np.array([(r.x0, r.y0, r.x1, r.y1) for r in obstacles], dtype=float)
        keep = np.flatnonzero(ok)
        px, py = points[keep, 0, None], points[keep, 1, None]
        dx = np.maximum(np.maximum(boxes[None, :, 0] - px, 0.0), px - boxes[None, :, 2])
        dy = np.maximum(np.maximum(boxes[None, :, 1] - py, 0.0), py - boxes[None, :, 3])
        nearest = np.hypot(dx, dy).min(axis=1)
        ok[keep] = _decided(nearest, radius, lambda k: min(r.distance_to_point(*points[keep[k]]) for r in obstacles))
    free = {(int(i), int(j)) for i, j in cells[ok]}
    if not free:
        return NavGrid(step, ())
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    return _connected_from(free, step, cx, cy)


def wall_segments(spec: SceneSpec) -> np.ndarray:
    """The inner faces of the walls at floor level, their door ways left out: (M, 2, 2) segment ends."""
    out = []
    for wall in spec.walls:
        start, end = np.asarray(wall.start, dtype=float), np.asarray(wall.end, dtype=float)
        length = float(np.linalg.norm(end - start))
        along = (end - start) / length
        a = 0.0
        for op in sorted(wall.openings, key=lambda o: o.offset):
            out.append((start + a * along, start + op.offset * along))
            a = op.offset + op.width
        out.append((start + a * along, end))
    segments = np.array([s for s in out if np.linalg.norm(s[1] - s[0]) > 1e-9], dtype=float)
    return segments.reshape(-1, 2, 2)


def _segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """The distance from each point (P, 2) to the nearest segment (M, 2, 2)."""
    if not len(segments):
        return np.full(len(points), np.inf)
    p, q = segments[:, 0], segments[:, 1]
    d = q - p
    t = np.clip(np.einsum("pmk,mk->pm", points[:, None] - p[None], d) / np.einsum("mk,mk->m", d, d), 0.0, 1.0)
    nearest = p[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None] - nearest, axis=2).min(axis=1)


def _inside_any(points: np.ndarray, polygons) -> np.ndarray:
    """Whether each point lies strictly inside one of the polygons (even-odd rule)."""
    inside = np.zeros(len(points), dtype=bool)
    x, y = points[:, 0], points[:, 1]
    for polygon in polygons:
        poly = np.asarray(polygon, dtype=float)
        odd = np.zeros(len(points), dtype=bool)
        for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            crosses = (y0 > y) != (y1 > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                odd ^= crosses & (x < x0 + (y - y0) * (x1 - x0) / (y1 - y0))
        inside |= odd
    return inside


def house_nav_grid(spec: SceneSpec, radius: float = AGENT_RADIUS, step: float = GRID_STEP) -> NavGrid:
    """The grid of a house with every door open: positions inside a room or a door way's passage, ``radius``
    clear of the walls' inner faces (the openings left out) and of everything on the floor (each door's leaf
    where it stands open), connected to the first room's centre."""
    xs = [p[0] for p in spec.footprint]
    ys = [p[1] for p in spec.footprint]
    ii, jj = np.meshgrid(np.arange(int(np.ceil(min(xs) / step)), int(np.floor(max(xs) / step)) + 1),
                         np.arange(int(np.ceil(min(ys) / step)), int(np.floor(max(ys) / step)) + 1), indexing="ij")
    cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
    points = cells * step
    ok = _inside_any(points, [room.footprint for room in spec.rooms])
    for door in spec.doorways:
        x0, y0, x1, y1 = door.rect
        ok |= (points[:, 0] >= x0 - 1e-9) & (points[:, 0] <= x1 + 1e-9) & (points[:, 1] >= y0 - 1e-9) & (
            points[:, 1] <= y1 + 1e-9)
    ok &= _segment_distance(points, wall_segments(spec)) >= radius
    boxes = np.array([(r.x0, r.y0, r.x1, r.y1) for r in floor_obstacles(spec)], dtype=float).reshape(-1, 4)
    for chunk in np.array_split(np.flatnonzero(ok), max(1, int(np.ceil(ok.sum() / 512)))):
        if not len(chunk) or not len(boxes):
            continue
        px, py = points[chunk, 0, None], points[chunk, 1, None]
        dx = np.maximum(np.maximum(boxes[None, :, 0] - px, px - boxes[None, :, 2]), 0.0)
        dy = np.maximum(np.maximum(boxes[None, :, 1] - py, py - boxes[None, :, 3]), 0.0)
        ok[chunk] &= (np.hypot(dx, dy) >= radius).all(axis=1)
    free = {(int(i), int(j)) for i, j in cells[ok]}
    if not free:
        return NavGrid(step, ())
    room = spec.rooms[0].footprint
    cx = (min(p[0] for p in room) + max(p[0] for p in room)) / 2
    cy = (min(p[1] for p in room) + max(p[1] for p in room)) / 2
    return _connected_from(free, step, cx, cy)


def _connected_from(free: set, step: float, cx: float, cy: float) -> NavGrid:
    """The grid of the free cells connected (4-neighbours) to the free cell nearest (cx, cy)."""
    start = min(sorted(free), key=lambda c: (c[0] * step - cx) ** 2 + (c[1] * step - cy) ** 2)
    seen, queue = {start}, deque([start])
    while queue:
        i, j = queue.popleft()
        for c in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if c in free and c not in seen:
                seen.add(c)
                queue.append(c)
    return NavGrid(step, tuple(sorted(seen)))


def with_doors(grid: NavGrid, spec: SceneSpec, open_doors: Mapping[str, bool], radius: float = AGENT_RADIUS) -> NavGrid:
    """``grid`` (:func:`open_nav_grid`) less the cells each closed door blocks (``open_doors``: objectId -> open;
    a door it does not name is open; :func:`closed_door_cells`). A grid with no closed door is returned as it is."""
    closed = [d for d in doors(spec) if not open_doors.get(d.object_id, True)]
    if not closed:
        return grid
    blocked = set().union(*(closed_door_cells(grid, spec, d.object_id, radius) for d in closed))
    return NavGrid(grid.step, tuple(c for c in grid.cells if c not in blocked))


def closed_door_cells(grid: NavGrid, spec: SceneSpec, door_id: str, radius: float = AGENT_RADIUS) -> frozenset:
    """The cells of ``grid`` that door ``door_id`` takes when it is closed: those of its door way's passage and
    those less than ``radius`` from its closed leaf."""
    door = spec.instance(door_id)
    points = grid.points
    r = leaf_rect(door, False)
    dx = np.maximum(np.maximum(r.x0 - points[:, 0], points[:, 0] - r.x1), 0.0)
    dy = np.maximum(np.maximum(r.y0 - points[:, 1], points[:, 1] - r.y1), 0.0)
    taken = np.hypot(dx, dy) < radius
    way = doorway_of(spec, door_id)
    if way is not None:
        x0, y0, x1, y1 = way.rect
        taken |= ((points[:, 0] >= x0 - 1e-9) & (points[:, 0] <= x1 + 1e-9) & (points[:, 1] >= y0 - 1e-9)
                  & (points[:, 1] <= y1 + 1e-9))
    return frozenset(c for c, t in zip(grid.cells, taken, strict=True) if t)
