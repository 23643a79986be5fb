"""Navigation search: shortest action sequences over (grid cell, rotation) on the navigation grid.

Breadth-first search, since every action (``MoveAhead``, ``RotateLeft``, ``RotateRight``) costs
one step; ties are broken in a fixed order, so the same query always gives the same path.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from moca_sim.scene.navgrid import NavGrid
from moca_sim.sim.agent import AgentPose

_MOVES = ("MoveAhead", "RotateLeft", "RotateRight")


def shortest_actions(grid: NavGrid, start: AgentPose, goal: AgentPose) -> list[str] | None:
    """The fewest navigation actions from ``start`` to ``goal``'s cell and rotation (None if unreachable)."""
    key = lambda p: (p.cell, p.rotation)  # noqa: E731
    origin = AgentPose(start.cell, start.rotation, start.horizon)
    back: dict = {key(origin): None}
    queue = deque([origin])
    while queue:
        pose = queue.popleft()
        if key(pose) == key(goal):
            path = []
            while back[key(pose)] is not None:
                prev, action = back[key(pose)]
                path.append(action)
                pose = prev
            return path[::-1]
        for action in _MOVES:
            nxt = pose.after(action)
            if nxt.cell in grid and key(nxt) not in back:
                back[key(nxt)] = (pose, action)
                queue.append(nxt)
    return None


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
