"""Houses: seeded floor plans of 2–8 rooms joined by door ways, one navigation grid, culled rendering (their
doors: tests/scene/test_doors.py).

A smaller version of ``tools/bench_houses.py`` (40 seeds of each size and split).
"""

import dataclasses
import hashlib
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from moca_sim.errors import InvalidValueError, SpecError
from moca_sim.scene import SceneSpec, build_nav_grid, build_settled, generate_scene
from moca_sim.scene.house import MAX_ROOMS, MIN_ROOMS, check_house, generate_house
from moca_sim.scene.navgrid import open_nav_grid
from moca_sim.scene.portals import FULL, visible_rooms
from moca_sim.scene.spec import inside_polygon
from moca_sim.scene.validate import validate
from moca_sim.sim.agent import AgentPose
from moca_sim.sim.render import MAX_GL_LIGHTS, SceneRenderer, View
from moca_sim.sim.simulator import SimConfig, Simulator

ROOM_V1 = Path(__file__).parent / "data" / "room_v1.json"  # written by moca_sim before houses existed


@pytest.fixture(scope="module")
def house4():
    spec = generate_house(2, 4)
    built, data, _ = build_settled(spec)
    return spec, built, data, build_nav_grid(spec)


def _room_of(spec, cell, step=0.25):
    return next((k for k, r in enumerate(spec.rooms) if inside_polygon(r.footprint, cell[0] * step, cell[1] * step,
                                                                        tol=0.0)), -1)


def test_same_inputs_same_bytes_and_a_version_3_spec_that_round_trips():
    a, b = generate_house(3, 4, "unseen"), generate_house(3, 4, "unseen")
    assert a.to_json() == b.to_json() and a.hash() == b.hash()
    assert a.hash() != generate_house(4, 4, "unseen").hash() != generate_house(3, 4, "seen").hash()
    assert a.version == 3 and a.room_type == "House" and a.scene_id == "House4_3_unseen"
    assert SceneSpec.from_json(a.to_json()).to_json() == a.to_json()


def test_old_room_specs_load_with_the_same_bytes_and_hash():
    text = ROOM_V1.read_text()
    spec = SceneSpec.from_json(text)
    assert spec.to_json() == text and spec.hash() == hashlib.sha256(text.encode()).hexdigest()
    assert not spec.rooms and spec.version == 1
    room = generate_scene("Kitchen", 3).to_json()
    assert '"version": 1' in room and '"rooms"' not in room and '"doorways"' not in room


def test_house_fields_need_version_2():
    data = SceneSpec.from_json(ROOM_V1.read_text())
    room = dataclasses.asdict(data)
    with pytest.raises(SpecError, match="rooms"):
        SceneSpec.from_data({**room, "rooms": []})
    house = dataclasses.asdict(generate_house(0, 2))
    with pytest.raises(SpecError, match="must list its rooms"):
        SceneSpec.from_data({**house, "rooms": []})


@pytest.mark.parametrize("rooms", [0, 1, 9, 50, -3, 2.5, True, "5"])
def test_a_bad_room_count_names_the_valid_range(rooms):
    with pytest.raises(InvalidValueError, match=f"{MIN_ROOMS} to {MAX_ROOMS} rooms"):
        generate_house(0, rooms)


@pytest.mark.parametrize("rooms", range(MIN_ROOMS, MAX_ROOMS + 1))
def test_floor_plans_of_every_size_join_every_room(rooms):
    for seed, split in ((rooms, ("seen", "unseen")[rooms % 2]),):
        spec = generate_house(seed, rooms, split)
        assert len(spec.rooms) == rooms and len(spec.doorways) == rooms - 1
        assert ("Hallway" in {r.room_type for r in spec.rooms}) == (rooms >= 4)
        assert all(d.width >= 0.9 - 1e-9 for d in spec.doorways)
        boxes = [(min(p[0] for p in r.footprint), min(p[1] for p in r.footprint), max(p[0] for p in r.footprint),
                  max(p[1] for p in r.footprint)) for r in spec.rooms]
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (spec.scene_id, a, b)
        grid = open_nav_grid(spec)  # every door open (tests/scene/test_doors.py: shut ones block their door ways)
        report = check_house(spec, grid)
        assert report.ok, (spec.scene_id, report)
        assert {_room_of(spec, c) for c in grid.cells} >= set(range(rooms))


@pytest.mark.parametrize("rooms, seed, split", [(2, 0, "seen"), (8, 2, "unseen")])
def test_houses_build_settle_and_are_physically_valid(rooms, seed, split):
    spec = generate_house(seed, rooms, split)
    built, data, _ = build_settled(spec)
    result = validate(built, data)
    assert not result.penetrating, result.penetrating
    assert not result.below_floor and not result.outside and not result.drifting, result
    assert not result.blocked_joints, result.blocked_joints
    grid = open_nav_grid(spec)
    seen, queue = {grid.cells[0]}, deque([grid.cells[0]])
    while queue:
        for n in grid.neighbours(queue.popleft()):
            if n not in seen:
                seen.add(n)
                queue.append(n)
    assert len(seen) == len(grid.cells)  # one connected component across the house, its doors open
    assert built.geom_room is not None and set(built.geom_room.tolist()) >= set(range(rooms))


def test_a_blocked_door_way_is_reported(house4):
    spec = house4[0]
    door = spec.doorways[0]
    x0, y0, x1, y1 = door.rect
    stool = next(f for f in spec.fixtures if f.parent is None and f.pos[2] == 0.0)
    blocker = dataclasses.replace(stool, object_id="Blocker", pos=((x0 + x1) / 2, (y0 + y1) / 2, 0.0), yaw=0.0,
                                  size=(1.2, 1.2, 0.5))
    blocked = dataclasses.replace(spec, fixtures=(*spec.fixtures, blocker))
    report = check_house(blocked, build_nav_grid(blocked))
    assert not report.ok


def test_the_agent_walks_from_room_to_room(house4):
    spec = house4[0]
    grid = open_nav_grid(spec)
    start = next(c for c in grid.cells if _room_of(spec, c) == 1)
    goal_room = len(spec.rooms) - 1
    parents, queue = {start: None}, deque([start])
    while queue:
        c = queue.popleft()
        if _room_of(spec, c) == goal_room:
            break
        for n in grid.neighbours(c):
            if n not in parents:
                parents[n] = c
                queue.append(n)
    path = [c]
    while parents[path[-1]] is not None:
        path.append(parents[path[-1]])
    path.reverse()
    rotation = {(0, 1): 0, (1, 0): 90, (0, -1): 180, (-1, 0): 270}
    with Simulator(SimConfig(width=48, height=48)) as sim:
        sim.reset(spec, pose=AgentPose(start))
        sim.set_doors(True)
        for a, b in zip(path, path[1:]):
            sim.teleport(AgentPose(a, rotation[(b[0] - a[0], b[1] - a[1])]))
            event = sim.step("MoveAhead")
            assert event.last_action_success, event.error_message
        assert _room_of(spec, sim.pose.cell) == goal_room


def test_culling_changes_no_pixel_of_segmentation_or_depth(house4):
    spec, built, data, grid = house4
    rng = np.random.default_rng(0)
    culled = []
    with SceneRenderer(built, 64, 64) as cull, SceneRenderer(built, 64, 64, cull=False) as every:
        for k in rng.choice(len(grid.cells), 16, replace=False):
            x, y = (v * grid.step for v in grid.cells[int(k)])
            view = View((x, y, 1.5), float(rng.choice([0, 90, 180, 270])), float(rng.choice([0, 30, 60])))
            assert np.array_equal(cull.instances(data, view), every.instances(data, view))
            culled.append(cull.scene.ngeom < every.scene.ngeom)
            assert np.array_equal(cull.depth(data, view), every.depth(data, view))
            assert cull.scene.nlight <= MAX_GL_LIGHTS
    assert np.mean(culled) > 0.5


def test_the_room_the_camera_is_in_is_lit(house4):
    spec, built, data, grid = house4
    with SceneRenderer(built, 32, 32) as renderer:
        for k, room in enumerate(spec.rooms):
            x, y = next((c[0] * grid.step, c[1] * grid.step) for c in grid.cells if _room_of(spec, c) == k)
            renderer.rgb(data, View((x, y, 1.5), 90.0, 30.0))
            xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
            lamps = [renderer.scene.lights[i].pos for i in range(renderer.scene.nlight)]
            assert any(min(xs) <= p[0] <= max(xs) and min(ys) <= p[1] <= max(ys) and p[2] < 3.0 for p in lamps)


def test_portals_see_through_door_ways_only():
    spec = generate_house(0, 2)
    (door,) = spec.doorways
    a = spec.rooms[0]
    x0, y0, x1, y1 = door.rect
    assert visible_rooms(spec, (x0 + x1) / 2, (y0 + y1) / 2) == {0, 1}  # in the door way
    assert visible_rooms(spec, -50.0, -50.0) == {0, 1}  # outside the house: anything may show
    cx = (min(p[0] for p in a.footprint) + 0.5)
    cy = (y0 + y1) / 2
    assert visible_rooms(spec, cx, cy, FULL) == {0, 1}  # facing the door way across the room
    assert visible_rooms(spec, cx, cy, (math.pi - 0.3, math.pi + 0.3)) == {0}  # facing away from it


def test_a_single_rooms_door_way_opens_on_a_corridor():
    spec = generate_scene("Bedroom", 1)
    built, data, _ = build_settled(spec)
    wall = next(w for w in spec.walls if w.openings)
    op = wall.openings[0]
    length = math.dist(wall.start, wall.end)
    dx, dy = (wall.end[0] - wall.start[0]) / length, (wall.end[1] - wall.start[1]) / length
    mid = op.offset + op.width / 2
    eye = (wall.start[0] + dx * mid - dy * 1.5, wall.start[1] + dy * mid + dx * 1.5, 1.0)  # 1.5 m into the room
    with SceneRenderer(built, 33, 33) as renderer:
        depth = renderer.depth(data, View(eye, math.degrees(math.atan2(-dx, dy)), 0.0))
    assert 1.6 < depth[16, 16] < 3.5  # beyond the wall, the corridor's far wall (before: nothing, 250 m away)
