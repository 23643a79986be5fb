"""The navigation grid: on the 0.25 m lattice, clear of furniture and walls, connected."""

from collections import deque

import numpy as np
import pytest

from moca_sim.catalog import ROOM_TYPES
from moca_sim.scene import build_nav_grid, generate_scene
from moca_sim.scene.navgrid import AGENT_RADIUS, floor_obstacles


@pytest.mark.parametrize("room_type", ROOM_TYPES)
def test_grid_is_clear_and_connected(room_type):
    spec = generate_scene(room_type, 7)
    grid = build_nav_grid(spec)
    assert len(grid.cells) > 10
    pts = grid.points
    assert np.allclose(pts / 0.25, np.round(pts / 0.25))
    for rect in floor_obstacles(spec):
        assert all(rect.distance_to_point(x, y) >= AGENT_RADIUS - 1e-9 for x, y in pts)
    start = grid.cells[0]
    seen, queue = {start}, deque([start])
    while queue:
        for n in grid.neighbours(queue.popleft()):
            if n not in seen:
                seen.add(n)
                queue.append(n)
    assert seen == set(grid.cells)


@pytest.mark.parametrize("room_type", ROOM_TYPES)
def test_every_interactable_fixture_can_be_reached(room_type):
    from moca_sim.catalog import get_class
    from moca_sim.scene.generate import REACH
    from moca_sim.scene.geometry import front_direction

    for seed in range(4):
        spec = generate_scene(room_type, seed)
        pts = build_nav_grid(spec).points
        for f in spec.fixtures:
            cls = get_class(f.object_type)
            if f.parent is None and cls.kind == "fixture" and cls.interactable:
                fx, fy = front_direction(f.yaw)
                front = np.array([f.pos[0] + fx * f.size[1] / 2, f.pos[1] + fy * f.size[1] / 2])
                assert np.linalg.norm(pts - front, axis=1).min() <= REACH, (spec.scene_id, f.object_id)
