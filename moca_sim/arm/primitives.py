"""Manipulation skills of the arm, each judged by its physical outcome.

:func:`pick` reaches a pre-grasp pose planned from the object's geometry
(:func:`~moca_sim.arm.geometry.plan_grasps`), moves in, closes the fingers until they stall on
the object (it is then held by friction alone: no weld), lifts it and folds to carry;
:func:`place` lowers what the hand holds onto one of the spots it is given until it touches, and
lets go; :func:`articulate` grips a door's or a drawer's handle and pulls (or pushes) it along
the joint's arc or line with the joint's servo slack; :func:`press` pushes a switch with the
closed fingers; :func:`cut` strokes a held knife down onto an object. Each returns an
:class:`Outcome` that says whether the world ended up as the skill meant it to (the object
between both pads and off its support, the joint at its goal, the target pressed), and each
brings the robot back to its stance (``home``) whatever happened.

Where the arm cannot reach from the stance, the holonomic base first drives towards the target
(at most :data:`~moca_sim.arm.geometry.MAX_SHIFT`, stopping short of anything its footprint would
touch, and outside a door's sweep), and drives back afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from moca_sim.arm.control import CONTROL_DT, JOINT_SPEED, LINE_TOL, Arm, rotation_z, world_pose
from moca_sim.arm.geometry import (
    BLADE_ALONG,
    DOWN,
    UP,
    Grasp,
    choose_stance,
    face_distance,
    front_of,
    geom_boxes,
    geom_set,
    handle_of,
    horizontal,
    moved,
    plan_grasps,
    pose,
    shifted,
    supports,
    unit,
)
from moca_sim.arm.ik import READY
from moca_sim.arm.planning import connect
from moca_sim.arm.robot import FINGER_OPEN, TCP_FROM_TIP, TRAY_CENTER, TRAY_HALF
from moca_sim.scene.builder import JointInfo

PRE_GRASP = 0.12  # m before the grasp pose along the approach
LIFT = 0.12  # m an object is lifted off its support
VIA = 0.15  # m further back a front approach starts, clear of the shelf or cabinet it reaches into
CORRIDOR = 0.15  # m ahead of the base's centre where the hand comes out of and back into its fold
PRESS_FORCE = 2.0  # N the fingers must press a switch with
CARRY_SPEED = 1.0  # rad/s: the joint-space speed scale of moves with something in the hand (a loaf swings out)
#: The empty arm folded over the base: upper arm up and back, forearm down, all within 0.15 m of the
#: base's axis and below the camera's view at ALFRED's default horizon (30° down).
STOW = np.array([0.0, 0.0, -1.9, 0.0, -2.7, 0.0, -0.4, 0.0])
#: The arm hanging straight down over the base's tray, the torso raised: nothing sticks out of the
#: footprint (the seed of the IK for setting things on the tray and taking them back).
HANG = np.array([0.54, 0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
#: Postures of the tool centre point in the base frame for carrying: (position, x axis, y axis).
POSTURES = {
    "carry_top": ((0.28, 0.0, 1.2), DOWN, (0.0, 1.0, 0.0)),
    "carry_side": ((0.32, 0.0, 1.12), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
}


@dataclass(frozen=True)
class Outcome:
    """How a skill went: ``ok`` if its physical outcome holds, else why not."""

    ok: bool
    message: str = ""


# --- postures ---------------------------------------------------------------------------------------
_POSTURE_Q: dict[str, np.ndarray] = {}


def posture(arm: Arm, name: str) -> np.ndarray:
    """Joint positions of ``stow`` (:data:`STOW`) or one of :data:`POSTURES` (solved once per process)."""
    if name == "stow":
        return STOW
    if name not in _POSTURE_Q:
        pos, x_axis, y_axis = POSTURES[name]
        _POSTURE_Q[name] = arm.ik.solve(pose(pos, x_axis, y_axis), READY, iterations=200)[0]
    return _POSTURE_Q[name]


def corridor(arm: Arm, target: mink.SE3) -> mink.SE3:
    """A pose of the hand just ahead of the base at ``target``'s height and orientation: where an
    approach starts and a withdrawal ends, so that the hand moves in and out along straight lines
    instead of sweeping through a counter or a shelf on its way between folded and stretched."""
    base = arm.base_frame(arm.base_ref)
    local = base.inverse().multiply(target)
    p = local.translation()
    ahead = np.array([CORRIDOR, float(np.clip(p[1], -0.1, 0.1)), float(np.clip(p[2], 0.35, 1.35))])
    return base.multiply(mink.SE3.from_rotation_and_translation(local.rotation(), ahead))


def go_home(arm: Arm, home: np.ndarray, holding: str | None = None, grasp_kind: str = "top") -> None:
    """Withdraw the hand to the corridor ahead of the base, fold the arm (to carry what it holds, or
    stowed) along a path clear of the scene where one is found, and drive back to the stance
    ``home``; where the base cannot get there, it is set there (the next frame is drawn from home)."""
    name = "stow" if holding is None else ("carry_side" if grasp_kind == "side" else "carry_top")
    if holding is None and arm.tray is not None:
        name = "carry_top"  # folded, the forearm would sweep the tray
    if holding is None and arm.gap() < 2 * FINGER_OPEN - 0.01:
        arm.grip(False)
    speed = JOINT_SPEED if holding is None else CARRY_SPEED
    checker = arm.checker(held=holding)
    local = arm.base_frame(arm.base_ref).inverse().multiply(arm.tcp()).translation()
    if np.hypot(local[0], local[1]) > CORRIDOR + 0.1:
        refs, ok = arm.plan_line(corridor(arm, arm.tcp()), speed=0.3)
        if ok and checker.refs_free(refs, tolerated=checker.hits(arm.q_ref)):
            arm.run_refs(refs)
            arm.settle()
    goal = posture(arm, name)
    path = connect(checker, arm.q_ref.copy(), goal, arm.ik.model.jnt_range)
    if path is None or not arm.follow(path, speed):
        arm.move_joints(goal, speed)
    away = np.abs(arm.base_ref - home).max() > 1e-6 or np.abs(arm.base_pose() - home).max() > 0.01
    if away and not arm.drive_base(home):
        arm.place_base(home, [arm.built.free_qpos[holding]] if holding is not None else [])


def _retreat(arm: Arm, direction, distance: float) -> None:
    arm.line(shifted(arm.tcp(), np.asarray(direction) * distance), speed=0.2)


def holds(arm: Arm, object_id: str) -> bool:
    """Whether both finger pads touch the object."""
    left, right = arm.touching(geom_set(arm, arm.built.instance_index(object_id)))
    return left and right


def _go(arm: Arm, base: np.ndarray, q: np.ndarray, target: mink.SE3, direct: bool = False,
        held: str | None = None, skip: set[int] = frozenset(), fingers: float | None = None) -> bool:
    """Drive to the stance ``base`` and bring the hand to ``target`` (joint positions ``q``) clear of the
    scene (the instances ``skip`` aside, ``held`` in the hand, the fingers at ``fingers`` each): a
    joint move to the :func:`corridor` pose and a straight line out where both are free, else a
    planned joint-space path straight to ``q``; where no free way is found, the corridor move and
    the line (or the joint move straight to ``q``) all the same. ``direct``: over the base (its
    tray), in above it from where the hand is, then straight down. Whether the hand got there."""
    arm.drive_base(base)
    if direct:
        over = arm.tcp().translation()
        over = mink.SE3.from_rotation_and_translation(target.rotation(), np.array(
            [*target.translation()[:2], max(float(over[2]), float(target.translation()[2]))]))
        return arm.line(over, speed=0.3) and arm.line(target, speed=0.3)
    checker = arm.checker(base, held, skip, fingers)
    speed = JOINT_SPEED if held is None else CARRY_SPEED
    limits = arm.ik.model.jnt_range
    via = corridor(arm, target)
    q_via, ok = arm.solve(via, q0=q)
    refs, line_ok = arm.plan_line(target, q0=q_via, speed=0.3) if ok else ([], False)
    if line_ok and checker.refs_free(refs):
        path = connect(checker, arm.q_ref.copy(), q_via, limits)
        if path is not None:
            return arm.follow(path, speed) and arm.run_refs(refs) and arm.settle(target) < LINE_TOL
    path = connect(checker, arm.q_ref.copy(), q, limits)
    if path is not None:
        return arm.follow(path, speed)
    if ok and arm.move_joints(q_via, speed):
        return arm.line(target, speed=0.3)
    return arm.move_joints(q, speed)


# --- pick and place ---------------------------------------------------------------------------------
def pick(arm: Arm, object_id: str, home: np.ndarray, drive: bool = True,
         seeds: tuple[np.ndarray, ...] = (READY,)) -> tuple[Outcome, Grasp | None]:
    """Reach a pre-grasp pose, move in, close on the object, lift it off its support and fold to carry
    (``drive=False``: the base stays at ``home``, for what lies on its own tray).

    The grasp is the first of :func:`~moca_sim.arm.geometry.plan_grasps` for which a stance reaches
    its poses with the arm clear of the scene (else the first reachable at all). Succeeds when,
    folded, both pads still touch the object and it hangs clear of where it lay."""
    grasps = plan_grasps(arm, object_id, home)
    if isinstance(grasps, str):
        return Outcome(False, grasps), None
    k = arm.built.instance_index(object_id)
    chosen = None
    for grasp in grasps:
        side = grasp.kind == "side"
        pre = shifted(grasp.tcp, -grasp.approach * PRE_GRASP)
        lift = shifted(grasp.tcp, UP * (0.03 if side else LIFT))
        poses = ([shifted(pre, -grasp.approach * VIA)] if side else []) + [pre, grasp.tcp, lift]
        opening = min(2 * FINGER_OPEN, grasp.width + 0.05)
        stance = choose_stance(arm, home, poses, grasp.tcp.translation(), 0.62 if side else 0.55, {k},
                               drive=drive, seeds=seeds, fingers=opening / 2)
        if stance is not None and (chosen is None or stance[2]):
            chosen = (grasp, side, lift, poses, opening, stance)
            if stance[2]:
                break
    if chosen is None:
        return Outcome(False, f"{object_id} is out of the arm's reach"), None
    grasp, side, lift, poses, opening, (base, sols, _) = chosen
    z0 = float(world_pose(arm.data, arm.built.free_qpos[object_id]).translation()[2])
    arm.grip(False, width=opening)
    if not _go(arm, base, sols[-3], poses[-3], direct=not drive, skip={k}, fingers=opening / 2):
        go_home(arm, home)
        return Outcome(False, f"the arm was stopped on its way to {object_id}"), None
    arm.line(grasp.tcp, speed=0.15)
    if np.linalg.norm(arm.tcp().translation() - grasp.tcp.translation()) > 0.03:
        _retreat(arm, -grasp.approach, 0.1)
        go_home(arm, home)
        return Outcome(False, f"the hand could not get to {object_id}"), None
    arm.grip(True)
    if not holds(arm, object_id):
        arm.grip(False)
        _retreat(arm, -grasp.approach, 0.1)
        go_home(arm, home)
        return Outcome(False, f"the fingers closed without holding {object_id}"), None
    arm.line(lift, speed=0.12)
    if side:
        arm.line(shifted(lift, -grasp.approach * VIA), speed=0.15)
    go_home(arm, home, object_id, grasp.kind)
    z = float(world_pose(arm.data, arm.built.free_qpos[object_id]).translation()[2])
    if holds(arm, object_id) and z > z0 + 0.02:
        return Outcome(True), grasp
    go_home(arm, home)
    return Outcome(False, f"{object_id} slipped out of the fingers"), None


def place(arm: Arm, object_id: str, spots, home: np.ndarray, from_front: bool, grasp_kind: str = "top",
          tries: int = 4, drive: bool = True, seeds: tuple[np.ndarray, ...] = (READY,)) -> Outcome:
    """Set the held object down at one of ``spots`` ((bottom-centre position, yaw) pairs, best first)
    and let go: the first spot whose approach the IK reaches from a free stance is used.

    The hand comes from above, or with ``from_front`` from the front (into a fridge, a cabinet),
    lowers the object until it touches what is under it, opens and withdraws. Succeeds when the
    fingers have let go of it; whether it stays where it was put is for the caller to judge."""
    adr = arm.built.free_qpos[object_id]
    k = arm.built.instance_index(object_id)
    in_hand = arm.tcp().inverse().multiply(world_pose(arm.data, adr))  # the object in the hand's frame
    rot = world_pose(arm.data, adr).rotation().as_matrix()
    hang = rotation_z(-np.arctan2(rot[1, 0], rot[0, 0])) @ rot  # how it hangs, its yaw taken out
    tried = 0
    for pos, yaw in spots:
        if tried == tries:
            break
        tried += 1
        candidates = []
        for turn in (0.0, np.pi):  # the footprint is the same turned half round: take the nearer wrist roll
            obj = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation_z(yaw + turn) @ hang),
                                                         np.asarray(pos, dtype=float) + [0.0, 0.0, 0.012])
            tcp = obj.multiply(in_hand.inverse())
            candidates.append((float(np.linalg.norm(arm.tcp().inverse().multiply(tcp).rotation().log())), turn, tcp))
        target = min(candidates, key=lambda c: c[:2])[2]
        toward = horizontal(target.translation() - np.array([home[0], home[1], 0.0]))
        if from_front:
            pre = shifted(target, -toward * 0.12 + UP * 0.02)
            poses = [shifted(pre, -toward * VIA), pre, target]
        else:
            pre = shifted(target, UP * PRE_GRASP)
            poses = [pre, target]
        stance = choose_stance(arm, home, poses, target.translation(), 0.62 if from_front else 0.55, {k},
                               drive=drive, seeds=seeds, held=object_id)
        if stance is None:
            continue
        base, sols, _ = stance
        if not _go(arm, base, sols[-2], poses[-2], direct=not drive, held=object_id):
            go_home(arm, home, object_id, grasp_kind)
            return Outcome(False, "the arm was stopped on its way there")
        arm.line(target, speed=0.15)
        under, mine = supports(arm, k), geom_set(arm, k)

        def touches(under=under, mine=mine) -> bool:
            return arm.contact_force(under, mine) > 1.0

        arm.line(shifted(target, DOWN * 0.04), speed=0.05, stop=touches)
        arm.grip(False, width=min(2 * FINGER_OPEN, arm.gap() + 0.04))
        arm.tick(5)
        _retreat(arm, -toward if from_front else UP, 0.2 if from_front else 0.12)
        go_home(arm, home)
        if holds(arm, object_id):
            return Outcome(False, f"{object_id} would not leave the fingers")
        return Outcome(True)
    if tried == 0:
        return Outcome(False, "no free spot to put it")
    return Outcome(False, f"none of the {tried} nearest free spots is within the arm's reach")


def stash(arm: Arm, object_id: str, home: np.ndarray) -> Outcome:
    """Set the held object down on the robot's own tray, the base staying at ``home``, to free the hand
    (a single arm opens a fridge with an apple in hand so). Succeeds when it lies on the tray, let go."""
    size = np.asarray(arm.built.spec.instance(object_id).size)
    turn = 0.0 if size[0] <= size[1] else np.pi / 2  # its long side along the tray's
    if min(size[:2]) > 2 * TRAY_HALF[0] + 0.02 or max(size[:2]) > 2 * TRAY_HALF[1] + 0.02:
        return Outcome(False, f"{object_id} does not fit on the robot's tray")
    spot = arm.base_frame(home).apply(np.asarray(TRAY_CENTER, dtype=float))
    arm.tray = object_id  # from now on the arm folds clear of the tray
    with arm.ik.leaning(HANG):
        outcome = place(arm, object_id, [(spot, float(home[2]) + turn)], home, False, drive=False,
                        seeds=(HANG, READY))
    z = float(world_pose(arm.data, arm.built.free_qpos[object_id]).translation()[2])
    if outcome.ok and abs(z - TRAY_CENTER[2]) > 0.03:
        outcome = Outcome(False, f"{object_id} fell off the robot's tray")
    if not outcome.ok and abs(z - TRAY_CENTER[2]) > 0.03:
        arm.tray = None
    return outcome


def unstash(arm: Arm, home: np.ndarray) -> tuple[Outcome, Grasp | None]:
    """Take back what :func:`stash` set on the tray."""
    object_id = arm.tray
    with arm.ik.leaning(HANG):
        outcome, grasp = pick(arm, object_id, home, drive=False, seeds=(HANG, READY))
    if outcome.ok:
        arm.tray = None
    return outcome, grasp


# --- doors and drawers ------------------------------------------------------------------------------
def articulate(arm: Arm, joint: JointInfo, goal: float, home: np.ndarray, timeout: float = 8.0) -> Outcome:
    """Grip the handle of a door or drawer and move it along the joint's arc (or line) to ``goal``.

    The joint's own servo goes slack while the hand pulls (it holds the joint where the hand left
    it afterwards). Each control tick the hand's target is the handle's pose a little further on
    from where the joint really is, so the hand leads the door and never fights it. Succeeds when
    the joint ends within a tenth of its range of ``goal`` (abstract mode's rule)."""
    m, d = arm.model, arm.data
    span = joint.range[1] - joint.range[0]
    theta0 = float(d.qpos[joint.qpos_adr])
    if abs(goal - theta0) < 0.1 * span:
        return Outcome(True)
    handle = handle_of(arm, joint)
    if handle is None:
        return Outcome(False, f"{joint.object_id} has no handle the fingers can hold")
    center, axis, radius = handle
    normal = front_of(arm, joint)
    closing = unit(np.cross(axis, normal))
    depth = min(TCP_FROM_TIP, max(0.0, face_distance(arm, center, normal, closing, radius) - 0.005))
    grasp = pose(center + normal * (TCP_FROM_TIP - depth), -normal, closing)
    if closing @ rotation_z(home[2])[:, 1] < 0:
        grasp = pose(grasp.translation(), -normal, -closing)
    delta = goal - theta0
    path = [moved(arm, joint, grasp, delta * f) for f in (0.25, 0.5, 0.75, 1.0)]
    pre = shifted(grasp, normal * PRE_GRASP)
    keep_out = _sweep(arm, joint, grasp, delta)
    door = {arm.built.instance_index(joint.object_id)}
    stance = choose_stance(arm, home, [pre, grasp, *path], path[1].translation(), 0.6, door, keep_out,
                           fingers=0.03)
    if stance is None:  # not all the way: how far does it go from the best stance?
        stance = choose_stance(arm, home, [pre, grasp, path[1]], path[0].translation(), 0.6, door, keep_out,
                               fingers=0.03)
        if stance is None:
            return Outcome(False, f"the handle of {joint.object_id} is out of the arm's reach")
    base, sols, _ = stance
    arm.grip(False, width=0.06)
    if not _go(arm, base, sols[0], pre, skip=door, fingers=0.03):
        go_home(arm, home)
        return Outcome(False, f"the arm was stopped on its way to {joint.object_id}")
    arm.line(grasp, speed=0.12)
    arm.grip(True)
    handle_geoms = {int(g) for g in np.flatnonzero(m.geom_bodyid == m.jnt_bodyid[joint.joint_id])}
    left, right = arm.touching(handle_geoms)
    if not (left and right):
        go_home(arm, home)
        return Outcome(False, f"the fingers missed the handle of {joint.object_id}")
    reached = _pull(arm, joint, grasp, theta0, goal, handle_geoms, timeout)
    arm.grip(False, width=0.06)
    _retreat(arm, front_of(arm, joint), 0.12)
    go_home(arm, home)
    end = float(d.qpos[joint.qpos_adr])
    if abs(end - goal) < 0.1 * span:
        return Outcome(True)
    what = "open" if abs(goal - joint.range[1]) < abs(goal - joint.range[0]) else "close"
    return Outcome(False, f"{joint.object_id} did not {what} ({reached}; {abs(end - theta0) / span:.0%} of the way)")


def _sweep(arm: Arm, joint: JointInfo, grasp: mink.SE3, delta: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Floor-plan segments the base must keep clear of while the door swings or the drawer slides out:
    the leaf from its hinge to past the handle at a few angles, or the drawer's front at its end."""
    anchor = arm.data.xanchor[joint.joint_id][:2]
    segments = []
    for f in np.linspace(0.0, 1.0, 5):
        p = moved(arm, joint, grasp, delta * f).translation()[:2]
        if joint.kind == "hinge":
            past = 1.0 + 0.08 / max(0.05, float(np.linalg.norm(p - anchor)))  # the leaf runs on past the handle
            segments.append((anchor.copy(), anchor + (p - anchor) * past))
        elif f == 1.0:
            side = np.array([-front_of(arm, joint)[1], front_of(arm, joint)[0]]) * 0.25
            segments.append((p - side, p + side))
    return segments


def _pull(arm: Arm, joint: JointInfo, grasp: mink.SE3, theta0: float, goal: float, handle: set[int],
          timeout: float) -> str:
    """Move the gripped handle towards ``goal`` with the servo slack; how the pull ended."""
    m, d = arm.model, arm.data
    a = joint.actuator_id
    gains = m.actuator_gainprm[a, 0], m.actuator_biasprm[a, 1], m.actuator_biasprm[a, 2]
    m.actuator_gainprm[a, 0] = m.actuator_biasprm[a, 1] = m.actuator_biasprm[a, 2] = 0.0
    span = joint.range[1] - joint.range[0]
    lever = 1.0 if joint.kind == "slide" else max(0.05, float(np.linalg.norm(
        grasp.translation() - d.xanchor[joint.joint_id] - d.xaxis[joint.joint_id] * (
            (grasp.translation() - d.xanchor[joint.joint_id]) @ d.xaxis[joint.joint_id]))))
    lead = 0.04 / lever  # the hand leads the handle by about 4 cm
    start = mink.SE3(grasp.wxyz_xyz.copy())
    history, lost, why = [], 0, "timed out"
    try:
        for _ in range(int(timeout / CONTROL_DT)):
            theta = float(d.qpos[joint.qpos_adr])
            if abs(goal - theta) < 0.03 * span:
                why = "reached"
                break
            cmd = theta + float(np.clip(goal - theta, -lead, lead))
            target = moved(arm, joint, grasp, cmd - theta)
            local = arm.base_frame(arm.base_ref).inverse().multiply(target)
            arm.q_ref = arm.ik.track(arm.q_ref, local, CONTROL_DT, iterations=2)
            arm.tick()
            grasp = moved(arm, joint, start, float(d.qpos[joint.qpos_adr]) - theta0)
            left, right = arm.touching(handle)
            lost = 0 if (left or right) else lost + 1
            if lost > 10:
                why = "the handle slipped out of the fingers"
                break
            history.append(theta)
            if len(history) > 40 and abs(history[-1] - history[-40]) < 0.01 * span:
                why = "it stopped moving"
                break
    finally:
        m.actuator_gainprm[a, 0], m.actuator_biasprm[a, 1], m.actuator_biasprm[a, 2] = gains
        d.ctrl[a] = float(np.clip(d.qpos[joint.qpos_adr], *joint.range))
    return why


# --- switches and knives ----------------------------------------------------------------------------
def surface_point(arm: Arm, index: int, center: np.ndarray, toward: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Where a push along ``toward`` at about ``center``'s height first meets instance ``index``'s solid
    geometry (rays cast at a few heights and offsets beside it: a lamp's pole, a faucet's spout);
    the face of its box if no ray meets it."""
    m, d = arm.model, arm.data
    reach = float(abs(toward[0]) * half[0] + abs(toward[1]) * half[1])
    side = np.array([-toward[1], toward[0], 0.0])
    geomid = np.zeros(1, dtype=np.int32)
    best = None
    for dz in (0.0, 0.05, -0.05, 0.1, -0.1):
        for dy in (0.0, 0.03, -0.03):
            start = center + UP * dz + side * dy - toward * (reach + 0.3)
            dist = mujoco.mj_ray(m, d, start, toward, None, 1, arm.ids.base_body, geomid)
            if dist >= 0 and arm.built.geom_instance[geomid[0]] == index and m.geom_contype[geomid[0]]:
                hit = start + toward * dist
                if best is None or abs(dz) + abs(dy) < best[0]:
                    best = (abs(dz) + abs(dy), hit)
        if best is not None:
            break
    return best[1] if best is not None else center - toward * reach


def press(arm: Arm, object_id: str, home: np.ndarray) -> Outcome:
    """Push the object's face nearest the robot with the closed fingers' tips; succeeds when they press
    it with at least :data:`PRESS_FORCE`."""
    k = arm.built.instance_index(object_id)
    geoms = geom_set(arm, k)
    if not geoms:
        return Outcome(False, f"{object_id} has nothing solid to press")
    lo, hi = geom_boxes(arm, np.array(sorted(geoms)))
    lo, hi = lo.min(0), hi.max(0)
    center = (lo + hi) / 2
    center[2] = float(np.clip(center[2], 0.25, 1.6))
    half = (hi - lo) / 2
    yaw = np.radians(arm.built.spec.instance(object_id).yaw)
    front = np.array([-np.sin(yaw), np.cos(yaw), 0.0])  # where a switch, a knob, a screen faces
    toward = horizontal(center - np.array([home[0], home[1], center[2]]))
    if front @ toward < -0.3:  # push straight into its face, not askew (the hand's corners would hit the wall)
        toward = -front
    face = surface_point(arm, k, center, toward, half)
    contact = pose(face - toward * TCP_FROM_TIP, toward, np.cross(UP, toward))  # fingers' closing axis level
    pre = shifted(contact, -toward * 0.1)
    push = shifted(contact, toward * 0.04)
    stance = choose_stance(arm, home, [pre, contact, push], face, 0.6, {k}, fingers=0.0)
    if stance is None:
        return Outcome(False, f"{object_id} is out of the arm's reach")
    base, sols, _ = stance
    arm.grip(True)
    if not _go(arm, base, sols[0], pre, skip={k}, fingers=0.0):
        go_home(arm, home)
        return Outcome(False, f"the arm was stopped on its way to {object_id}")
    peak = [0.0]

    def pressed() -> bool:
        peak[0] = max(peak[0], arm.contact_force(geoms))
        return peak[0] >= PRESS_FORCE

    arm.line(push, speed=0.08, stop=pressed)
    arm.tick(3)
    pressed()
    _retreat(arm, -toward, 0.1)
    go_home(arm, home)
    if peak[0] >= PRESS_FORCE:
        return Outcome(True)
    return Outcome(False, f"the fingers did not press {object_id} (at most {peak[0]:.1f} N)")


def cut(arm: Arm, knife: str, object_id: str, home: np.ndarray, grasp_kind: str) -> Outcome:
    """Bring the held knife's blade over the object and stroke it down onto it, sawing once; succeeds
    when the blade presses the object from above."""
    k = arm.built.instance_index(object_id)
    target_geoms, blade_geoms = geom_set(arm, k), geom_set(arm, arm.built.instance_index(knife))
    lo, hi = geom_boxes(arm, np.array(sorted(target_geoms)))
    top = np.array([(lo[:, 0].min() + hi[:, 0].max()) / 2, (lo[:, 1].min() + hi[:, 1].max()) / 2, hi[:, 2].max()])
    knife_pose = world_pose(arm.data, arm.built.free_qpos[knife])
    depth = arm.built.spec.instance(knife).size[1]
    blade = knife_pose.apply(np.array([0.0, BLADE_ALONG * depth, 0.0]))
    tcp = arm.tcp()
    above = shifted(tcp, top + UP * 0.04 - blade)
    down = shifted(above, DOWN * 0.08)
    along = knife_pose.rotation().as_matrix()[:, 1]
    stance = choose_stance(arm, home, [above, down], top, 0.55, {k, arm.built.instance_index(knife)}, held=knife)
    if stance is None:
        return Outcome(False, f"{object_id} is out of the knife's reach")
    base, sols, _ = stance
    if not _go(arm, base, sols[0], above, held=knife, skip={k}):
        go_home(arm, home, knife, grasp_kind)
        return Outcome(False, f"the arm was stopped on its way to {object_id}")
    peak = [0.0]

    def touched() -> bool:
        peak[0] = max(peak[0], arm.contact_force(target_geoms, blade_geoms))
        return peak[0] >= PRESS_FORCE

    arm.line(down, speed=0.06, stop=touched)
    if peak[0] >= PRESS_FORCE:  # a sawing stroke along the blade while it rests on the object
        here = arm.tcp()
        for offset in (0.02, -0.02, 0.0):
            arm.line(shifted(here, along * offset + DOWN * 0.005), speed=0.08)
    _retreat(arm, UP, 0.1)
    go_home(arm, home, knife, grasp_kind)
    if not holds(arm, knife):
        return Outcome(False, f"the {arm.built.type_of(knife)} slipped out of the fingers")
    if peak[0] >= PRESS_FORCE:
        return Outcome(True)
    return Outcome(False, f"the blade did not reach {object_id}")
