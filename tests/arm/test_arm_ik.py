"""Inverse kinematics with mink: reachable poses are reached, kinematically and then by the servos in a room."""

import numpy as np
import pytest

from moca_sim.arm.control import LINE_TOL
from moca_sim.arm.geometry import DOWN, pose
from moca_sim.arm.ik import POS_TOL, READY, ROT_TOL, ArmIK
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator


def test_ik_reaches_reachable_poses_within_tolerance():
    ik = ArmIK()
    rng = np.random.default_rng(0)
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    for _ in range(20):
        q = READY + rng.uniform(-0.6, 0.6, READY.size)  # a configuration near the ready posture ...
        target = ik.fk(np.clip(q, lo + 0.05, hi - 0.05))  # ... makes a pose the arm can reach
        solution, pos_err, rot_err = ik.solve(target, READY, iterations=100)
        assert pos_err < POS_TOL and rot_err < ROT_TOL
        assert np.all(solution >= lo - 1e-6) and np.all(solution <= hi + 1e-6)
    assert ik.stats.solves > 0 and ik.stats.mean_ms < 20


def test_ik_says_when_a_pose_is_out_of_reach():
    ik = ArmIK()
    _, pos_err, _ = ik.solve(pose([2.0, 0.0, 1.0], DOWN, [0.0, 1.0, 0.0]), READY)
    assert pos_err > 0.5


@pytest.mark.parametrize("offset", [(0.2, 0.08, 1.15), (0.18, -0.1, 1.0)])
def test_the_servos_take_the_hand_there_in_a_room(offset):
    with Simulator(SimConfig(width=32, height=32, interaction_mode="arm")) as sim:
        sim.reset(generate_scene("Bedroom", 1), seed=0)
        arm = sim.robot.arm
        target = arm.base_frame().multiply(pose(offset, DOWN, [0.0, 1.0, 0.0]))
        q, ok = arm.solve(target)
        assert ok
        assert arm.move_joints(q)
        assert np.linalg.norm(arm.tcp().translation() - target.translation()) < LINE_TOL
        up = pose(target.translation() + [0.0, 0.0, 0.1], DOWN, [0.0, 1.0, 0.0])
        assert arm.line(up)
        assert np.linalg.norm(arm.tcp().translation() - up.translation()) < LINE_TOL
