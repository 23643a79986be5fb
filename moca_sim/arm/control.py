"""The robot in a built scene: its state, kinematic placement, and physical motion under servo control.

:class:`Arm` steps the scene's physics in control ticks of :data:`CONTROL_DT`: each tick sets the
servos' targets (the arm's joint reference, the base's pose, the fingers) and runs the physics.
Motions are joint-space moves to poses solved beforehand (:meth:`Arm.move_joints`), Cartesian
lines of the tool centre point followed by the IK one step per tick (:meth:`Arm.line`), base
drives (:meth:`Arm.drive_base`) and the gripper (:meth:`Arm.grip`). Nothing here knows ALFRED's
actions; :mod:`moca_sim.arm.primitives` builds the skills from these motions.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from moca_sim.arm.ik import POS_TOL, READY, ArmIK, reached
from moca_sim.arm.planning import Checker
from moca_sim.arm.robot import ARM_JOINTS, BASE_JOINTS, FINGER_OPEN, FINGERS, RobotIds
from moca_sim.scene.builder import BuiltScene

CONTROL_DT = 0.02  # s, one control tick
#: Tool centre point speed along lines (m/s) and the joint-space speed scale of moves (rad/s).
LINE_SPEED, JOINT_SPEED, BASE_SPEED = 0.25, 2.0, 0.4
SETTLE_TIME = 0.6  # s at most for the arm to come to rest on a target
LINE_TOL = 0.015  # m: a line whose end the tool centre point misses by more was stopped (by contact)
JOINT_TOL = 0.05  # rad (m for the lift): a joint move that ends further off was stopped
FINGER_SPEED = 0.15  # m/s each finger closes at
PARK = (-50.0, -50.0)  # where the base waits while a new scene settles: far outside any room


@dataclass
class MotionStats:
    """Simulated seconds of robot motion and the wall-clock seconds spent, over a run of primitives."""

    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    ticks: int = 0
    per_primitive: dict[str, list[tuple[float, float]]] = field(default_factory=dict)


def rotation_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def frame(x_axis, y_axis) -> np.ndarray:
    """The rotation whose columns are ``x_axis``, ``y_axis`` (made orthonormal) and their cross product."""
    x = np.asarray(x_axis, dtype=float)
    x = x / np.linalg.norm(x)
    y = np.asarray(y_axis, dtype=float)
    y = y - x * (x @ y)
    if np.linalg.norm(y) < 1e-6:  # y along x: any axis square to x will do
        y = np.cross(x, [0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.cross(x, [1.0, 0.0, 0.0])
    y = y / np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def world_pose(data: mujoco.MjData, qpos_adr: int) -> mink.SE3:
    """A free body's pose from its free joint's qpos."""
    pos, quat = data.qpos[qpos_adr:qpos_adr + 3], data.qpos[qpos_adr + 3:qpos_adr + 7]
    return mink.SE3(np.concatenate([quat / np.linalg.norm(quat), pos]))


def set_free_pose(model: mujoco.MjModel, data: mujoco.MjData, qpos_adr: int, pose: mink.SE3) -> None:
    """Set a free body's pose (and stop it)."""
    wxyz_xyz = pose.wxyz_xyz
    data.qpos[qpos_adr:qpos_adr + 3] = wxyz_xyz[4:]
    data.qpos[qpos_adr + 3:qpos_adr + 7] = wxyz_xyz[:4]
    joint = int(np.flatnonzero((model.jnt_qposadr == qpos_adr) & (model.jnt_type == mujoco.mjtJoint.mjJNT_FREE))[0])
    dof = model.jnt_dofadr[joint]
    data.qvel[dof:dof + 6] = 0.0


class Arm:
    """The robot of arm mode in one built scene, and the physics it moves in.

    ``q_ref`` is the arm's joint reference (the targets of its servos), ``base_ref`` the base's
    (x, y, yaw) target. Kinematic placement (:meth:`place_base`, :meth:`set_arm`) moves the robot
    without physics, as navigation teleports the agent; every other motion runs the physics.
    """

    def __init__(self, built: BuiltScene, data: mujoco.MjData, ik: ArmIK | None = None):
        self.built, self.model, self.data = built, built.model, data
        self.ids = RobotIds.find(self.model)
        self.ik = ik or ArmIK()
        self.arm_adr = np.array([self.ids.qpos[j] for j in ARM_JOINTS])
        self.arm_act = np.array([self.ids.actuator[j] for j in ARM_JOINTS])
        self.q_ref = self.data.qpos[self.arm_adr].copy()
        self.base_ref = self.base_pose()
        self.finger_ref = FINGER_OPEN
        self.steps_per_tick = max(1, int(round(CONTROL_DT / self.model.opt.timestep)))
        self.stats = MotionStats()
        self.tray: str | None = None  # what lies on the robot's tray (set there by the skills)
        #: Called with the arm after every control tick (None: nothing): a video's camera, a logger.
        self.observer: Callable[[Arm], None] | None = None
        self._checker: Checker | None = None
        self._robot_geoms = set(int(g) for g in self.ids.geoms)
        self._pads = self.ids.pads

    # --- state ---------------------------------------------------------------------------------
    def base_pose(self) -> np.ndarray:
        """(x, y, yaw) of the base, as its joints are now."""
        return np.array([self.data.qpos[self.ids.qpos[j]] for j in BASE_JOINTS])

    def base_frame(self, base: np.ndarray | None = None) -> mink.SE3:
        """The base's pose in the world (at ``base`` = (x, y, yaw), or where it is)."""
        x, y, yaw = self.base_pose() if base is None else base
        return mink.SE3.from_rotation_and_translation(mink.SO3.from_z_radians(float(yaw)), np.array([x, y, 0.0]))

    def tcp(self) -> mink.SE3:
        """The tool centre point's pose in the world, as the physics has it."""
        site = self.ids.tcp
        return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(self.data.site_xmat[site].reshape(3, 3)),
                                                      self.data.site_xpos[site].copy())

    def arm_q(self) -> np.ndarray:
        return self.data.qpos[self.arm_adr].copy()

    def gap(self) -> float:
        """The distance between the finger pads (m)."""
        return float(sum(self.data.qpos[self.ids.qpos[f]] for f in FINGERS))

    def touching(self, geoms: set[int]) -> tuple[bool, bool]:
        """Whether the left and the right finger pad touch any of ``geoms``."""
        left = right = False
        d = self.data
        for c in d.contact[:d.ncon]:
            pair = (int(c.geom1), int(c.geom2))
            for pad, side in zip(self._pads, (0, 1)):
                if pad in pair and (pair[0] if pair[1] == pad else pair[1]) in geoms:
                    if side == 0:
                        left = True
                    else:
                        right = True
        return left, right

    def contact_force(self, geoms: set[int], mine: set[int] | None = None) -> float:
        """The total normal force (N) between the robot's geoms (or ``mine``) and ``geoms``."""
        mine = self._robot_geoms if mine is None else mine
        total, wrench = 0.0, np.zeros(6)
        d = self.data
        for k, c in enumerate(d.contact[:d.ncon]):
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in mine and g2 in geoms) or (g2 in mine and g1 in geoms):
                mujoco.mj_contactForce(self.model, d, k, wrench)
                total += abs(wrench[0])
        return total

    def checker(self, base: np.ndarray | None = None, held: str | None = None, skip: set[int] = frozenset(),
                fingers: float | None = None) -> Checker:
        """The collision checker of this scene (:class:`~moca_sim.arm.planning.Checker`), prepared for the
        base at ``base`` (its reference if None), ``held`` in the hand and the instances ``skip`` left out."""
        if self._checker is None:
            self._checker = Checker(self)
        return self._checker.prepare(self.base_ref if base is None else base, held, skip, fingers)

    # --- kinematic placement (no physics) ------------------------------------------------------
    def place_base(self, base: np.ndarray, carried: list[int] = ()) -> None:
        """Put the base at (x, y, yaw) at once, the arm as it is relative to it, and the free bodies
        ``carried`` (their free joints' qpos addresses: what the hand holds) along with it."""
        before = self.base_frame()
        moved = [(adr, before.inverse().multiply(world_pose(self.data, adr))) for adr in carried]
        for j, v in zip(BASE_JOINTS, base):
            self.data.qpos[self.ids.qpos[j]] = v
            self.data.ctrl[self.ids.actuator[j]] = v
            self.data.qvel[self.ids.dof[j]] = 0.0
        self.base_ref = np.asarray(base, dtype=float).copy()
        after = self.base_frame()
        for adr, rel in moved:
            set_free_pose(self.model, self.data, adr, after.multiply(rel))
        mujoco.mj_kinematics(self.model, self.data)

    def set_arm(self, q: np.ndarray, fingers: float | None = None) -> None:
        """Put the arm (and the fingers) at joint positions ``q`` at once."""
        self.q_ref = np.asarray(q, dtype=float).copy()
        self.data.qpos[self.arm_adr] = self.q_ref
        self.data.ctrl[self.arm_act] = self.q_ref
        for j in ARM_JOINTS:
            self.data.qvel[self.ids.dof[j]] = 0.0
        if fingers is not None:
            self.finger_ref = fingers
            for f in FINGERS:
                self.data.qpos[self.ids.qpos[f]] = fingers
                self.data.ctrl[self.ids.actuator[f]] = fingers
        mujoco.mj_kinematics(self.model, self.data)

    def set_head(self, tilt: float) -> None:
        """Tilt the head camera (radians, + looks down)."""
        self.data.qpos[self.ids.qpos["head_tilt"]] = tilt
        self.data.ctrl[self.ids.actuator["head_tilt"]] = tilt

    # --- physics ---------------------------------------------------------------------------------
    def tick(self, n: int = 1) -> None:
        """Run ``n`` control ticks with the servos at their references."""
        d = self.data
        d.ctrl[self.arm_act] = self.q_ref
        for j, v in zip(BASE_JOINTS, self.base_ref):
            d.ctrl[self.ids.actuator[j]] = v
        for f in FINGERS:
            d.ctrl[self.ids.actuator[f]] = self.finger_ref
        start = time.perf_counter()
        mujoco.mj_step(self.model, d, nstep=self.steps_per_tick * n)
        self.stats.wall_seconds += time.perf_counter() - start
        self.stats.sim_seconds += CONTROL_DT * n
        self.stats.ticks += n
        if self.observer is not None:
            self.observer(self)

    def settle(self, target: mink.SE3 | None = None, timeout: float = SETTLE_TIME) -> float:
        """Tick until the arm's joints are still (and the tool centre point at ``target``, if given);
        the remaining position error (m)."""
        dofs = [self.ids.dof[j] for j in ARM_JOINTS]
        for _ in range(max(1, int(timeout / CONTROL_DT))):
            self.tick()
            still = np.abs(self.data.qvel[dofs]).max() < 0.02
            err = 0.0 if target is None else float(np.linalg.norm(self.tcp().translation() - target.translation()))
            if still and err < POS_TOL:
                break
        return 0.0 if target is None else float(np.linalg.norm(self.tcp().translation() - target.translation()))

    def move_joints(self, q_goal: np.ndarray, speed: float = JOINT_SPEED, stop=None) -> bool:
        """Move the arm's reference to ``q_goal`` along a minimum-jerk profile (the fastest joint peaking
        at ``speed``), then let it settle; whether the joints got there (within :data:`JOINT_TOL`), False
        too if ``stop()`` said so on the way."""
        q0 = self.q_ref.copy()
        dq = np.asarray(q_goal) - q0
        duration = max(0.3, 1.875 * float(np.abs(dq).max()) / speed)
        n = int(np.ceil(duration / CONTROL_DT))
        for k in range(1, n + 1):
            t = k / n
            self.q_ref = q0 + dq * (10 * t**3 - 15 * t**4 + 6 * t**5)
            self.tick()
            if stop is not None and stop():
                return False
        self.settle()
        return bool(np.abs(self.arm_q() - self.q_ref).max() < JOINT_TOL)

    def follow(self, path: list[np.ndarray], speed: float = JOINT_SPEED) -> bool:
        """Move the arm's reference along a joint-space polyline (a planned path, two postures or more)
        with one minimum-jerk timing over its whole length (the fastest joint peaking near ``speed``),
        then let it settle; whether the joints got to its end (within :data:`JOINT_TOL`)."""
        path = [np.asarray(q, dtype=float) for q in path]
        lengths = np.array([float(np.abs(b - a).max()) for a, b in zip(path, path[1:])])
        total = float(lengths.sum())
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        n = int(np.ceil(max(0.3, 1.875 * total / speed) / CONTROL_DT))
        for k in range(1, n + 1):
            t = k / n
            s = total * (10 * t**3 - 15 * t**4 + 6 * t**5)
            i = min(len(lengths) - 1, int(np.searchsorted(cum, s, side="right")) - 1)
            f = 0.0 if lengths[i] < 1e-12 else (s - cum[i]) / lengths[i]
            self.q_ref = path[i] + (path[i + 1] - path[i]) * float(np.clip(f, 0.0, 1.0))
            self.tick()
        self.settle()
        return bool(np.abs(self.arm_q() - self.q_ref).max() < JOINT_TOL)

    def plan_line(self, goal: mink.SE3, q0: np.ndarray | None = None, speed: float = LINE_SPEED,
                  start: mink.SE3 | None = None) -> tuple[list[np.ndarray], bool]:
        """Joint references, one per tick, that take the tool centre point along a straight line
        (and a slerp of orientation) to ``goal`` (world); whether the last one reaches it."""
        base = self.base_frame(self.base_ref)
        q = self.q_ref.copy() if q0 is None else q0.copy()
        a = base.inverse().multiply(start) if start is not None else self.ik.fk(q)
        b = base.inverse().multiply(goal)
        distance = float(np.linalg.norm(b.translation() - a.translation()))
        angle = float(np.linalg.norm(a.inverse().multiply(b).rotation().log()))
        n = max(3, int(np.ceil(max(distance / speed, angle / 1.5) / CONTROL_DT)))
        delta = a.inverse().multiply(b).log()
        refs = []
        for k in range(1, n + 1):
            target = a.multiply(mink.SE3.exp(delta * (k / n)))
            q = self.ik.track(q, target, CONTROL_DT, iterations=2)
            refs.append(q)
        for _ in range(20):  # let the reference catch up with the end of the line
            if reached(self.ik.error(q, b)):
                break
            q = self.ik.track(q, b, CONTROL_DT, iterations=2)
            refs.append(q)
        return refs, reached(self.ik.error(q, b))

    def run_refs(self, refs: list[np.ndarray], stop=None) -> bool:
        """Follow joint references, one per tick; False if ``stop()`` said so on the way."""
        for q in refs:
            self.q_ref = q
            self.tick()
            if stop is not None and stop():
                return False
        return True

    def line(self, goal: mink.SE3, speed: float = LINE_SPEED, stop=None) -> bool:
        """Move the tool centre point along a straight line to ``goal`` (world) and settle there;
        whether it got there (within :data:`LINE_TOL`: False where the IK cannot reach it or
        something stopped the arm), False too if ``stop()`` ended the motion early."""
        refs, ok = self.plan_line(goal, speed=speed)
        done = self.run_refs(refs, stop)
        if not done:
            return False
        return ok and self.settle(goal) < LINE_TOL

    def solve(self, goal: mink.SE3, q0: np.ndarray | None = None,
              base: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """Joint positions that put the tool centre point at ``goal`` (world) with the base at
        ``base`` (or its reference), and whether they reach it."""
        local = self.base_frame(self.base_ref if base is None else base).inverse().multiply(goal)
        q, pe, re = self.ik.solve(local, READY if q0 is None else q0)
        return q, reached((pe, re))

    def grip(self, close: bool, width: float | None = None, timeout: float = 0.8) -> float:
        """Close the fingers at :data:`FINGER_SPEED` until they stall on what is between them, then
        squeeze it with the servos' force (closing at once knocks a mug away); or open them to
        ``width`` (m between the pads). The gap left (m)."""
        dofs = [self.ids.dof[f] for f in FINGERS]
        adrs = [self.ids.qpos[f] for f in FINGERS]
        if close:
            ref = min(FINGER_OPEN, float(np.mean(self.data.qpos[adrs])))
            for _ in range(max(1, int(timeout / CONTROL_DT))):
                ref -= FINGER_SPEED * CONTROL_DT
                self.finger_ref = max(ref, -0.005)
                self.tick()
                if ref <= -0.005 or float(np.min(self.data.qpos[adrs])) - ref > 0.004:  # stalled on something
                    break
            self.finger_ref = -0.005
            self.tick(3)
            return self.gap()
        self.finger_ref = min(FINGER_OPEN, (width if width is not None else 2 * FINGER_OPEN) / 2)
        for k in range(max(1, int(timeout / CONTROL_DT))):
            self.tick()
            if k >= 3 and np.abs(self.data.qvel[dofs]).max() < 0.005:
                break
        return self.gap()

    def drive_base(self, goal: np.ndarray, speed: float = BASE_SPEED, stop=None) -> bool:
        """Drive the base to (x, y, yaw) along a minimum-jerk path; whether it got there."""
        b0 = self.base_ref.copy()
        delta = np.asarray(goal, dtype=float) - b0
        duration = max(0.2, 1.875 * max(float(np.hypot(*delta[:2])) / speed, abs(float(delta[2])) / 1.0))
        n = int(np.ceil(duration / CONTROL_DT))
        for k in range(1, n + 1):
            t = k / n
            self.base_ref = b0 + delta * (10 * t**3 - 15 * t**4 + 6 * t**5)
            self.tick()
            if stop is not None and stop():
                return False
        for _ in range(15):
            if np.abs(self.base_pose() - self.base_ref).max() < 0.005:
                break
            self.tick()
        return bool(np.abs(self.base_pose() - self.base_ref).max() < 0.01)
