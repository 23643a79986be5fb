"""Route instructions and goal descriptions of navigation episodes: grounded in what is on the path
(everything named exists and lies near the path, and no other thing's name appears), varied, and
the same text for the same seed."""

import re

import pytest

from moca_sim.catalog import CLASSES
from moca_sim.language.route import (
    MENTION_RANGE,
    doorways,
    goal_description,
    mention_gap,
    navigation_instructions,
    route_instruction,
)
from moca_sim.language.templates import names
from moca_sim.scene import generate_scene
from moca_sim.tasks.navigation import sample_navigation_episode, sample_navigation_episodes

SCENES = [("Kitchen", 0), ("LivingRoom", 1), ("Bedroom", 2), ("Bathroom", 3)]
#: Every name any class goes by, with the classes that go by it.
NAMES: dict[str, set[str]] = {}
for _cls in CLASSES:
    for _name in names(_cls):
        NAMES.setdefault(_name.lower(), set()).add(_cls)


def named_classes(text: str) -> list[set[str]]:
    """The class names in a text (longest match first: "kitchen counter", not "counter"), each as the classes
    it may name."""
    text, found = text.lower(), []
    taken = [False] * len(text)
    for name in sorted(NAMES, key=len, reverse=True):
        for m in re.finditer(rf"\b{re.escape(name)}\b", text):
            if not any(taken[m.start():m.end()]):
                taken[m.start():m.end()] = [True] * (m.end() - m.start())
                found.append(NAMES[name])
    return found


@pytest.fixture(scope="module", params=SCENES, ids=lambda s: f"{s[0]}_{s[1]}")
def scene(request):
    spec = generate_scene(*request.param)
    return spec, sample_navigation_episodes(spec, range(5))


def halves(spec, point):
    xs = [p[0] for p in spec.footprint]
    return "Kitchen" if point[0] < (min(xs) + max(xs)) / 2 else "Bedroom"


def check_grounded(spec, episode, instruction) -> None:
    points = [(c[0] * episode.grid_step, c[1] * episode.grid_step) for c in episode.path]
    doors = doorways(spec)
    for m in instruction.mentions:
        if m.startswith("doorway:"):
            assert m in doors
        else:
            spec.instance(m)  # exists (KeyError otherwise)
        assert min(mention_gap(spec, m, p) for p in points) <= MENTION_RANGE, (m, instruction.text)
    mentioned = {spec.instance(m).object_type for m in instruction.mentions if not m.startswith("doorway:")}
    for classes in named_classes(instruction.text):
        assert classes & mentioned, (classes, instruction.text, instruction.mentions)
    if "door" in instruction.text:
        assert any(m.startswith("doorway:") for m in instruction.mentions)


def test_everything_named_is_there_and_near_the_path(scene):
    spec, episodes = scene
    for e in episodes:
        for style, instructions in navigation_instructions(spec, e, e.seed, count=3).items():
            for ins in instructions:
                assert ins.style == style
                check_grounded(spec, e, ins)
                assert e.goal_object_id in ins.mentions  # the goal itself is named


def test_instructions_follow_the_path_and_vary(scene):
    spec, episodes = scene
    texts = set()
    for e in episodes:
        ins = route_instruction(spec, e, e.seed)
        assert ins == route_instruction(spec, e, e.seed)  # deterministic
        turns = sum(1 for a, b in zip(e.reference_actions, e.reference_actions[1:]) if a != b and b != "MoveAhead")
        said = len(re.findall(r"\bturn", ins.text.lower()))
        assert said <= turns + 1
        texts |= {route_instruction(spec, e, e.seed, k).text for k in range(3)}
        texts.add(goal_description(spec, e, e.seed).text)
    assert len(texts) >= 3 * len(episodes)


def test_region_goals_name_the_rooms_from_the_room_lookup():
    spec = generate_scene("LivingRoom", 1)
    for seed in range(3):
        e = sample_navigation_episode(spec, seed, "navigate_to_region", rooms=halves, min_distance=0.5)
        route = route_instruction(spec, e, seed, rooms=halves)
        goal = goal_description(spec, e, seed, rooms=halves)
        room = "bedroom" if e.goal_room == "Bedroom" else "kitchen"
        assert room in route.text.lower() and room in goal.text.lower()
        check_grounded(spec, e, route)
        check_grounded(spec, e, goal)


def test_an_instruction_for_another_scene_is_refused():
    spec = generate_scene("Kitchen", 0)
    e = sample_navigation_episode(generate_scene("Bedroom", 0), 0)
    with pytest.raises(ValueError, match="not Kitchen"):
        route_instruction(spec, e, 0)
