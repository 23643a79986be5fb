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


def _standable_cell_by_cell(spec, step=0.25):
    """The grid's definition tested one lattice point at a time with the scalar distances (what the vectorised
    :func:`build_nav_grid` must reproduce to the last cell, those exactly at the agent's radius included)."""
    from moca_sim.scene.navgrid import _edge_distance
    from moca_sim.scene.spec import inside_polygon

    xs, ys = [p[0] for p in spec.footprint], [p[1] for p in spec.footprint]
    free = set()
    for i in range(int(np.ceil(min(xs) / step)), int(np.floor(max(xs) / step)) + 1):
        for j in range(int(np.ceil(min(ys) / step)), int(np.floor(max(ys) / step)) + 1):
            x, y = i * step, j * step
            if (inside_polygon(spec.footprint, x, y, tol=0.0) and _edge_distance(spec.footprint, x, y) >= AGENT_RADIUS
                    and all(r.distance_to_point(x, y) >= AGENT_RADIUS for r in floor_obstacles(spec))):
                free.add((i, j))
    return free


@pytest.mark.parametrize("room_type,seed", [("Kitchen", 0), ("LivingRoom", 3), ("Bedroom", 11), ("Bathroom", 5)])
def test_grid_is_the_cell_by_cell_definition(room_type, seed):
    spec = generate_scene(room_type, seed)
    grid = build_nav_grid(spec)
    free = _standable_cell_by_cell(spec)
    assert set(grid.cells) <= free
    outside = {(i + di, j + dj) for i, j in grid.cells for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))}
    assert not (outside - set(grid.cells)) & free  # nothing standable next to the grid is left out
