"""The CVDN-like dialog start: a hint naming the target and exchanges recorded from the oracle at poses
on the reference path, the same as asking the oracle there, with the simulator's pose put back."""

import pytest

from moca_sim.dialog import Oracle
from moca_sim.dialog.history import dialog_start
from moca_sim.dialog.questions import noun
from moca_sim.errors import InvalidValueError
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import sample_navigation_episodes


@pytest.fixture(scope="module")
def sim():
    with Simulator(SimConfig(width=32, height=32)) as sim:
        sim.reset(generate_scene("Bedroom", 3))
        yield sim


def test_the_history_is_the_oracles_answers_along_the_reference_path(sim):
    for e in sample_navigation_episodes(sim.spec, range(4)):
        before = sim.pose
        start = dialog_start(sim, e, e.seed, turns=3)
        assert sim.pose == before
        assert start == dialog_start(sim, e, e.seed, turns=3)  # deterministic
        assert noun(sim.built.type_of(e.hint_object_id)) in start.hint.text
        assert start.hint.style == "cvdn" and e.hint_object_id in start.hint.mentions
        poses = e.reference_poses
        indices = [x.pose_index for x in start.history]
        assert indices[0] == 0 and indices == sorted(set(indices)) and len(indices) == 3
        oracle = Oracle(sim, e.hint_object_id, goal_pose=poses[-1])
        for x in start.history:
            assert x.cell == poses[x.pose_index].cell
            sim.teleport(poses[x.pose_index])
            assert oracle.answer(x.question).text == x.answer_text
            assert x.question_text == x.question.text
        sim.teleport(before)
        for m in start.hint.mentions:
            sim.spec.instance(m)


def test_a_dialog_start_needs_the_episodes_scene(sim):
    other = sample_navigation_episodes(generate_scene("Kitchen", 0), [0])[0]
    with pytest.raises(InvalidValueError, match="not in episode"):
        dialog_start(sim, other, 0)
    e = sample_navigation_episodes(sim.spec, [0])[0]
    assert dialog_start(sim, e, 0, turns=0).history == ()
