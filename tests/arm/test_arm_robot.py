"""The robot of arm mode: it loads into a generated room, its camera sits where the agent's eye is, it stands still."""

import mujoco
import numpy as np
import pytest

from moca_sim.arm.robot import ARM_JOINTS, BASE_RADIUS, EYE_HEIGHT, PREFIX, add_robot, ik_model
from moca_sim.scene import generate_scene
from moca_sim.sim.agent import AGENT_RADIUS
from moca_sim.sim.agent import EYE_HEIGHT as AGENT_EYE
from moca_sim.sim.simulator import SimConfig, Simulator


@pytest.fixture(scope="module")
def sim():
    with Simulator(SimConfig(width=64, height=64, interaction_mode="arm")) as s:
        s.reset(generate_scene("Kitchen", 0), seed=3)
        yield s


def test_the_robot_is_built_by_the_project_with_an_arm_a_gripper_and_servos():
    mj = mujoco.MjSpec()
    add_robot(mj)
    model = mj.compile()
    joints = [model.joint(j).name for j in range(model.njnt)]
    assert [PREFIX + j for j in ("base_x", "base_y", "base_yaw", *ARM_JOINTS, "finger_l", "finger_r")] == \
        [j for j in joints if j != PREFIX + "head_tilt"]
    assert model.nu == model.njnt  # a position servo per joint
    assert model.camera(PREFIX + "eye").id >= 0 and model.site(PREFIX + "tcp").id >= 0
    assert ik_model().nq == len(ARM_JOINTS) == 8  # the torso lift and a 7-DoF arm
    assert (BASE_RADIUS, EYE_HEIGHT) == (AGENT_RADIUS, AGENT_EYE)


def test_the_robot_loads_into_a_room_and_its_camera_is_the_agents_eye_at_1_5_m(sim):
    model, data = sim.built.model, sim.data
    assert sum(model.body(b).name.startswith(PREFIX) for b in range(model.nbody)) >= 10
    for action in ("MoveAhead", "RotateRight", "LookDown", "RotateLeft", "LookUp", "LookUp"):
        sim.step(action)
        cam = model.camera(PREFIX + "eye").id
        eye = data.cam_xpos[cam]
        np.testing.assert_allclose(eye, sim.pose.eye(), atol=1e-6)
        assert eye[2] == pytest.approx(1.5)
        view = sim.pose.view()
        yaw, pitch = np.radians(view.yaw), np.radians(view.pitch)
        forward = [np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)]
        np.testing.assert_allclose(-data.cam_xmat[cam].reshape(3, 3)[:, 2], forward, atol=1e-6)  # looks along −z


def test_the_robot_stands_still_without_warnings_and_its_arm_stays_over_its_base(sim):
    arm = sim.robot.arm
    before = arm.arm_q()
    arm.tick(25)
    assert np.abs(arm.arm_q() - before).max() < 0.01
    assert np.abs(arm.base_pose() - sim.robot.home()).max() < 1e-3
    assert all(w.number == 0 for w in sim.data.warning)
    robot = [g for g in arm.ids.geoms if sim.built.model.geom_contype[g]]
    reach = np.linalg.norm(sim.data.geom_xpos[robot, :2] - sim.pose.position, axis=1)
    assert reach.max() < BASE_RADIUS  # folded, nothing sticks out of the footprint
