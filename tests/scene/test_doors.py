"""Doors in a house's door ways: placed as a pure function of the house's inputs, version-3 specs (version 2
still loads), a hinged leaf that opens and closes by ALFRED's mask rule, a grid and a culling that follow it,
paths that open the shut doors they pass, and a map that shows them."""

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from moca_sim.errors import SpecError
from moca_sim.expert.planner import _go
from moca_sim.scene import SceneSpec, build_nav_grid, build_settled
from moca_sim.scene.doors import doors, doorway_of, leaf_rect, set_doors, swept_rect
from moca_sim.scene.house import check_house, generate_house
from moca_sim.scene.navgrid import closed_door_cells, open_nav_grid
from moca_sim.scene.portals import rooms_at, sight
from moca_sim.scene.validate import validate
from moca_sim.sim.agent import AgentPose
from moca_sim.sim.render import SceneRenderer
from moca_sim.sim.rle import decode_mask
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import OPEN_DOOR, heading, sample_navigation_episode, step_navigation
from moca_sim.viz.scene_pictures import DOOR_COLOURS, house_map, world_to_topdown

HOUSE_V2 = Path(__file__).parent / "data" / "house_v2.json"  # written by moca_sim before houses had doors
#: The hashes moca_sim gave these houses before they had doors (their rooms, furniture and door ways).
BEFORE_DOORS = {(0, 2): "b4d170dae11a46811f0539a375c42723d4cc23c277401c4271ab8e77fd1c61f4",
                (1, 4): "02f692b2e8820b585fa3278b966a94cdfd41021d389a2c45c3fbfcb959e3a38f",
                (2, 6): "9a95e1cba26c8bfcc17888694829dc47fbe62255204b4902d06e3c665b5ff440"}
SHUT, OPEN = (np.array(DOOR_COLOURS[k]) for k in ("shut", "open"))


def _without_doors(spec):
    ids = {d.object_id for d in doors(spec)}
    return dataclasses.replace(spec, version=2, fixtures=tuple(f for f in spec.fixtures if f.object_id not in ids),
                               doorways=tuple(dataclasses.replace(w, door=None) for w in spec.doorways))


@pytest.fixture(scope="module")
def house():
    spec = generate_house(1, 4)  # three doors: two shut off the hallway, one open
    assert [d.state["isOpen"] for d in doors(spec)] == [False, False, True]
    return spec


def _facing_a_shut_door(sim, door, back=0):
    """A pose on the current grid ``back`` cells before the cells the shut ``door`` takes, facing through its
    door way (the move across its wall), and the cell just past them on the other side."""
    taken = closed_door_cells(sim.open_grid, sim.spec, door)
    yaw = sim.spec.instance(door).yaw
    moves = ((0, 1), (0, -1)) if yaw in (0.0, 180.0) else ((1, 0), (-1, 0))  # across the door way's wall
    for cell in sim.grid.cells:
        for dx, dy in moves:
            if (cell[0] + dx, cell[1] + dy) in taken:
                k = 1
                while (cell[0] + k * dx, cell[1] + k * dy) in taken:
                    k += 1
                start = (cell[0] - back * dx, cell[1] - back * dy)
                if all((cell[0] - i * dx, cell[1] - i * dy) in sim.grid for i in range(back + 1)):
                    return AgentPose(start, heading(cell, (cell[0] + dx, cell[1] + dy))), (cell[0] + k * dx,
                                                                                            cell[1] + k * dy)
    raise AssertionError(f"no cell faces {door}")


def test_doors_are_a_pure_function_of_the_house_and_leave_the_rest_as_it_was():
    for (seed, rooms), digest in BEFORE_DOORS.items():
        a, b = generate_house(seed, rooms), generate_house(seed, rooms)
        assert a.to_json() == b.to_json() and a.version == 3
        assert _without_doors(a).hash() == digest  # rooms, furniture and door ways as before doors
        sweeps = [r for f in a.fixtures if f.object_type != "Door" and (r := swept_rect(f)) is not None]
        for door in doors(a):
            assert not any(swept_rect(door).overlaps(r) for r in sweeps)  # it swings clear of drawers and doors
            way = doorway_of(a, door.object_id)
            x0, y0, x1, y1 = way.rect
            assert door.object_type == "Door" and x0 <= door.pos[0] <= x1 and y0 <= door.pos[1] <= y1
            assert door.state["isOpen"] in (True, False)
            hall = [r.room_type for r in a.rooms if r.name in way.rooms].count("Hallway")
            if hall:  # a door off the hallway opens into its room, never into the hallway
                room = next(r for r in a.rooms if r.name in way.rooms and r.room_type != "Hallway")
                xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
                r = leaf_rect(door, True)
                assert min(xs) - 1e-6 <= r.x0 and r.x1 <= max(xs) + 1e-6 or min(ys) - 1e-6 <= r.y0 <= max(ys)
    counts = [len(doors(generate_house(seed, 4))) for seed in range(6)]
    assert 0 < sum(counts) < 6 * 3  # some door ways have doors, not all


def test_a_version_3_house_round_trips_and_version_2_still_loads(house):
    text = house.to_json()
    assert SceneSpec.from_json(text).to_json() == text
    assert '"door": "Door|' in text and text.count('"door":') == len(doors(house))  # a bare door way has no key
    old = HOUSE_V2.read_text()
    spec = SceneSpec.from_json(old)
    assert spec.version == 2 and spec.to_json() == old and spec.hash() == hashlib.sha256(old.encode()).hexdigest()
    data = dataclasses.asdict(spec)
    data["doorways"][0]["door"] = "Door|x"
    with pytest.raises(SpecError, match="doorways\\[0\\].door"):
        SceneSpec.from_data(data)
    data = json.loads(text)
    data["doorways"][1]["door"] = next(f.object_id for f in house.fixtures if f.object_type == "Sofa")
    with pytest.raises(SpecError, match="doorways\\[1\\].door.*not the objectId of a Door"):
        SceneSpec.from_data(data)


def test_every_door_passable_once_opened_and_blocking_when_shut(house):
    assert check_house(house, open_nav_grid(house)).ok
    for door in doors(house):
        way = doorway_of(house, door.object_id)
        opened = build_nav_grid(house, doors={door.object_id: True})
        assert way.rooms not in check_house(house, opened).blocked_doorways
        shut = build_nav_grid(house, doors={door.object_id: False})
        assert way.rooms in check_house(house, shut).blocked_doorways
    built, data, _ = build_settled(house)
    report = validate(built, data)
    assert not report.blocked_joints and not report.penetrating, report


def test_opening_and_closing_a_door_moves_its_leaf_and_the_grid(house):
    door = doors(house)[0].object_id
    with Simulator(SimConfig(width=96, height=96)) as sim:
        sim.reset(house, seed=0)
        joint = next(j for j in sim.built.joints if j.object_id == door)
        assert sim.data.qpos[joint.qpos_adr] == pytest.approx(0.0, abs=1e-3)
        other = next(j for j in sim.built.joints if j.object_id == doors(house)[2].object_id)
        assert sim.data.qpos[other.qpos_adr] == pytest.approx(other.range[1], abs=1e-2)  # it starts open
        taken = closed_door_cells(sim.open_grid, house, door)
        assert taken and not taken & set(sim.grid.cells)
        sim.teleport(_facing_a_shut_door(sim, door)[0])
        assert not sim.step("MoveAhead").last_action_success
        mask = sim.instance_segmentation() == sim.built.instance_index(door)
        event = sim.step("OpenObject", mask=mask)  # ALFRED's rule: the door is the mask's best instance
        assert event.last_action_success and event.target == door and sim.states[door].isOpen
        assert sim.data.qpos[joint.qpos_adr] == pytest.approx(joint.range[1], abs=0.1)
        assert taken <= set(sim.grid.cells)
        front = sim.pose
        assert sim.step("MoveAhead").last_action_success  # into the door way
        event = sim.step("CloseObject", mask=sim.instance_segmentation() == sim.built.instance_index(door))
        assert not event.last_action_success and "stands in its way" in event.error_message
        sim.teleport(front)
        event = sim.step("CloseObject", mask=sim.instance_segmentation() == sim.built.instance_index(door))
        assert event.last_action_success and not sim.states[door].isOpen
        assert sim.data.qpos[joint.qpos_adr] == pytest.approx(0.0, abs=0.05)
        assert not taken & set(sim.grid.cells)
        assert not sim.step("MoveAhead").last_action_success


def test_a_navigation_path_opens_the_shut_doors_it_passes(house):
    grid = open_nav_grid(house)
    episode = next(e for seed in range(40)
                   if (e := sample_navigation_episode(house, seed, "navigate_to_region", grid)).doors)
    actions = episode.reference_actions
    assert actions.count(OPEN_DOOR) == len(episode.doors)
    with Simulator(SimConfig(width=96, height=96)) as sim:
        sim.reset(house, episode.start)
        opened = []
        for action in actions:
            event = step_navigation(sim, action)
            assert event.last_action_success, (action, event.error_message)
            if action == OPEN_DOOR:
                opened.append(event.target)
        assert opened == [d for _, d in episode.doors] and sim.pose.cell in episode.goal_cells


def test_the_expert_opens_a_shut_door_on_its_way_and_its_steps_replay(house):
    door = doors(house)[0].object_id
    with Simulator(SimConfig(width=96, height=96)) as sim:
        sim.reset(house, seed=0)
        start, beyond = _facing_a_shut_door(sim, door, back=2)
        sim.teleport(start)
        goal = AgentPose(beyond, start.rotation, start.horizon)  # on the other side of the shut door
        steps, done = [], []
        _go(sim, door, goal, done, steps)
        assert sim.pose.cell == goal.cell and sim.states[door].isOpen
        opens = [s for s in steps if s.action == "OpenObject"]
        assert len(opens) == 1 and opens[0].object_id == door and opens[0].mask_runs is not None
        sim.reset(house, pose=start)  # the recorded actions and masks alone walk it again
        shape = (sim.config.height, sim.config.width)
        for step in steps:
            mask = None if step.mask_runs is None else decode_mask(step.mask_runs, shape)
            assert sim.step(step.action, mask=mask).last_action_success
        assert sim.pose.cell == goal.cell


def test_a_shut_door_hides_the_room_behind_it_and_culling_changes_no_pixel(house):
    door = doors(house)[0].object_id
    with Simulator(SimConfig(width=64, height=64)) as sim:
        sim.reset(house, seed=0)
        pose, _ = _facing_a_shut_door(sim, door, back=3)
        view = AgentPose(pose.cell, pose.rotation, 0).view()
        x, y = view.eye[:2]
        there = next(k for k, r in enumerate(house.rooms) if r.name in doorway_of(house, door).rooms
                     and k not in rooms_at(house, x, y))
        assert there in sight(house, x, y)[1]  # open, it sees into the room beyond
        walls, arcs = sight(house, x, y, closed={door})
        assert there in walls and there not in arcs  # shut: the passage's walls beside the leaf, nothing inside
        drawn = []
        with SceneRenderer(sim.built, 64, 64) as cull, SceneRenderer(sim.built, 64, 64, cull=False) as every:
            for state in (False, True):
                sim.set_doors({door: state})
                assert np.array_equal(cull.instances(sim.data, view), every.instances(sim.data, view))
                assert np.array_equal(cull.depth(sim.data, view), every.depth(sim.data, view))
                drawn.append(cull.scene.ngeom)
        assert drawn[0] < drawn[1]  # shut, the door hid the room behind it


def test_the_map_draws_shut_and_open_doors_apart(house):
    size = 320
    built, data, _ = build_settled(house)
    shut, opened = doors(house)[0], doors(house)[2]
    with SceneRenderer(built, size, size) as renderer:
        img = house_map(renderer, data, labels=False).astype(int)
        for door, colour in ((shut, SHUT), (opened, OPEN)):
            r = leaf_rect(door, door.state["isOpen"])
            col, row = world_to_topdown(built, size, (r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2)
            assert np.abs(img[row, col] - colour).max() < 40, door.object_id
        with Simulator(SimConfig(width=32, height=32)) as sim:  # set_doors: the leaf stands open, drawn green
            sim.reset(house, seed=0)
            sim.set_doors({shut.object_id: True})
            renderer.bind(sim.built)
            img = house_map(renderer, sim.data, labels=False).astype(int)
        r = leaf_rect(shut, True)
        col, row = world_to_topdown(sim.built, size, (r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2)
        assert np.abs(img[row, col] - OPEN).max() < 40


def test_set_doors_makes_another_scene_and_names_unknown_doors(house):
    opened = set_doors(house)
    assert all(d.state["isOpen"] for d in doors(opened)) and opened.hash() != house.hash()
    assert build_nav_grid(opened).cells == open_nav_grid(house).cells
    with pytest.raises(KeyError, match="unknown door 'Sofa'"):
        set_doors(house, {"Sofa": True})
