"""The navigation task family: registered through the TaskFamily interface without touching ALFRED's
sampling, episodes drawn deterministically from seeds, reference paths that are shortest on the grid,
and region goals that work as soon as a room lookup says the grid spans several rooms."""

import numpy as np
import pytest

from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.expert.planner import PLANS
from moca_sim.scene import generate_scene
from moca_sim.scene.navgrid import NavGrid, build_nav_grid
from moca_sim.sim.agent import AgentPose
from moca_sim.tasks import TASK_TYPES, Task, goal_conditions
from moca_sim.tasks.family import table_entry, task_type
from moca_sim.tasks.navigation import (
    NAVIGATION_TYPES,
    OBJECT_SUCCESS_RADIUS,
    REGION_SUCCESS_RADIUS,
    NavigationEpisode,
    geodesic_hops,
    path_actions,
    posable_types,
    room_at,
    sample_navigation_episode,
    sample_navigation_episodes,
    shortest_path,
    stand_cell,
)
from moca_sim.tasks.sampler import sample_task, valid_tasks

SCENES = [("Kitchen", 0), ("LivingRoom", 1), ("Bathroom", 2)]


@pytest.fixture(scope="module", params=SCENES, ids=lambda s: f"{s[0]}_{s[1]}")
def scene(request):
    spec = generate_scene(*request.param)
    return spec, build_nav_grid(spec)


def halves(spec, point):
    """A stub house: the room's west half is a kitchen, the rest a bedroom (its halves are small: starts
    0.5 m from the other half)."""
    xs = [p[0] for p in spec.footprint]
    return "Kitchen" if point[0] < (min(xs) + max(xs)) / 2 else "Bedroom"


def test_the_family_is_registered_and_alfred_sampling_is_untouched():
    assert NAVIGATION_TYPES == ("navigate_to_object", "navigate_to_region")
    for name in NAVIGATION_TYPES:
        assert task_type(name).name == name
        assert valid_tasks("Kitchen", name) == ()
        with pytest.raises(InvalidValueError, match="NavigationEpisode"):
            Task(name, "Apple").check()
        with pytest.raises(InvalidValueError, match="NavigationEpisode"):
            goal_conditions(Task(name, "Apple"), {"objects": []})
        with pytest.raises(UnknownNameError, match="expert plan"):
            table_entry("expert plan", PLANS, name)
    assert {t.task_type for t in valid_tasks("Kitchen")} <= set(TASK_TYPES)
    rng = np.random.default_rng(3)
    assert all(sample_task("Kitchen", rng).task_type in TASK_TYPES for _ in range(20))


def test_episodes_are_a_pure_function_of_scene_and_seed(scene):
    spec, grid = scene
    episodes = sample_navigation_episodes(spec, range(6))
    again = [sample_navigation_episode(spec, s) for s in range(6)]
    assert episodes == again
    assert len({(e.start_cell, e.goal_object_id) for e in episodes}) >= 4  # seeds vary the episode
    for e in episodes:
        assert NavigationEpisode.from_json(e.to_json()) == e
        assert e.task_type == "navigate_to_object"  # one room: no region goals
        assert e.scene_hash == spec.hash() and e.success_radius == OBJECT_SUCCESS_RADIUS
        assert e.hint_object_id == e.goal_object_id and e.goal_room == spec.room_type


def test_the_reference_path_is_a_shortest_path_to_the_goal(scene):
    spec, grid = scene
    for e in sample_navigation_episodes(spec, range(6)):
        hops = geodesic_hops(grid, e.goal_cells)
        assert e.path[0] == e.start_cell and e.path[-1] in e.goal_cells
        assert len(e.path) - 1 == hops[e.start_cell]
        assert e.geodesic_distance == pytest.approx(hops[e.start_cell] * grid.step) and e.geodesic_distance >= 1.5
        assert all(b in grid.neighbours(a) for a, b in zip(e.path, e.path[1:]))
        pose = e.start
        for action in e.reference_actions:  # the actions walk the path's cells
            pose = pose.after(action)
        assert pose.cell == e.path[-1]
        assert [p.cell for p in e.reference_poses] == [e.path[0], *[p.cell for p in e.reference_poses[1:]]]
        assert e.reference_poses[-1] == pose
        goal = spec.instance(e.goal_object_id)
        assert goal.object_type not in ("Drawer", "Wall")


def test_shortest_path_takes_the_fewest_turns_on_a_hand_built_grid():
    # a 3×3 block: from (0, 0) facing +y to (2, 2) every shortest path has 4 moves; the fewest turns is one
    grid = NavGrid(0.25, tuple((i, j) for i in range(3) for j in range(3)))
    path = shortest_path(grid, (0, 0), 0, [(2, 2)])
    assert path == [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]
    assert path_actions(path, 0) == ["MoveAhead", "MoveAhead", "RotateRight", "MoveAhead", "MoveAhead"]
    # facing +x the other way round is as short and turns once too
    assert shortest_path(grid, (0, 0), 90, [(2, 2)]) == [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
    assert shortest_path(grid, (1, 1), 0, [(1, 1)]) == [(1, 1)]
    assert path_actions([(1, 1), (1, 0)], 0) == ["RotateRight", "RotateRight", "MoveAhead"]
    with pytest.raises(InvalidValueError, match="not on the navigation grid"):
        shortest_path(grid, (5, 5), 0, [(2, 2)])
    split = NavGrid(0.25, ((0, 0), (0, 1), (3, 3)))
    with pytest.raises(InvalidValueError, match="no path"):
        shortest_path(split, (0, 0), 0, [(3, 3)])
    assert AgentPose((0, 0)).rotation == 0


def test_region_goals_need_two_rooms_and_plug_in_through_the_room_lookup(scene):
    spec, grid = scene
    assert posable_types(spec, grid) == ("navigate_to_object",)
    with pytest.raises(InvalidValueError, match="one room"):
        sample_navigation_episode(spec, 0, "navigate_to_region")
    assert posable_types(spec, grid, halves) == NAVIGATION_TYPES
    for seed in range(4):
        e = sample_navigation_episode(spec, seed, "navigate_to_region", rooms=halves, min_distance=0.5)
        rooms = {c: halves(spec, (c[0] * grid.step, c[1] * grid.step)) for c in grid.cells}
        assert e.goal_object_id is None and e.success_radius == REGION_SUCCESS_RADIUS
        assert set(e.goal_cells) == {c for c, r in rooms.items() if r == e.goal_room}
        assert rooms[e.start_cell] != e.goal_room and rooms[e.path[-1]] == e.goal_room
        assert all(rooms[c] != e.goal_room for c in e.path[:-1])  # it stops at the first cell inside
        if e.hint_object_id:  # a thing one stands by inside the goal room
            assert rooms[stand_cell(grid, spec.instance(e.hint_object_id))] == e.goal_room
        assert e == sample_navigation_episode(spec, seed, "navigate_to_region", rooms=halves, min_distance=0.5)


def test_bad_inputs_are_errors_naming_them(scene):
    spec, _ = scene
    with pytest.raises(UnknownNameError, match="navigate_to_object"):
        sample_navigation_episode(spec, 0, "fly_to_the_moon")
    with pytest.raises(InvalidValueError, match="seed"):
        sample_navigation_episode(spec, -1)


def test_room_at_reads_a_houses_rooms():
    from types import SimpleNamespace

    spec = generate_scene("Kitchen", 0)
    assert room_at(spec, (1.0, 1.0)) == "Kitchen"
    square = lambda x0: ((x0, 0.0), (x0 + 4.0, 0.0), (x0 + 4.0, 4.0), (x0, 4.0))  # noqa: E731
    house = SimpleNamespace(room_type="House", rooms=(SimpleNamespace(room_type="Kitchen", footprint=square(0.0)),
                                                      SimpleNamespace(room_type="Bedroom", footprint=square(4.2))))
    assert room_at(house, (1.0, 2.0)) == "Kitchen" and room_at(house, (5.0, 2.0)) == "Bedroom"
    assert room_at(house, (4.15, 2.0)) == "Bedroom"  # in the door way's passage: the nearer room


def test_geodesic_hops_are_remembered_per_grid_read_only_and_bounded(scene):
    import copy
    import pickle

    from moca_sim.tasks.navigation import HOPS_MEMO

    spec, grid = scene
    grid = copy.deepcopy(grid)  # a memo of its own
    goals = [grid.cells[k] for k in range(HOPS_MEMO + 2)]
    first = geodesic_hops(grid, [goals[0]])
    assert geodesic_hops(grid, [goals[0]]) == first and first[goals[0]] == 0
    with pytest.raises(TypeError):
        first[goals[0]] = 5  # shared with later callers, so nobody may change it
    for g in goals[1:]:
        geodesic_hops(grid, [g])
    assert len(grid.hops_memo) == HOPS_MEMO and (goals[0],) not in grid.hops_memo
    fresh = copy.deepcopy(grid)
    fresh.__dict__.pop("hops_memo")
    assert geodesic_hops(grid, [goals[-1]]) == geodesic_hops(fresh, [goals[-1]])  # the memo's answer, recomputed
    assert pickle.loads(pickle.dumps(grid)) == grid  # a grid with a memo still crosses processes
