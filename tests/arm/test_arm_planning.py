"""Collision-aware motion: the checker sees the arm in a counter, and a planned path keeps it clear."""

import numpy as np
import pytest

from moca_sim.arm.geometry import DOWN, pose
from moca_sim.arm.planning import RESOLUTION, connect
from moca_sim.arm.primitives import posture
from moca_sim.expert.planner import interaction_pose
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator


@pytest.fixture(scope="module")
def sim():
    with Simulator(SimConfig(width=32, height=32, interaction_mode="arm")) as s:
        s.reset(generate_scene("Kitchen", 0), seed=0)
        counter = next(o for o in s.built.object_ids if s.built.type_of(o) == "CounterTop")
        s.teleport(interaction_pose(s, counter))
        yield s, counter


def _top(sim, counter) -> np.ndarray:
    arm = sim.robot.arm
    k = sim.built.instance_index(counter)
    geoms = np.flatnonzero(sim.built.geom_instance == k)
    lo, hi = sim.data.geom_xpos[geoms].min(0), sim.data.geom_xpos[geoms].max(0)
    ahead = arm.base_frame().apply(np.array([0.55, 0.0, 0.0]))
    return np.array([ahead[0], ahead[1], float(np.clip(hi[2], lo[2], 1.2))])


def test_the_checker_sees_the_hand_inside_a_counter_and_not_above_it(sim):
    sim, counter = sim
    arm = sim.robot.arm
    checker = arm.checker()
    assert checker.free(posture(arm, "stow"))  # folded over the base: clear of everything
    top = _top(sim, counter)
    inside, ok = arm.solve(pose(top - [0.0, 0.0, 0.06], DOWN, [0.0, 1.0, 0.0]))
    assert ok and not checker.free(inside, 0.0)
    above, ok = arm.solve(pose(top + [0.0, 0.0, 0.25], DOWN, [0.0, 1.0, 0.0]))
    assert ok and checker.free(above)


def test_a_planned_path_is_clear_at_every_step_and_the_arm_follows_it(sim):
    sim, counter = sim
    arm = sim.robot.arm
    checker = arm.checker()
    goal, ok = arm.solve(pose(_top(sim, counter) + [0.0, 0.0, 0.15], DOWN, [0.0, 1.0, 0.0]))
    assert ok
    path = connect(checker, arm.q_ref.copy(), goal, arm.ik.model.jnt_range)
    assert path is not None and np.allclose(path[-1], goal)
    for a, b in zip(path, path[1:]):
        n = int(np.ceil(np.abs(b - a).max() / RESOLUTION))
        assert all(checker.free(a + (b - a) * (k / n)) for k in range(n + 1))
    assert arm.follow(path)
    assert connect(checker, goal, goal, arm.ik.model.jnt_range) == [goal, goal]
