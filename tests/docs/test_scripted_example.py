"""A scripted scene test of the kind a user writes: build a scene, act by object id, assert on states."""

from moca_sim.expert.navigation import approach_pose
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator


def test_a_drawer_opens_and_closes():
    spec = generate_scene("Bedroom", seed=4)
    drawer = next(i for i in spec.fixtures if i.object_type == "Drawer")
    with Simulator(SimConfig(width=96, height=96)) as sim:
        sim.reset(spec)
        sim.teleport(approach_pose(sim.grid, drawer.pos[:2], drawer.yaw))
        assert sim.step("OpenObject", object_id=drawer.object_id).last_action_success
        assert sim.states[drawer.object_id].isOpen
        again = sim.step("OpenObject", object_id=drawer.object_id)
        assert not again.last_action_success and "already open" in again.error_message
        assert sim.step("CloseObject", object_id=drawer.object_id).last_action_success
        assert not sim.metadata()["objects"][sim.built.instance_index(drawer.object_id)]["isOpen"]
