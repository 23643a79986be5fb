"""Arm mode picks up and puts down by physics: the mug ends between the fingers, then on the counter."""

import numpy as np
import pytest

from moca_sim.arm.control import world_pose
from moca_sim.arm.primitives import holds
from moca_sim.expert.planner import interaction_pose
from moca_sim.scene import generate_scene
from moca_sim.sim.metadata import receptacle_chain
from moca_sim.sim.simulator import SimConfig, Simulator


@pytest.fixture(scope="module")
def sim():
    with Simulator(SimConfig(width=300, height=300, interaction_mode="arm")) as s:
        s.reset(generate_scene("Kitchen", 0), seed=0)
        yield s


def test_a_mug_on_a_counter_is_picked_up_and_ends_in_the_gripper(sim):
    mug = next(o for o in sim.built.object_ids if sim.built.type_of(o) == "Mug")
    adr = sim.built.free_qpos[mug]
    start = world_pose(sim.data, adr).translation()
    sim.teleport(interaction_pose(sim, mug))
    event = sim.step("PickupObject", object_id=mug)
    assert event.last_action_success, event.error_message
    assert sim.held == mug and sim.metadata()["heldObject"] == mug
    assert holds(sim.robot.arm, mug)  # both pads touch it ...
    assert world_pose(sim.data, adr).translation()[2] > start[2] + 0.1  # ... and it hangs clear of the counter
    sim.step("MoveAhead")  # navigation carries it along, still in the fingers
    sim.step("RotateLeft")
    assert holds(sim.robot.arm, mug)
    sim.robot.arm.tick(25)
    assert holds(sim.robot.arm, mug)  # held by friction alone: gravity has had half a second


def test_the_held_mug_is_put_on_a_counter_and_stays_there(sim):
    mug = sim.held
    assert mug is not None
    counter = next(o for o in sim.built.object_ids if sim.built.type_of(o) == "CounterTop")
    sim.teleport(interaction_pose(sim, counter))
    event = sim.step("PutObject", object_id=counter)
    assert event.last_action_success, event.error_message
    assert sim.held is None and not holds(sim.robot.arm, mug)
    assert counter in receptacle_chain(sim, mug)
    np.testing.assert_allclose(world_pose(sim.data, sim.built.free_qpos[mug]).rotation().as_matrix()[2, 2], 1.0,
                               atol=0.05)  # upright


def test_arm_mode_keeps_alfreds_preconditions_and_messages(sim):
    apple = next((o for o in sim.built.object_ids if sim.built.type_of(o) == "Mug"), None)
    event = sim.step("PutObject", object_id=apple)
    assert not event.last_action_success and "needs an object in the hand" in event.error_message
