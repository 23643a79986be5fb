"""``shortest_actions`` walks down a backward distance field, and finds exactly the path a forward search finds."""

from collections import deque

import numpy as np
import pytest

from moca_sim.expert.navigation import POSE_MEMO, pose_distances, shortest_actions
from moca_sim.scene import generate_scene
from moca_sim.scene.navgrid import NavGrid, build_nav_grid
from moca_sim.sim.agent import AgentPose

_MOVES = ("MoveAhead", "RotateLeft", "RotateRight")


def forward_search(grid, start, goal):
    """A breadth-first search forward from ``start``, trying the actions in ``_MOVES``' order (the definition)."""
    key = lambda p: (p.cell, p.rotation)  # noqa: E731
    back = {key(start): None}
    queue = deque([start])
    while queue:
        pose = queue.popleft()
        if key(pose) == key(goal):
            path = []
            while back[key(pose)] is not None:
                pose, action = back[key(pose)]
                path.append(action)
            return path[::-1]
        for action in _MOVES:
            nxt = pose.after(action)
            if nxt.cell in grid and key(nxt) not in back:
                back[key(nxt)] = (pose, action)
                queue.append(nxt)
    return None


@pytest.fixture(scope="module", params=["Kitchen", "LivingRoom"])
def grid(request):
    return build_nav_grid(generate_scene(request.param, 3))


def random_pose(grid, rng):
    return AgentPose(grid.cells[int(rng.integers(len(grid.cells)))], int(rng.choice([0, 90, 180, 270])))


def test_the_same_path_as_the_forward_search(grid):
    rng = np.random.default_rng(0)
    for _ in range(40):
        start, goal = random_pose(grid, rng), random_pose(grid, rng)
        assert shortest_actions(grid, start, goal) == forward_search(grid, start, goal)


def test_the_path_reaches_the_goal_and_its_length_is_the_distance(grid):
    rng = np.random.default_rng(1)
    goal = random_pose(grid, rng)
    dist = pose_distances(grid, goal)
    for _ in range(20):
        start = random_pose(grid, rng)
        pose = start
        for action in shortest_actions(grid, start, goal):
            pose = pose.after(action)
            assert pose.cell in grid
        assert (pose.cell, pose.rotation) == (goal.cell, goal.rotation)
        assert len(shortest_actions(grid, start, goal)) == dist[(start.cell, start.rotation)]
    assert shortest_actions(grid, goal, goal) == []


def test_unreachable_is_none_and_the_memo_is_bounded():
    grid = NavGrid(0.25, ((0, 0), (0, 1), (5, 5)))
    assert shortest_actions(grid, AgentPose((0, 0)), AgentPose((5, 5))) is None
    assert shortest_actions(grid, AgentPose((0, 0)), AgentPose((0, 1), 180)) == ["MoveAhead", "RotateLeft",
                                                                                   "RotateLeft"]
    for r in (0, 90, 180, 270):
        for cell in grid.cells:
            pose_distances(grid, AgentPose(cell, r))
    assert len(grid.pose_memo) == POSE_MEMO
