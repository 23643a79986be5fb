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


def test_every_fixture_front_is_reachable():
    for seed in range(4):
        spec = generate_scene("Kitchen", seed)
        pts = build_nav_grid(spec).points
        for f in spec.fixtures:
            if f.object_type in ("Fridge", "Sink", "Stove", "CounterTop"):
                d = np.linalg.norm(pts - np.asarray(f.pos[:2]), axis=1).min()
                assert d < 1.5, (spec.scene_id, f.object_id, d)
