"""The navigation family in real houses (generate_house): region goals are the house's rooms, episodes cross
door ways, and the route instructions name the rooms they walk through and the door ways they take."""

import re

import pytest

from moca_sim.catalog import CLASSES
from moca_sim.language.route import MENTION_RANGE, doorways, goal_description, mention_gap, route_instruction
from moca_sim.language.templates import display_name, names
from moca_sim.scene.house import generate_house
from moca_sim.scene.navgrid import build_nav_grid
from moca_sim.tasks.navigation import (
    NAVIGATION_TYPES,
    cell_point,
    posable_types,
    room_at,
    sample_navigation_episode,
)

ROOM_WORDS = ("living room", "kitchen", "bedroom", "bathroom", "hallway")
#: Class names that hold a room's word ("kitchen counter"): taken out of a text before looking for room words.
ROOMY_NAMES = sorted({n.lower() for c in CLASSES for n in names(c) if any(w in n.lower() for w in ROOM_WORDS)},
                     key=len, reverse=True)


@pytest.fixture(scope="module")
def house():
    spec = generate_house(2, 4)
    return spec, build_nav_grid(spec)


def rooms_named(text: str) -> set[str]:
    text = text.lower()
    for name in ROOMY_NAMES:
        text = re.sub(rf"\b{re.escape(name)}\b", " ", text)
    return {w for w in ROOM_WORDS if re.search(rf"\b{w}\b", text)}


def test_region_goals_are_the_rooms_of_the_house(house):
    spec, grid = house
    assert posable_types(spec, grid) == NAVIGATION_TYPES
    room_of = {c: room_at(spec, cell_point(c, grid.step)) for c in grid.cells}
    assert set(room_of.values()) == {r.room_type for r in spec.rooms}  # the grid reaches every room
    goals = set()
    for seed in range(8):
        e = sample_navigation_episode(spec, seed, "navigate_to_region", grid)
        goals.add(e.goal_room)
        assert set(e.goal_cells) == {c for c, r in room_of.items() if r == e.goal_room}
        assert room_of[e.start_cell] != e.goal_room and room_of[e.path[-1]] == e.goal_room
        assert all(room_of[c] != e.goal_room for c in e.path[:-1])
        assert e == sample_navigation_episode(spec, seed, "navigate_to_region", grid)
    assert len(goals) >= 3


def test_route_instructions_name_the_rooms_and_door_ways_they_walk_through(house):
    spec, grid = house
    doors = doorways(spec)
    crossed_a_door = 0
    for seed in range(8):
        for task_type in NAVIGATION_TYPES:
            e = sample_navigation_episode(spec, seed, task_type, grid)
            on_path = {display_name(room_at(spec, cell_point(c, e.grid_step))) for c in e.path}
            points = [cell_point(c, e.grid_step) for c in e.path]
            for k in range(3):
                route = route_instruction(spec, e, e.seed, k)
                assert rooms_named(route.text) <= on_path, (route.text, on_path)  # no room it does not walk through
                for m in route.mentions:
                    assert m in doors or spec.instance(m)
                    assert min(mention_gap(spec, m, p) for p in points) <= MENTION_RANGE
                if "doorway" in route.text:
                    assert any(m.startswith("doorway:") for m in route.mentions)
                if len(on_path) > 1:
                    assert display_name(e.goal_room) in route.text.lower() or task_type == "navigate_to_object"
                    crossed_a_door += "doorway" in route.text
            if task_type == "navigate_to_region":
                assert display_name(e.goal_room) in route.text.lower()
                assert display_name(e.goal_room) in goal_description(spec, e, e.seed).text.lower()
    assert crossed_a_door >= 8  # most walks from room to room say which door way they take
