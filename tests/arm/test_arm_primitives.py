"""Arm mode's other primitives on a scripted kitchen (Kitchen seed 0): a drawer pulled open and pushed shut by its
handle, a stove knob turned, a loaf cut into slices with a held knife; a grasp that cannot work is a failed step with a
message; slicing without a knife fails as in abstract mode; the same steps from the same start end in the same
state."""

import numpy as np
import pytest

from moca_sim.arm.primitives import holds
from moca_sim.expert.planner import interaction_pose
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator

SPEC = generate_scene("Kitchen", 0)
DRAWER = "Drawer|+01.04|+00.39|+00.33"
KNOB = "StoveKnob|+01.34|+00.83|+00.68"
BREAD = "Bread|+02.21|+00.91|+00.53"
KETTLE = "Kettle|+03.55|+00.71|+00.38"


def _sim(mode: str = "arm") -> Simulator:
    sim = Simulator(SimConfig(width=96, height=96, interaction_mode=mode))
    sim.reset(SPEC, seed=0)
    return sim


@pytest.fixture(scope="module")
def sim():
    with _sim() as s:
        yield s


def _act(sim: Simulator, action: str, object_id: str, pose: bool = True):
    if pose:
        sim.teleport(interaction_pose(sim, object_id))
    moved = sim.robot.arm.stats.sim_seconds
    event = sim.step(action, object_id=object_id)
    return event, sim.robot.arm.stats.sim_seconds - moved


def _drawer_position(sim: Simulator) -> float:
    joint = next(j for j in sim.built.joints if j.object_id == DRAWER)
    return float(sim.data.qpos[joint.qpos_adr])


def test_a_drawer_is_pulled_open_by_its_handle_and_pushed_shut(sim):
    closed = _drawer_position(sim)
    event, seconds = _act(sim, "OpenObject", DRAWER)
    assert event.last_action_success, event.error_message
    assert sim.states[DRAWER].isOpen and abs(_drawer_position(sim) - closed) > 0.1 and seconds > 1.0
    event, seconds = _act(sim, "CloseObject", DRAWER, pose=False)
    assert event.last_action_success, event.error_message
    assert not sim.states[DRAWER].isOpen and abs(_drawer_position(sim) - closed) < 0.03 and seconds > 1.0


def test_a_stove_knob_is_turned_on_by_the_fingers(sim):
    assert not sim.states[KNOB].isToggled
    event, seconds = _act(sim, "ToggleObjectOn", KNOB)
    assert event.last_action_success, event.error_message
    assert sim.states[KNOB].isToggled and seconds > 1.0


def test_a_grasp_that_cannot_work_is_a_failed_step_with_its_reason(sim):
    event, _ = _act(sim, "PickupObject", KETTLE)
    assert not event.last_action_success and sim.held is None
    assert "wider than the gripper opens" in event.error_message and KETTLE in event.error_message


def test_slicing_without_a_knife_fails_as_in_abstract_mode(sim):
    with _sim("abstract") as abstract:
        abstract.teleport(interaction_pose(abstract, BREAD))
        expected = abstract.step("SliceObject", object_id=BREAD).error_message
    event, _ = _act(sim, "SliceObject", BREAD)
    assert not event.last_action_success and event.error_message == expected == "SliceObject needs a knife in the hand"


def test_a_held_knife_slices_the_loaf(sim):
    knife = next(o for o in sim.built.object_ids if sim.built.type_of(o) == "Knife")
    event, _ = _act(sim, "PickupObject", knife)
    assert event.last_action_success, event.error_message
    event, seconds = _act(sim, "SliceObject", BREAD)
    assert event.last_action_success, event.error_message
    pieces = [o for o in sim.built.object_ids if o.startswith(BREAD + "|BreadSliced_")]
    assert BREAD not in sim.built.object_ids and len(pieces) > 1 and all(sim.states[p].isSliced for p in pieces)
    assert sim.held == knife and holds(sim.robot.arm, knife) and seconds > 0.5


def test_the_same_arm_steps_from_the_same_start_end_in_the_same_state():
    ends = []
    for _ in range(2):
        with _sim() as s:
            _act(s, "OpenObject", DRAWER)
            _act(s, "ToggleObjectOn", KNOB)
            ends.append((s.data.qpos.copy(), s.data.qvel.copy()))
    np.testing.assert_array_equal(ends[0][0], ends[1][0])
    np.testing.assert_array_equal(ends[0][1], ends[1][1])
