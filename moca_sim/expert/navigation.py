"""Navigation search: shortest action sequences over (grid cell, rotation) on the navigation grid.

Breadth-first search, since every action (``MoveAhead``, ``RotateLeft``, ``RotateRight``) costs
one step; ties are broken in a fixed order, so the same query always gives the same path. The search runs
backwards from the goal once per goal and grid (:func:`pose_distances`); every start then walks down it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping

import numpy as np

from moca_sim.scene.navgrid import NavGrid, remembered
from moca_sim.sim.agent import ROTATE, AgentPose

_MOVES = ("MoveAhead", "RotateLeft", "RotateRight")
#: How many goal poses' distance fields :func:`pose_distances` keeps per grid (a teacher or the oracle asks for
#: the same goal at every step of an episode).
POSE_MEMO = 8

PoseKey = tuple[tuple[int, int], int]


def pose_distances(grid: NavGrid, goal: AgentPose) -> Mapping[PoseKey, int]:
    """The fewest navigation actions from every (cell, rotation) that can reach ``goal``'s cell and rotation: a
    breadth-first search backwards from it (``RotateLeft``/``RotateRight`` undone in place, ``MoveAhead`` from
    the cell behind). Read-only, and remembered on the grid (``grid.pose_memo``, its last :data:`POSE_MEMO`
    goals)."""
    target = (tuple(goal.cell), goal.rotation % 360)

    def search() -> dict:
        dist = {target: 0} if target[0] in grid else {}
        queue = deque(dist)
        while queue:
            (cell, rot) = key = queue.popleft()
            dx, dy = AgentPose(cell, rot).forward
            behind = (cell[0] - int(dx), cell[1] - int(dy))
            before = [(cell, (rot + ROTATE) % 360), (cell, (rot - ROTATE) % 360)]
            if behind in grid:
                before.insert(0, (behind, rot))
            for prev in before:
                if prev not in dist:
                    dist[prev] = dist[key] + 1
                    queue.append(prev)
        return dist

    return remembered(grid.pose_memo, target, search, POSE_MEMO)


def shortest_actions(grid: NavGrid, start: AgentPose, goal: AgentPose) -> list[str] | None:
    """The fewest navigation actions from ``start`` to ``goal``'s cell and rotation (None if unreachable); among
    shortest sequences the first in the order ``MoveAhead`` < ``RotateLeft`` < ``RotateRight`` (what a forward
    breadth-first search trying the actions in that order finds), walked down :func:`pose_distances`."""
    dist = pose_distances(grid, goal)
    pose = AgentPose(tuple(start.cell), start.rotation % 360, start.horizon)
    left = dist.get((pose.cell, pose.rotation))
    if left is None:
        return None
    path = []
    while left:
        for action in _MOVES:
            nxt = pose.after(action)
            if nxt.cell in grid and dist.get((nxt.cell, nxt.rotation)) == left - 1:
                path.append(action)
                pose, left = nxt, left - 1
                break
    return path


def facing(cell: tuple[int, int], step: float, target: tuple[float, float]) -> int:
    """The grid rotation (0, 90, 180, 270) that best faces ``target`` from ``cell``."""
    dx, dy = target[0] - cell[0] * step, target[1] - cell[1] * step
    return int(round(math.degrees(math.atan2(dx, dy)) / 90) * 90) % 360


def approach_pose(grid: NavGrid, position: tuple[float, float], front_yaw: float, distance: float = 0.9) -> AgentPose:
    """A grid pose about ``distance`` from ``position``, on the side that ``front_yaw`` faces, looking at it."""
    pts = grid.points
    v = pts - np.asarray(position[:2])
    front = np.array([-math.sin(math.radians(front_yaw)), math.cos(math.radians(front_yaw))])
    along = v @ front
    lateral = np.abs(v @ np.array([front[1], -front[0]]))
    score = np.abs(np.linalg.norm(v, axis=1) - distance) + 0.5 * lateral + 10.0 * (along < 0.2)
    k = int(np.argmin(score + 1e-6 * np.arange(len(score))))
    cell = grid.cells[k]
    return AgentPose(cell, facing(cell, grid.step, position))
