"""The ``navigation`` task family: walk from a start pose to a goal, an object instance or a region
(a room), on the navigation grid (R2R, REVERIE and CVDN's tasks, on moca_sim's scenes).

A :class:`NavigationEpisode` is plain data: the scene, the start pose, the goal (its object, its
room, the grid cells that count as reaching it), the success radius and the reference path, the
shortest path on the grid from the start to the goal (fewest moves, then fewest turns; ties broken
in a fixed order). :func:`sample_navigation_episode` draws one as a pure function of the scene and a
seed. In a house, the path may pass doors that are shut at the start: it is the shortest on the grid
with every door open (:func:`~moca_sim.scene.navgrid.open_nav_grid`; opening a door costs one action,
not a detour), and the episode records where it opens each (``doors``): the reference actions face
the door and ``OpenObject`` it (:data:`OPEN_DOOR`, stepped by :func:`step_navigation` with
:func:`ahead_mask`, through ALFRED's mask rule as every interaction is) before the move through it.
Instructions for an episode are written by :mod:`moca_sim.language.route` (R2R- and REVERIE-like)
and :mod:`moca_sim.dialog.history` (a CVDN-like dialog start), its metrics computed by
:mod:`moca_sim.eval.metrics`.

Where a position is, as a room, is :func:`room_at`'s one answer: a single room's type, or in a
house (several rooms on one grid) the room whose footprint holds it; everything that names rooms
(region goals, "go into the bedroom") asks it alone.
"""

from __future__ import annotations

import heapq
import json
import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass
from numbers import Integral
from typing import TYPE_CHECKING

import numpy as np

from moca_sim.catalog import ROOM_TYPES, get_class
from moca_sim.errors import InvalidValueError, check_choice
from moca_sim.scene.geometry import footprint
from moca_sim.scene.doors import door_states, doors
from moca_sim.scene.navgrid import NavGrid, closed_door_cells, open_nav_grid, remembered, with_doors
from moca_sim.scene.spec import Instance, SceneSpec, inside_polygon
from moca_sim.sim.agent import AgentPose
from moca_sim.tasks.family import TaskFamily, TaskType, register
from moca_sim.tasks.goals import GoalState
from moca_sim.tasks.types import Task

if TYPE_CHECKING:
    from moca_sim.sim.simulator import Event, Simulator

Cell = tuple[int, int]
#: A room lookup: the room type at a floor position (metres) of a scene.
RoomLookup = Callable[[SceneSpec, tuple[float, float]], str]

#: Success radius (m, geodesic, strict: NE < radius) of an object goal. R2R's 3 m would count most
#: of a 4-7 m room as arrived; 1.0 m is four grid steps from where one stands by the object, the
#: radius ALFRED-side GotoLocation segments are scored with (``eval.runner.NAV_RADIUS``).
OBJECT_SUCCESS_RADIUS = 1.0
#: Success radius (m) of a region goal: one grid step, i.e. the agent must stop inside the region.
REGION_SUCCESS_RADIUS = 0.25
#: How far (m, floor plan) from an object's footprint a cell may be to stand by it (its goal cell).
REACH = 1.0
#: The shortest geodesic distance (m) from a sampled start to its goal.
MIN_DISTANCE = 1.5
#: How many tries :func:`sample_navigation_episode` makes before saying the scene has no episode.
TRIES = 50
#: Kinds of instances that can be a goal or a hint: things one walks to (not parts, not walls).
GOAL_KINDS = ("object", "fixture", "appliance")
#: The action a navigation path opens a shut door with: ALFRED's ``OpenObject`` on what fills the middle of the
#: view (:func:`ahead_mask`), which is the door when the agent faces it from the cell before its door way.
OPEN_DOOR = "OpenObject"


def ahead_mask(height: int, width: int) -> np.ndarray:
    """The interaction mask of a navigation :data:`OPEN_DOOR`: the middle third of the frame (rows and columns)."""
    mask = np.zeros((height, width), dtype=bool)
    mask[height // 3: height - height // 3, width // 3: width - width // 3] = True
    return mask


def step_navigation(sim: Simulator, action: str) -> Event:
    """Take one action of a navigation path in ``sim``: :data:`OPEN_DOOR` as ALFRED's ``OpenObject`` with
    :func:`ahead_mask` (the simulator's mask rule picks the target), any other as it is."""
    if action == OPEN_DOOR:
        return sim.step(OPEN_DOOR, mask=ahead_mask(sim.config.height, sim.config.width))
    return sim.step(action)


def room_at(spec: SceneSpec, point: tuple[float, float]) -> str:
    """The room type at floor position ``point`` of ``spec``.

    This is the one place that maps positions to rooms. A room's SceneSpec is one room, so every
    position is in ``spec.room_type``. A house SceneSpec lists its rooms (``spec.rooms``, each with a
    ``room_type`` and a ``footprint``): a position is in the room whose footprint holds it, one in a
    door way's passage in the room nearest it. Region goals, room words in instructions and dialog
    hints all ask this function; each function that names rooms takes a ``rooms`` argument defaulting
    to it, so tests can pass another.
    """
    rooms = getattr(spec, "rooms", None) or ()
    if not rooms:
        return spec.room_type
    x, y = point
    for room in rooms:
        if inside_polygon(room.footprint, x, y):
            return room.room_type
    return min(rooms, key=lambda r: _polygon_gap(r.footprint, point)).room_type


def _polygon_gap(polygon, point: tuple[float, float]) -> float:
    """The distance from ``point`` to a polygon's edges."""
    p = np.asarray(point, dtype=float)
    best = math.inf
    for a, b in zip(polygon, (*polygon[1:], polygon[0])):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        d = b - a
        t = float(np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(a + t * d - p)))
    return best


def cell_point(cell: Cell, step: float) -> tuple[float, float]:
    """The floor position (m) of a grid cell."""
    return (cell[0] * step, cell[1] * step)


#: How many goals' answers :func:`geodesic_hops` keeps per grid (a teacher asks for its episode's at every step).
HOPS_MEMO = 8


def geodesic_hops(grid: NavGrid, goal_cells: Iterable[Cell]) -> Mapping[Cell, int]:
    """Grid moves from every cell that can reach the goal to the nearest goal cell (multi-source
    breadth-first search over 4-neighbour moves). Goal cells off the grid raise :class:`InvalidValueError`.

    The answer is read-only and remembered on the grid (``grid.hops_memo``, its last :data:`HOPS_MEMO` goals):
    the teachers and the oracle ask for the same goal at every step of an episode."""
    goals = tuple(sorted({tuple(c) for c in goal_cells}))
    if not goals:
        raise InvalidValueError("goal_cells is empty")
    for g in goals:
        if g not in grid:
            raise InvalidValueError(f"goal cell {g} is not on the navigation grid")

    def search() -> dict:
        hops = dict.fromkeys(goals, 0)
        queue = deque(goals)
        while queue:
            cell = queue.popleft()
            for n in grid.neighbours(cell):
                if n not in hops:
                    hops[n] = hops[cell] + 1
                    queue.append(n)
        return hops

    return remembered(grid.hops_memo, goals, search, HOPS_MEMO)


_HEADING = {(0, 1): 0, (1, 0): 90, (0, -1): 180, (-1, 0): 270}


def heading(a: Cell, b: Cell) -> int:
    """The rotation (0, 90, 180, 270; 0 faces +y) of a move from cell ``a`` to its neighbour ``b``."""
    delta = (b[0] - a[0], b[1] - a[1])
    if delta not in _HEADING:
        raise InvalidValueError(f"cells {a} and {b} are not grid neighbours")
    return _HEADING[delta]


def _turns(r0: int, r1: int) -> int:
    """How many 90-degree rotations turn ``r0`` into ``r1``."""
    d = (r1 - r0) % 360 // 90
    return min(d, 4 - d)


def shortest_path(grid: NavGrid, start: Cell, rotation: int, goal_cells: Iterable[Cell]) -> list[Cell]:
    """The cells of a shortest path from ``start`` (facing ``rotation``) to the nearest goal cell:
    fewest moves (the geodesic distance), among those the fewest 90-degree turns, ties broken by the
    smaller cells; ``[start]`` if it is a goal cell. Unreachable: :class:`InvalidValueError`."""
    goals = {tuple(c) for c in goal_cells}
    start = tuple(start)
    if start not in grid:
        raise InvalidValueError(f"start cell {start} is not on the navigation grid")
    hops = geodesic_hops(grid, goals)
    if start not in hops:
        raise InvalidValueError(f"no path on the navigation grid from {start} to the goal")
    # Dijkstra over (cell, heading) restricted to moves that bring the goal one hop nearer
    best: dict[tuple[Cell, int], tuple[int, tuple]] = {}
    heap = [(0, start, rotation, (start,))]
    while heap:
        turns, cell, rot, path = heapq.heappop(heap)
        if (cell, rot) in best:
            continue
        best[(cell, rot)] = (turns, path)
        if cell in goals:
            return list(path)
        for n in sorted(grid.neighbours(cell)):
            if hops.get(n) == hops[cell] - 1:
                h = heading(cell, n)
                heapq.heappush(heap, (turns + _turns(rot, h), n, h, path + (n,)))
    raise AssertionError("unreachable")  # pragma: no cover - hops says a path exists


def path_actions(path: list[Cell] | tuple[Cell, ...], rotation: int, opens: Iterable[int] = ()) -> list[str]:
    """The navigation actions that walk ``path`` from its first cell facing ``rotation``: at each
    move, ``RotateLeft``/``RotateRight`` to face the next cell (right for a half turn), then ``MoveAhead``;
    before each move ``k`` in ``opens`` (from ``path[k]`` to ``path[k + 1]``), facing it, :data:`OPEN_DOOR`."""
    opens = set(opens)
    actions: list[str] = []
    for k, (a, b) in enumerate(zip(path, path[1:])):
        h = heading(a, b)
        d = (h - rotation) % 360
        actions += {0: [], 90: ["RotateRight"], 180: ["RotateRight", "RotateRight"], 270: ["RotateLeft"]}[d]
        if k in opens:
            actions.append(OPEN_DOOR)
        actions.append("MoveAhead")
        rotation = h
    return actions


def path_poses(path: list[Cell] | tuple[Cell, ...], rotation: int, opens: Iterable[int] = ()) -> list[AgentPose]:
    """The agent's pose before the first of :func:`path_actions` and after each."""
    pose = AgentPose(tuple(path[0]), rotation)
    out = [pose]
    for action in path_actions(path, rotation, opens):
        pose = pose.after(action)
        out.append(pose)
    return out


def door_openings(spec: SceneSpec, grid: NavGrid, path: list[Cell] | tuple[Cell, ...],
                  open_doors: Mapping[str, bool] | None = None) -> tuple[tuple[int, str], ...]:
    """Where a walk along ``path`` (cells of ``grid``, the grid with every door open) must open a door that is
    shut: ``(k, objectId)`` for each move ``k`` into a cell that a still-shut door takes
    (:func:`~moca_sim.scene.navgrid.closed_door_cells`), the doors as ``open_doors`` says at the start (else as
    the spec says); none in a room."""
    states = door_states(spec, open_doors)
    shut = {d.object_id: closed_door_cells(grid, spec, d.object_id) for d in doors(spec) if not states[d.object_id]}
    out = []
    for k, cell in enumerate(path[1:]):
        for door in [d for d, cells in shut.items() if tuple(cell) in cells]:
            out.append((k, door))
            del shut[door]
    return tuple(out)


@dataclass(frozen=True)
class NavigationEpisode:
    """One navigation episode: plain data, JSON round-trips (:meth:`to_json`, :meth:`from_json`).

    ``goal_object_id`` is the goal instance of an object goal (None for a region); ``goal_room`` the
    room the goal is in (a region goal's region); ``goal_cells`` the cells that count as the goal
    (an object's: the cell one stands by it at; a region's: all its cells); ``path`` the reference
    shortest path from ``start_cell`` to a goal cell; ``hint_object_id`` the instance a dialog's
    target hint names (the goal, or a thing in the goal region); ``success_radius`` in metres; ``doors`` the
    doors shut at the start that the path opens, ``(k, objectId)``: before move ``k`` (:func:`door_openings`).
    """

    episode_id: str
    task_type: str
    scene_id: str
    scene_hash: str
    seed: int
    grid_step: float
    start_cell: Cell
    start_rotation: int
    goal_object_id: str | None
    goal_room: str
    goal_cells: tuple[Cell, ...]
    path: tuple[Cell, ...]
    success_radius: float
    hint_object_id: str | None
    doors: tuple[tuple[int, str], ...] = ()

    @property
    def start(self) -> AgentPose:
        """The start pose."""
        return AgentPose(self.start_cell, self.start_rotation)

    @property
    def geodesic_distance(self) -> float:
        """The shortest distance (m) from the start to the goal."""
        return (len(self.path) - 1) * self.grid_step

    @property
    def reference_actions(self) -> list[str]:
        """The reference path as actions (:func:`path_actions`, the doors opened on the way), without ``Stop``."""
        return path_actions(self.path, self.start_rotation, [k for k, _ in self.doors])

    @property
    def reference_poses(self) -> list[AgentPose]:
        """The poses along the reference path (:func:`path_poses`): before its first action and after each."""
        return path_poses(self.path, self.start_rotation, [k for k, _ in self.doors])

    def to_json(self) -> str:
        """The episode as JSON (``doors`` only where the path opens one: a room's episode is written as before)."""
        data = asdict(self)
        if not self.doors:
            del data["doors"]
        return json.dumps(data, sort_keys=True)

    @staticmethod
    def from_json(text: str) -> NavigationEpisode:
        data = json.loads(text)
        cells = lambda v: tuple(tuple(c) for c in v)  # noqa: E731
        return NavigationEpisode(**{**data, "start_cell": tuple(data["start_cell"]),
                                    "goal_cells": cells(data["goal_cells"]), "path": cells(data["path"]),
                                    "doors": tuple((int(k), str(d)) for k, d in data.get("doors", ()))})


@dataclass(frozen=True)
class NavigationType(TaskType):
    """A navigation task type: ``goal`` is ``"object"`` (stand by an instance) or ``"region"`` (enter a
    room). Its episodes are :class:`NavigationEpisode` records drawn by :func:`sample_navigation_episode`,
    not ALFRED's :class:`Task` (no ``pddl_params``): it poses no :class:`Task`, so ALFRED's sampler never
    draws it, and its one goal condition (arrival) is geometric, scored by ``eval.metrics``."""

    goal: str = "object"

    def check(self, task: Task) -> None:
        raise InvalidValueError(f"{self.name} is a navigation task: its episodes are NavigationEpisodes "
                                f"(moca_sim.tasks.navigation.sample_navigation_episode), not Tasks")

    def candidates(self, object_class: str, sliced: bool, receptacles: list[str], present: set[str]) -> list[Task]:
        return []

    def count(self, task: Task, state: GoalState) -> int:
        self.check(task)
        return 0  # pragma: no cover - check raises


#: The ``navigation`` family. It keeps no entries in the expert's and language's per-type tables
#: (``tables=False``): its expert is the shortest path, its language ``moca_sim.language.route``.
NAVIGATION = register(TaskFamily("navigation", (
    NavigationType("navigate_to_object", ROOM_TYPES, 1, goal="object"),
    NavigationType("navigate_to_region", ROOM_TYPES, 1, goal="region"),
), tables=False))
#: The navigation task types.
NAVIGATION_TYPES: tuple[str, ...] = tuple(t.name for t in NAVIGATION.types)


def _gap(inst: Instance, point: tuple[float, float]) -> float:
    """The floor-plan distance from ``point`` to an instance's footprint (0 inside it)."""
    return footprint(inst.pos, inst.yaw, inst.size).distance_to_point(*point)


def _hidden(spec: SceneSpec, inst: Instance) -> bool:
    """Whether an instance starts inside something that opens (a drawer, a fridge): not seen on a walk."""
    parent = inst.parent
    while parent:
        host = spec.instance(parent)
        if get_class(host.object_type).openable:
            return True
        parent = host.parent
    return False


def goal_instances(spec: SceneSpec) -> list[Instance]:
    """The instances a goal or a hint may be: objects, fixtures and appliances in plain sight, by objectId."""
    return sorted((i for i in spec.instances if get_class(i.object_type).kind in GOAL_KINDS and not _hidden(spec, i)),
                  key=lambda i: i.object_id)


def stand_cell(grid: NavGrid, inst: Instance) -> Cell | None:
    """The grid cell nearest an instance's footprint (the first of equals), None if none is within :data:`REACH`."""
    best = min(grid.cells, key=lambda c: (round(_gap(inst, cell_point(c, grid.step)), 9), c), default=None)
    if best is None or _gap(inst, cell_point(best, grid.step)) > REACH:
        return None
    return best


def _room_cells(spec: SceneSpec, grid: NavGrid, rooms: RoomLookup) -> dict[str, list[Cell]]:
    out: dict[str, list[Cell]] = {}
    for c in grid.cells:
        out.setdefault(rooms(spec, cell_point(c, grid.step)), []).append(c)
    return out


def posable_types(spec: SceneSpec, grid: NavGrid | None = None, rooms: RoomLookup = room_at) -> tuple[str, ...]:
    """The navigation task types a scene can pose: object goals wherever there is standable floor, region
    goals where the grid (by default with every door open) spans two rooms or more."""
    grid = open_nav_grid(spec) if grid is None else grid
    if not grid.cells:
        return ()
    return NAVIGATION_TYPES if len(_room_cells(spec, grid, rooms)) > 1 else NAVIGATION_TYPES[:1]


def sample_navigation_episode(spec: SceneSpec, seed: int, task_type: str | None = None, grid: NavGrid | None = None,
                              rooms: RoomLookup = room_at, min_distance: float = MIN_DISTANCE,
                              doors: Mapping[str, bool] | None = None) -> NavigationEpisode:
    """Draw a navigation episode in ``spec`` from ``seed`` alone (the same inputs, the same episode).

    The type is drawn among :func:`posable_types` unless given; an object goal among
    :func:`goal_instances` that one can stand by (:func:`stand_cell`), a region goal among the rooms
    of the grid; then a start cell at least ``min_distance`` (m, geodesic) from the goal (outside a
    region goal, and where the agent can stand with the doors as they start) and a rotation; the path
    opens the shut doors it passes (:func:`door_openings`). ``grid`` defaults to the scene's navigation
    grid with every door open (:func:`~moca_sim.scene.navgrid.open_nav_grid`; a room's grid), ``doors``
    (objectId -> open) to the doors as the spec says they start, ``rooms`` to :func:`room_at`. A scene that
    cannot pose it raises :class:`InvalidValueError` saying why.
    """
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise InvalidValueError(f"seed must be a non-negative integer, got {seed!r}")
    grid = open_nav_grid(spec) if grid is None else grid
    standable = with_doors(grid, spec, door_states(spec, doors))  # where a start may be
    types = posable_types(spec, grid, rooms)
    if task_type is not None:
        check_choice("navigation task type", task_type, NAVIGATION_TYPES)
        if task_type not in types:
            raise InvalidValueError(f"{spec.scene_id} cannot pose {task_type}: "
                                    + ("its grid spans one room" if grid.cells else "it has no standable floor"))
    elif not types:
        raise InvalidValueError(f"{spec.scene_id} has no standable floor to navigate on")
    rng = np.random.default_rng([int(seed), 7])
    kind = task_type or types[int(rng.integers(len(types)))]
    by_room = _room_cells(spec, grid, rooms)
    room_of = {c: r for r, cells in by_room.items() for c in cells}
    instances = goal_instances(spec)
    for _ in range(TRIES):
        if kind == "navigate_to_object":
            if not instances:
                break
            goal = instances[int(rng.integers(len(instances)))]
            cell = stand_cell(grid, goal)
            if cell is None:
                continue
            goal_cells, goal_room, radius, goal_id = (cell,), room_of[cell], OBJECT_SUCCESS_RADIUS, goal.object_id
        else:
            names = sorted(by_room)
            goal_room = names[int(rng.integers(len(names)))]
            goal_cells, radius, goal_id = tuple(by_room[goal_room]), REGION_SUCCESS_RADIUS, None
        hops = geodesic_hops(grid, goal_cells)
        starts = [c for c in standable.cells if c in hops and hops[c] * grid.step >= min_distance]
        if not starts:
            continue
        start = starts[int(rng.integers(len(starts)))]
        rotation = int(rng.choice([0, 90, 180, 270]))
        path = shortest_path(grid, start, rotation, goal_cells)
        hint = goal_id if goal_id is not None else _region_hint(spec, grid, path[-1], goal_room, room_of, rng)
        return NavigationEpisode(
            episode_id=f"{spec.scene_id}:{kind}:{seed}", task_type=kind, scene_id=spec.scene_id,
            scene_hash=spec.hash(), seed=int(seed), grid_step=grid.step, start_cell=start, start_rotation=rotation,
            goal_object_id=goal_id, goal_room=goal_room, goal_cells=tuple(goal_cells), path=tuple(path),
            success_radius=radius, hint_object_id=hint, doors=door_openings(spec, grid, path, doors))
    raise InvalidValueError(f"{spec.scene_id} has no {kind} episode with a start {min_distance} m or more from "
                            f"its goal (tried {TRIES} goals)")


#: How far (m, floor plan) from where a region path ends a region's hint object may be.
HINT_RANGE = 2.0


def _region_hint(spec: SceneSpec, grid: NavGrid, end: Cell, room: str, room_of: dict[Cell, str],
                 rng: np.random.Generator) -> str | None:
    """A thing in ``room`` near where the path into it ends (within :data:`HINT_RANGE`), drawn; None if none."""
    point = cell_point(end, grid.step)
    near = [i for i in goal_instances(spec) if _gap(i, point) <= HINT_RANGE
            and (cell := stand_cell(grid, i)) is not None and room_of.get(cell) == room]
    return near[int(rng.integers(len(near)))].object_id if near else None


def sample_navigation_episodes(spec: SceneSpec, seeds: Iterable[int], task_type: str | None = None,
                               rooms: RoomLookup = room_at) -> list[NavigationEpisode]:
    """:func:`sample_navigation_episode` for each seed, the grid computed once."""
    grid = open_nav_grid(spec)
    return [sample_navigation_episode(spec, s, task_type, grid, rooms) for s in seeds]
