"""The robot: a holonomic base, a mast with the head camera at 1.5 m, a lifting torso, a 7-DoF arm
and a parallel gripper, built by the project with ``MjSpec`` (no downloaded model).

Frames. The base frame has x forward, y left, z up, its origin on the floor at the centre of the
base; the scene puts it where the agent stands, turned as the agent faces (yaw = 90° − ALFRED's
rotation). The gripper frame (site ``robot/tcp``, the tool centre point between the finger pads)
has x along the approach (out of the palm), y along the fingers' closing direction, z = x × y.

Structure (joint: type, range):

```
robot            base_x, base_y: slide; base_yaw: hinge     base Ø 0.4 m with a tray on top, mast to 1.46 m
├── head         head_tilt: hinge about y (+ looks down)    camera robot/eye at 1.5 m
└── torso        lift: slide z 0–0.6 m                       shoulder 0.62–1.22 m above the floor
    └── j1 pan (z) · j2 pitch (y) · j3 roll (x) · upper arm 0.38 m · j4 elbow (y) · j5 roll (x) ·
        forearm 0.34 m · j6 wrist pitch (y) · j7 wrist roll (x) · palm · finger_l, finger_r: slide 0–90 mm
```

Every joint has a position actuator (``robot/<joint>``) whose ``ctrl`` is the joint's target; the
robot's bodies are gravity-compensated (the actuators carry only what the hand holds), and the
finger servos squeeze with at most :data:`GRIP_FORCE`. Robot geoms collide with the scene
(contype 2, conaffinity 1) and never with each other.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

PREFIX = "robot/"
#: The base's radius: the agent's (moca_sim.sim.agent.AGENT_RADIUS).
BASE_RADIUS = 0.2
#: The head camera's height: ALFRED's eye height (moca_sim.sim.agent.EYE_HEIGHT).
EYE_HEIGHT = 1.5
LIFT_RANGE = (0.0, 0.6)
#: The tray on the base's top (centre of its floor, half extents): where the hand sets what it holds
#: down to have itself free (to open a fridge with an apple in hand).
TRAY_CENTER, TRAY_HALF = (0.075, 0.0, 0.26), (0.075, 0.12)
SHOULDER = (0.06, 0.0, 0.62)  # in the torso's frame, at lift 0
UPPER_ARM, FOREARM = 0.38, 0.34
PALM = 0.10  # wrist centre to the fingers' base
PAD_LENGTH, PAD_THICK, PAD_HEIGHT = 0.045, 0.012, 0.024
TCP_FROM_TIP = 0.015  # the tool centre point lies this far back from the finger tips
FINGER_OPEN = 0.09  # each finger's travel: the gripper opens to 0.18 m (a loaf of bread, a CD)
GRIP_FORCE = 30.0  # N, the most each finger servo pushes with
FINGER_FRICTION = (1.5, 0.02, 0.0001)
#: The pads' contacts (their priority makes them the pads' own): stiff and hard, so a squeeze of
#: :data:`GRIP_FORCE` sinks them under 2 mm into what they hold.
PAD_SOLREF, PAD_SOLIMP = (0.004, 1.0), (0.95, 0.99, 0.001, 0.5, 2.0)
#: Joints the inverse kinematics moves (the torso lift and the arm), in order.
ARM_JOINTS = ("lift", "j1", "j2", "j3", "j4", "j5", "j6", "j7")
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
FINGERS = ("finger_l", "finger_r")
_RANGES = {
    "lift": LIFT_RANGE, "j1": (-2.8, 2.8), "j2": (-1.9, 1.9), "j3": (-2.9, 2.9), "j4": (-2.7, 2.7),
    "j5": (-2.9, 2.9), "j6": (-2.0, 2.0), "j7": (-2.9, 2.9), "head_tilt": (-0.6, 1.1),
}
#: Position servo stiffness (N/m or N·m/rad), force limit, joint armature: stiff enough that a 2 kg
#: load at full reach bends the arm by under a centimetre; critically damped for each joint's inertia.
_SERVO = {
    "base_x": (2e5, 4000.0, 5.0), "base_y": (2e5, 4000.0, 5.0), "base_yaw": (2e4, 800.0, 2.0),
    "lift": (2e4, 1000.0, 1.0),
    "j1": (3000.0, 200.0, 0.1), "j2": (3000.0, 200.0, 0.1), "j3": (1500.0, 120.0, 0.1),
    "j4": (2000.0, 120.0, 0.1), "j5": (500.0, 40.0, 0.05), "j6": (500.0, 40.0, 0.05), "j7": (200.0, 20.0, 0.05),
    "head_tilt": (200.0, 20.0, 0.05),
    "finger_l": (3000.0, GRIP_FORCE, 0.01), "finger_r": (3000.0, GRIP_FORCE, 0.01),
}
_ROBOT_CONTACT = {"contype": 2, "conaffinity": 1}
_NO_CONTACT = {"contype": 0, "conaffinity": 0}
_DARK, _LIGHT, _ACCENT = [0.15, 0.16, 0.18, 1.0], [0.78, 0.79, 0.8, 1.0], [0.95, 0.55, 0.1, 1.0]
_CAPSULE, _BOX, _CYLINDER = mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER


def _quat_from_axes(x_axis, y_axis) -> list[float]:
    """The quaternion of the frame whose x and y axes are these (z = x × y)."""
    x, y = np.asarray(x_axis, dtype=float), np.asarray(y_axis, dtype=float)
    mat = np.stack([x, y, np.cross(x, y)], axis=1)
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, mat.ravel())
    return q.tolist()


_ACROSS_Q = _quat_from_axes([1, 0, 0], [0, 0, 1])  # a cylinder lying across the arm (its axis along y)


def add_robot(mj: mujoco.MjSpec, mobile: bool = True, hand: bool = True) -> None:
    """Add the robot to ``mj`` (a scene's MjSpec, through the builder's ``extend`` hook).

    ``mobile``: the base moves on its x, y and yaw joints (in a scene); without, it is fixed at the
    origin (the model the inverse kinematics works in). ``hand``: the finger and head joints and
    their servos (the IK model leaves them out).
    """
    base = mj.worldbody.add_body(name=PREFIX + "base", pos=[0.0, 0.0, 0.0], gravcomp=1.0)
    if mobile:
        base.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER  # it is driven: never put to sleep
        for name, jtype, axis in (("base_x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                                  ("base_y", mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
                                  ("base_yaw", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1])):
            _joint(base, name, jtype, axis, limited=False)
    base.add_geom(name=PREFIX + "base", type=_CYLINDER, size=[BASE_RADIUS, 0.12, 0], pos=[0, 0, 0.14], rgba=_DARK,
                  density=300.0, **_ROBOT_CONTACT)
    base.add_geom(name=PREFIX + "bumper", type=_CYLINDER, size=[BASE_RADIUS + 0.005, 0.015, 0], pos=[0, 0, 0.2],
                  rgba=_ACCENT, density=0.0, **_NO_CONTACT)
    base.add_geom(name=PREFIX + "mast", type=_BOX, size=[0.04, 0.06, 0.6], pos=[-0.06, 0, 0.86], rgba=_LIGHT,
                  density=300.0, **_ROBOT_CONTACT)
    tx, ty, tz = TRAY_CENTER
    for k, (pos, half) in enumerate((((tx + TRAY_HALF[0], 0.0), (0.005, TRAY_HALF[1])),
                                     ((tx - TRAY_HALF[0], 0.0), (0.005, TRAY_HALF[1])),
                                     ((tx, TRAY_HALF[1]), (TRAY_HALF[0], 0.005)),
                                     ((tx, -TRAY_HALF[1]), (TRAY_HALF[0], 0.005)))):
        base.add_geom(name=f"{PREFIX}tray{k}", type=_BOX, size=[half[0], half[1], 0.012], pos=[*pos, tz + 0.012],
                      rgba=_ACCENT, density=0.0, **_ROBOT_CONTACT)
    head = base.add_body(name=PREFIX + "head", pos=[0.0, 0.0, EYE_HEIGHT], gravcomp=1.0)
    if hand:
        _joint(head, "head_tilt", mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])
    head.add_geom(name=PREFIX + "head", type=_BOX, size=[0.05, 0.09, 0.05], pos=[-0.09, 0, 0.0], rgba=_DARK,
                  density=300.0, **_NO_CONTACT)
    # MuJoCo cameras look along their −z with +y up: −z is the head's +x, +y its +z
    head.add_camera(name=PREFIX + "eye", pos=[0.0, 0.0, 0.0], quat=_quat_from_axes([0, -1, 0], [0, 0, 1]), fovy=90.0)

    torso = base.add_body(name=PREFIX + "torso", pos=[0.0, 0.0, 0.0], gravcomp=1.0)
    _joint(torso, "lift", mujoco.mjtJoint.mjJNT_SLIDE, [0, 0, 1])
    torso.add_geom(name=PREFIX + "carriage", type=_BOX, size=[0.05, 0.075, 0.06], pos=[0.0, 0, SHOULDER[2]],
                   rgba=_DARK, density=500.0, **_NO_CONTACT)
    link = torso.add_body(name=PREFIX + "shoulder", pos=list(SHOULDER), gravcomp=1.0)
    _joint(link, "j1", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1])
    link.add_geom(name=PREFIX + "shoulder", type=_CYLINDER, size=[0.055, 0.05, 0], rgba=_ACCENT, density=500.0,
                  **_NO_CONTACT)
    link = link.add_body(name=PREFIX + "upper_arm_pitch", gravcomp=1.0, mass=0.2, inertia=[2e-4, 2e-4, 2e-4],
                         explicitinertial=True)
    _joint(link, "j2", mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])
    link = link.add_body(name=PREFIX + "upper_arm", gravcomp=1.0)
    _joint(link, "j3", mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0])
    link.add_geom(name=PREFIX + "upper_arm", type=_CAPSULE, fromto=[0.06, 0, 0, UPPER_ARM - 0.05, 0, 0],
                  size=[0.042, 0, 0], rgba=_LIGHT, density=600.0, **_ROBOT_CONTACT)
    link = link.add_body(name=PREFIX + "elbow", pos=[UPPER_ARM, 0, 0], gravcomp=1.0)
    _joint(link, "j4", mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])
    link.add_geom(name=PREFIX + "elbow", type=_CYLINDER, size=[0.045, 0.045, 0], quat=_ACROSS_Q,
                  rgba=_ACCENT, density=500.0, **_NO_CONTACT)
    link = link.add_body(name=PREFIX + "forearm", gravcomp=1.0)
    _joint(link, "j5", mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0])
    link.add_geom(name=PREFIX + "forearm", type=_CAPSULE, fromto=[0.05, 0, 0, FOREARM - 0.05, 0, 0], size=[0.035, 0, 0],
                  rgba=_LIGHT, density=600.0, **_ROBOT_CONTACT)
    link = link.add_body(name=PREFIX + "wrist", pos=[FOREARM, 0, 0], gravcomp=1.0)
    _joint(link, "j6", mujoco.mjtJoint.mjJNT_HINGE, [0, 1, 0])
    link.add_geom(name=PREFIX + "wrist", type=_CYLINDER, size=[0.035, 0.035, 0], quat=_ACROSS_Q,
                  rgba=_ACCENT, density=500.0, **_NO_CONTACT)
    hand_body = link.add_body(name=PREFIX + "hand", gravcomp=1.0)
    _joint(hand_body, "j7", mujoco.mjtJoint.mjJNT_HINGE, [1, 0, 0])
    hand_body.add_geom(name=PREFIX + "palm", type=_BOX, size=[0.035, FINGER_OPEN + PAD_THICK + 0.005, 0.03],
                       pos=[PALM - 0.035, 0, 0], rgba=_DARK,
                       density=500.0, **_ROBOT_CONTACT)
    tcp_x = PALM + PAD_LENGTH - TCP_FROM_TIP
    hand_body.add_site(name=PREFIX + "tcp", pos=[tcp_x, 0, 0], size=[0.006, 0, 0], rgba=[1, 0, 0, 0.0])
    for name, side in (("finger_l", 1.0), ("finger_r", -1.0)):
        finger = hand_body.add_body(name=PREFIX + name, pos=[PALM, 0, 0], gravcomp=1.0)
        if hand:
            j = _joint(finger, name, mujoco.mjtJoint.mjJNT_SLIDE, [0, side, 0], rng=(0.0, FINGER_OPEN))
            j.solref_limit = [0.005, 1.0]  # a stiff stop where the pads meet
        finger.add_geom(name=PREFIX + name, type=_BOX, size=[PAD_LENGTH / 2, PAD_THICK / 2, PAD_HEIGHT / 2],
                        pos=[PAD_LENGTH / 2, side * PAD_THICK / 2, 0], rgba=_LIGHT, density=800.0,
                        friction=list(FINGER_FRICTION), condim=4, priority=1, solref=list(PAD_SOLREF),
                        solimp=list(PAD_SOLIMP), **_ROBOT_CONTACT)
    if hand:
        for name in ("head_tilt", *FINGERS):
            _servo(mj, name)
    for name in ARM_JOINTS:
        _servo(mj, name)
    if mobile:
        for name in BASE_JOINTS:
            _servo(mj, name)


def _joint(body, name: str, jtype, axis, limited: bool = True, rng: tuple[float, float] | None = None):
    kw = {}
    if limited:
        kw = {"range": list(rng or _RANGES[name]), "limited": mujoco.mjtLimited.mjLIMITED_TRUE}
    return body.add_joint(name=PREFIX + name, type=jtype, axis=list(axis), armature=_SERVO[name][2], damping=0.5, **kw)


def _servo(mj: mujoco.MjSpec, name: str) -> None:
    kp, force, _ = _SERVO[name]
    act = mj.add_actuator(name=PREFIX + name, target=PREFIX + name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          forcerange=[-force, force], forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    if name in _RANGES or name in FINGERS:
        lo, hi = _RANGES.get(name, (-0.005, FINGER_OPEN))
        act.ctrlrange, act.ctrllimited = [lo, hi], mujoco.mjtLimited.mjLIMITED_TRUE
    act.set_to_position(kp=kp, dampratio=1.0)


@functools.cache
def _reference() -> mujoco.MjModel:
    mj = mujoco.MjSpec()
    mj.compiler.degree = False
    add_robot(mj)
    return mj.compile()


def restore_servos(model: mujoco.MjModel) -> None:
    """Give the robot's servos and joints in a scene model the gains and damping :func:`add_robot` made.

    The scene builder tunes every actuator it finds for a door's motion once the model is compiled,
    the robot's among them; this undoes that for the robot's."""
    ref = _reference()
    for a in range(ref.nu):
        name = ref.actuator(a).name
        b = model.actuator(name).id
        model.actuator_gainprm[b], model.actuator_biasprm[b] = ref.actuator_gainprm[a], ref.actuator_biasprm[a]
        j, k = ref.actuator_trnid[a, 0], model.actuator_trnid[b, 0]
        dof, dof_b = ref.jnt_dofadr[j], model.jnt_dofadr[k]
        model.dof_damping[dof_b], model.dof_frictionloss[dof_b] = ref.dof_damping[dof], ref.dof_frictionloss[dof]


def ik_model() -> mujoco.MjModel:
    """The robot alone, base fixed at the origin, without fingers and head: the model the IK works in."""
    mj = mujoco.MjSpec()
    mj.modelname = "moca_sim_robot_ik"
    mj.compiler.degree = False
    add_robot(mj, mobile=False, hand=False)
    return mj.compile()


@dataclass(frozen=True)
class RobotIds:
    """Where the robot lives in a compiled scene model: qpos/dof addresses and actuators by joint name,
    its geoms, the finger pads, the tool centre point, the camera, the base body and the tray's geoms
    (the base's top and the rims)."""

    qpos: dict[str, int]
    dof: dict[str, int]
    actuator: dict[str, int]
    geoms: np.ndarray
    pads: tuple[int, int]
    palm: int
    tcp: int
    camera: int
    base_body: int
    tray: tuple[int, ...]

    @classmethod
    def find(cls, model: mujoco.MjModel) -> RobotIds:
        names = (*BASE_JOINTS, *ARM_JOINTS, "head_tilt", *FINGERS)
        qpos, dof, act = {}, {}, {}
        for name in names:
            j = model.joint(PREFIX + name).id
            qpos[name], dof[name] = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
            act[name] = model.actuator(PREFIX + name).id
        base = model.body(PREFIX + "base").id
        geoms = np.flatnonzero(model.body_rootid[model.geom_bodyid] == base)
        tray = tuple(model.geom(PREFIX + name).id for name in ("base", "tray0", "tray1", "tray2", "tray3"))
        return cls(qpos, dof, act, geoms, (model.geom(PREFIX + "finger_l").id, model.geom(PREFIX + "finger_r").id),
                   model.geom(PREFIX + "palm").id, model.site(PREFIX + "tcp").id, model.camera(PREFIX + "eye").id, base,
                   tray)
