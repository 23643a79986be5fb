"""Differential inverse kinematics of the arm with mink, in the robot's own small model.

The IK never sees the scene: it works in :func:`~moca_sim.arm.robot.ik_model` (the robot alone,
base fixed at the origin, the eight joints of :data:`~moca_sim.arm.robot.ARM_JOINTS`), so a
solve costs the same in a kitchen with 300 geoms as in an empty room. Targets are poses of the
tool centre point in the base frame. :meth:`ArmIK.solve` iterates to convergence (to check
that a pose is reachable before anything moves, and to plan joint-space moves);
:meth:`ArmIK.track` takes velocity-limited steps (to follow a moving target, one step per control
tick). Every QP solve is counted and timed in :attr:`ArmIK.stats`.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass

import mink
import numpy as np

from moca_sim.arm.robot import ARM_JOINTS, PREFIX, ik_model

#: The posture the redundancy resolves towards: torso half up, elbow bent, wrist level.
READY = np.array([0.3, 0.0, -0.4, 0.0, 1.3, 0.0, 0.6, 0.0])
#: Joint speed limits while tracking (m/s for the lift, rad/s for the arm).
MAX_SPEED = {"lift": 0.25, "j1": 1.2, "j2": 1.2, "j3": 1.8, "j4": 1.5, "j5": 2.0, "j6": 2.0, "j7": 2.5}
POS_TOL, ROT_TOL = 0.004, 0.03  # m, rad: a solve within these has reached its target
SOLVER = "daqp"


@dataclass
class IKStats:
    """QP solves done and the wall-clock seconds they took."""

    solves: int = 0
    seconds: float = 0.0

    @property
    def mean_ms(self) -> float:
        return 1e3 * self.seconds / max(1, self.solves)


def pose(pos, rot: np.ndarray) -> mink.SE3:
    """An SE3 from a position and a 3×3 rotation matrix."""
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(np.asarray(rot, dtype=float)),
                                                  np.asarray(pos, dtype=float))


class ArmIK:
    """mink's differential IK for the tool centre point (``robot/tcp``), with a posture task that
    resolves the arm's redundancy towards :data:`READY` and the joints' limits as constraints."""

    def __init__(self):
        self.model = ik_model()
        self.config = mink.Configuration(self.model)
        self.frame = mink.FrameTask(PREFIX + "tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
        self.posture = mink.PostureTask(self.model, cost=1e-3)
        self.posture.set_target(READY)
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.speed_limits = [*self.limits,
                             mink.VelocityLimit(self.model, {PREFIX + j: v for j, v in MAX_SPEED.items()})]
        self.stats = IKStats()
        assert [self.model.joint(i).name for i in range(self.model.njnt)] == [PREFIX + j for j in ARM_JOINTS]

    @contextmanager
    def leaning(self, q: np.ndarray, cost: float = 0.05):
        """Resolve the redundancy towards ``q`` instead of :data:`READY` (and more firmly) inside the block."""
        self.posture.set_target(np.asarray(q, dtype=float))
        self.posture.set_cost(cost)
        try:
            yield self
        finally:
            self.posture.set_target(READY)
            self.posture.set_cost(1e-3)

    def fk(self, q: np.ndarray) -> mink.SE3:
        """The tool centre point's pose in the base frame at joint positions ``q``."""
        self.config.update(np.asarray(q, dtype=float))
        return self.config.get_transform_frame_to_world(PREFIX + "tcp", "site")

    def error(self, q: np.ndarray, target: mink.SE3) -> tuple[float, float]:
        """(position error m, rotation error rad) of the tool centre point at ``q`` from ``target``."""
        delta = self.fk(q).inverse().multiply(target)
        return float(np.linalg.norm(target.translation() - self.fk(q).translation())), \
            float(np.linalg.norm(delta.rotation().log()))

    def _step(self, target: mink.SE3, dt: float, limits, tasks) -> None:
        self.frame.set_target(target)
        start = time.perf_counter()
        try:
            v = mink.solve_ik(self.config, tasks, dt, SOLVER, damping=1e-4, limits=limits)
        except mink.NoSolutionFound:
            v = np.zeros(self.model.nv)
        self.stats.solves += 1
        self.stats.seconds += time.perf_counter() - start
        self.config.integrate_inplace(v, dt)

    def track(self, q: np.ndarray, target: mink.SE3, dt: float, iterations: int = 1) -> np.ndarray:
        """Joint positions one control tick (``dt`` s) on from ``q`` towards ``target``, within the
        joints' limits and speed limits."""
        self.config.update(np.asarray(q, dtype=float))
        for _ in range(iterations):
            self._step(target, dt / iterations, self.speed_limits, [self.frame, self.posture])
        return self.config.q.copy()

    def solve(self, target: mink.SE3, q0: np.ndarray, iterations: int = 60,
              posture: bool = True) -> tuple[np.ndarray, float, float]:
        """Iterate from ``q0`` to joint positions that put the tool centre point at ``target``:
        (q, position error m, rotation error rad). Reached when within :data:`POS_TOL`, :data:`ROT_TOL`."""
        self.config.update(np.asarray(q0, dtype=float))
        tasks = [self.frame, self.posture] if posture else [self.frame]
        cost = self.posture.cost.copy()
        self.posture.set_cost(1e-3)  # only to choose among exact solutions, however firmly tracking leans
        try:
            for k in range(iterations):
                self._step(target, 1.0, self.limits, tasks)
                if k % 5 == 4:
                    pos_err, rot_err = self.error(self.config.q, target)
                    if pos_err < 0.5 * POS_TOL and rot_err < 0.5 * ROT_TOL:
                        break
        finally:
            self.posture.set_cost(cost)
        q = self.config.q.copy()
        return (q, *self.error(q, target))


def reached(errors: tuple[float, float]) -> bool:
    """Whether (position error, rotation error) are within :data:`POS_TOL` and :data:`ROT_TOL`."""
    return errors[0] <= POS_TOL and errors[1] <= ROT_TOL
