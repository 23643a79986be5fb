"""What the arm's skills read off the scene's geometry: grasps, handles, push points and stances.

Everything here is computed from the compiled model and its current state (geom boxes, body
poses, joint axes) and the SceneSpec's instance sizes; nothing moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from moca_sim.arm.control import Arm, frame, rotation_z, world_pose
from moca_sim.catalog import get_class
from moca_sim.arm.ik import READY
from moca_sim.arm.robot import BASE_RADIUS, EYE_HEIGHT, FINGER_OPEN, PAD_LENGTH, TCP_FROM_TIP
from moca_sim.scene.builder import JointInfo

MAX_SHIFT = 0.6  # m the base may drive away from its stance
BASE_CLEARANCE = 0.03  # m kept between the base's footprint and anything
MAX_GRASP_WIDTH = 2 * FINGER_OPEN - 0.025  # the widest thing the fingers close across (m)
HAND_HEIGHT = 0.22  # m of free space the hand needs above an object to grasp it from above
HANDLE_RADIUS = 0.012  # m: the thickest rod on a door or drawer that counts as its handle
_RODS = (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE))
DOWN, UP = np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, 1.0])
#: Where along its length (fraction of its depth from the centre, +y is the tip) a class is grasped:
#: knives by the grip.
GRASP_ALONG = {"Knife": -0.3, "ButterKnife": -0.3}
#: Where a knife's blade meets what it cuts (fraction of its depth from the centre).
BLADE_ALONG = 0.22


@dataclass(frozen=True)
class Grasp:
    """A planned grasp: ``kind`` (``top``, ``rim`` or ``side``), the tool centre point's world pose, the
    unit direction the hand moves in along to it, and the width the fingers close across (m)."""

    kind: str
    tcp: mink.SE3
    approach: np.ndarray
    width: float


def pose(pos, x_axis, y_axis) -> mink.SE3:
    """A world pose from a position and the frame's x and y axes."""
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(frame(x_axis, y_axis)),
                                                  np.asarray(pos, dtype=float))


def shifted(p: mink.SE3, offset) -> mink.SE3:
    """``p`` moved by a world offset."""
    return mink.SE3.from_rotation_and_translation(p.rotation(), p.translation() + np.asarray(offset, dtype=float))


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / max(1e-9, float(np.linalg.norm(v)))


def horizontal(v) -> np.ndarray:
    return unit([v[0], v[1], 0.0])


# --- the scene's geoms -----------------------------------------------------------------------------
def solid_geoms(arm: Arm, index: int) -> np.ndarray:
    """The colliding geoms of instance ``index``."""
    m = arm.model
    return np.flatnonzero((arm.built.geom_instance == index) & ((m.geom_contype != 0) | (m.geom_conaffinity != 0)))


def geom_set(arm: Arm, index: int) -> set[int]:
    return {int(g) for g in solid_geoms(arm, index)}


def geom_boxes(arm: Arm, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-axis bounding boxes (low, high) of ``geoms``."""
    m, d = arm.model, arm.data
    rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
    center = d.geom_xpos[geoms] + np.einsum("gij,gj->gi", rot, m.geom_aabb[geoms, :3])
    half = np.einsum("gij,gj->gi", np.abs(rot), m.geom_aabb[geoms, 3:])
    return center - half, center + half


def obstacles(arm: Arm, skip: set[int] = frozenset()) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes of every solid geom of the scene but the robot's and those of instances ``skip``
    (walls included; the floor lies below anything the robot's footprint is tested at)."""
    m, built = arm.model, arm.built
    solid = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    robot = np.zeros(m.ngeom, dtype=bool)
    robot[arm.ids.geoms] = True
    keep = solid & ~robot & ~np.isin(built.geom_instance, list(skip))
    return geom_boxes(arm, np.flatnonzero(keep))


def supports(arm: Arm, index: int) -> set[int]:
    """Every solid geom but the robot's (its tray aside) and instance ``index``'s: what that instance can
    come to rest on."""
    m = arm.model
    solid = np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0))
    robot = {int(g) for g in arm.ids.geoms} - set(arm.ids.tray)
    return {int(g) for g in solid} - robot - geom_set(arm, index)


def column_free(arm: Arm, center: np.ndarray, half: np.ndarray, z0: float, height: float, skip: set[int]) -> bool:
    """Whether no obstacle box overlaps the upright box of half extents ``half`` (x, y) over ``center``
    from ``z0`` up by ``height``."""
    lo, hi = obstacles(arm, skip)
    over = (lo[:, 0] < center[0] + half[0]) & (hi[:, 0] > center[0] - half[0]) & \
           (lo[:, 1] < center[1] + half[1]) & (hi[:, 1] > center[1] - half[1]) & \
           (hi[:, 2] > z0 + 0.005) & (lo[:, 2] < z0 + height)
    return not over.any()


# --- grasps ------------------------------------------------------------------------------------------
def object_geometry(arm: Arm, object_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A free object's (world rotation, world centre of its box, full size (w, d, h)).

    Upright, the box is the instance's own (x across, y deep); toppled, the world-axis box of its geoms."""
    inst = arm.built.spec.instance(object_id)
    body = world_pose(arm.data, arm.built.free_qpos[object_id])
    rot = body.rotation().as_matrix()
    size = np.asarray(inst.size, dtype=float)
    if rot[2, 2] > 0.9:
        return rot, body.translation() + rot @ np.array([0.0, 0.0, size[2] / 2]), size
    lo, hi = geom_boxes(arm, solid_geoms(arm, arm.built.instance_index(object_id)))
    lo, hi = lo.min(0), hi.max(0)
    return np.eye(3), (lo + hi) / 2, hi - lo


def plan_grasps(arm: Arm, object_id: str, base: np.ndarray) -> list[Grasp] | str:
    """The grasps for a free object, seen from a base at (x, y, yaw), best first (why there is none, if
    none).

    From above where nothing hangs over the object within :data:`HAND_HEIGHT`: fingers across its
    narrower side if that fits between them (a knife by its grip; the pads reach down to 2 mm over
    what it lies on, so that they take a CD by its edge), else, for a dish or a pan (a pickupable
    receptacle), pinching its rim nearest the robot. From the front: along each of its sides
    within 60° of the robot's line of approach that leaves a width the fingers close across,
    narrowest first; first where something hangs over it (a shelf, a fridge), after the grasp from
    above otherwise (the arm may not get in above it: a shelf higher up, a cabinet over a counter)."""
    k = arm.built.instance_index(object_id)
    cls_name = arm.built.type_of(object_id)
    rot, center, size = object_geometry(arm, object_id)
    bottom, top = center[2] - size[2] / 2, center[2] + size[2] / 2
    toward = horizontal(center - np.array([base[0], base[1], center[2]]))
    left = rotation_z(base[2])[:, 1]
    axes = [horizontal(rot[:, 0]), horizontal(rot[:, 1])]
    center = center + axes[1] * GRASP_ALONG.get(cls_name, 0.0) * size[1]
    # what stands beside it (a bin's walls) does not count: only what hangs over its footprint
    half = np.maximum(0.01, 0.5 * (np.abs(rot[:2, :2]) @ size[:2]) - 0.01)
    above: list[Grasp] = []
    why = ""
    if column_free(arm, center, half, top, HAND_HEIGHT, {k}):
        narrow = int(np.argmin(size[:2]))
        if size[narrow] <= MAX_GRASP_WIDTH:
            close = axes[narrow] * (1.0 if axes[narrow] @ left >= 0 else -1.0)
            z = max(bottom + TCP_FROM_TIP + 0.002, top - (PAD_LENGTH - TCP_FROM_TIP))  # the palm at its top
            above.append(Grasp("top", pose([center[0], center[1], z], DOWN, close), DOWN, float(size[narrow])))
        elif get_class(cls_name).receptacle:
            # a dish or a pan: pinch the rim nearest the robot, the fingers closing along the radius
            j = int(np.argmax([abs(a @ toward) for a in axes]))
            radial = axes[j] * np.sign(axes[j] @ toward)
            edge = center - radial * (size[j] / 2 - 0.02)
            z = bottom + TCP_FROM_TIP + 0.004 if size[2] < 0.05 else top - 0.025
            close = radial if radial @ left >= 0 else -radial
            above.append(Grasp("rim", pose([edge[0], edge[1], z], DOWN, close), DOWN, 0.04))
        else:
            why = f"{object_id} is {size[narrow]:.2f} m across its narrow side, wider than the gripper opens"
    front = []
    for j in (0, 1):
        for sign in (1.0, -1.0):
            approach = axes[j] * sign
            width = float(size[1 - j])
            if approach @ toward >= np.cos(np.radians(60)) and width <= MAX_GRASP_WIDTH:
                front.append((width, -float(approach @ toward), approach))
    side = []
    for width, _, approach in sorted(front, key=lambda f: f[:2]):
        across = np.array([-approach[1], approach[0], 0.0])
        z = bottom + float(np.clip(0.45 * size[2], 0.015, 0.06))
        side.append(Grasp("side", pose([center[0], center[1], z], approach, across), approach, width))
    grasps = above + side if above else side
    if grasps:
        return grasps
    if why:
        return why
    if min(size[:2]) <= MAX_GRASP_WIDTH:
        return f"{object_id} shows the robot no side the fingers close across"
    return f"{object_id} is {float(min(size[:2])):.2f} m wide from the front, wider than the gripper opens"


# --- doors and drawers -----------------------------------------------------------------------------
def solid_handles(mj: mujoco.MjSpec) -> None:
    """Make the handles of doors and drawers collide, in a scene's MjSpec before it is compiled.

    In abstract mode they are only drawn; the fingers need something to close on. (It must happen
    before compiling: MuJoCo bounds each body's collision geoms for its broadphase then.)"""
    for body in mj.bodies:
        if not body.joints or body.name.startswith("robot/"):
            continue
        for geom in body.geoms:
            if geom.type in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE) \
                    and geom.size[0] <= HANDLE_RADIUS and geom.contype == 0:
                geom.contype = geom.conaffinity = 1


def handle_rods(model: mujoco.MjModel, body: int) -> list[int]:
    """The geoms of a link body that are handles: cylinders and capsules no thicker than :data:`HANDLE_RADIUS`."""
    return [int(g) for g in np.flatnonzero(model.geom_bodyid == body)
            if int(model.geom_type[g]) in _RODS and model.geom_size[g, 0] <= HANDLE_RADIUS]


def handle_of(arm: Arm, joint: JointInfo) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The handle of a door or drawer: (world centre, world axis, radius) of the thin rod on its link,
    the one furthest from a hinge's axis; None if it has none."""
    m, d = arm.model, arm.data
    rods = handle_rods(m, m.jnt_bodyid[joint.joint_id])
    if not rods:
        return None
    anchor, axis = d.xanchor[joint.joint_id], d.xaxis[joint.joint_id]

    def lever(g: int) -> float:
        r = d.geom_xpos[g] - anchor
        return float(np.linalg.norm(r - axis * (r @ axis)))

    g = max(rods, key=lever) if joint.kind == "hinge" else rods[0]
    return d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3)[:, 2].copy(), float(m.geom_size[g, 0])


def front_of(arm: Arm, joint: JointInfo) -> np.ndarray:
    """The outward normal of a door's or drawer's front (its link's +y, as every fixture faces)."""
    return arm.data.xmat[arm.model.jnt_bodyid[joint.joint_id]].reshape(3, 3)[:, 1].copy()


def moved(arm: Arm, joint: JointInfo, p: mink.SE3, delta: float) -> mink.SE3:
    """Where a pose fixed to a joint's link goes when the joint moves by ``delta`` from now."""
    anchor, axis = arm.data.xanchor[joint.joint_id], arm.data.xaxis[joint.joint_id]
    if joint.kind == "slide":
        return shifted(p, axis * delta)
    rot = mink.SO3.exp(axis * delta)
    return mink.SE3.from_rotation_and_translation(rot.multiply(p.rotation()),
                                                  anchor + rot.apply(p.translation() - anchor))


def face_distance(arm: Arm, point: np.ndarray, normal: np.ndarray, side: np.ndarray, radius: float) -> float:
    """How far behind ``point`` (along −``normal``) the surface it stands off lies, measured beside it."""
    geomid = np.zeros(1, dtype=np.int32)
    start = point + normal * 0.05 + side * (radius + 0.006)
    dist = mujoco.mj_ray(arm.model, arm.data, start, -normal, None, 1, arm.ids.base_body, geomid)
    return float(dist - 0.05) if dist >= 0 else 0.05


# --- where the base stands -----------------------------------------------------------------------------
def footprint_clearance(xy: np.ndarray, boxes: tuple[np.ndarray, np.ndarray],
                        keep_out: list[tuple[np.ndarray, np.ndarray]] = ()) -> np.ndarray:
    """For floor points ``xy`` (N, 2): the distance from each to the nearest box that reaches into the
    robot's height, or to the nearest floor-plan segment of ``keep_out`` (a door's sweep)."""
    lo, hi = boxes
    tall = (hi[:, 2] > 0.03) & (lo[:, 2] < EYE_HEIGHT)
    lo, hi = lo[tall], hi[tall]
    xy = np.atleast_2d(xy)
    dx = np.maximum(0.0, np.maximum(lo[None, :, 0] - xy[:, None, 0], xy[:, None, 0] - hi[None, :, 0]))
    dy = np.maximum(0.0, np.maximum(lo[None, :, 1] - xy[:, None, 1], xy[:, None, 1] - hi[None, :, 1]))
    clear = np.hypot(dx, dy).min(1, initial=np.inf)
    for a, b in keep_out:
        ab = b - a
        t = np.clip((xy - a) @ ab / max(1e-9, float(ab @ ab)), 0.0, 1.0)
        clear = np.minimum(clear, np.linalg.norm(xy - (a + t[:, None] * ab), axis=1) - 0.03)
    return clear


def stances(arm: Arm, home: np.ndarray, point: np.ndarray, desired: float, skip: set[int],
            keep_out: list = (), most: int = 12, apart: float = 0.1) -> list[np.ndarray]:
    """Base poses (the stance's yaw) from which to work at ``point``, best first: those that leave it
    nearest ``desired`` away, with the least drive from ``home``, on a 5 cm grid within
    :data:`MAX_SHIFT` of it, at least ``apart`` from each other (so that the IK tries different
    places, not one place twelve times), each reached from home along a straight line on which the
    footprint keeps :data:`BASE_CLEARANCE` from everything (and from the segments ``keep_out``)."""
    step = 0.05
    n = int(MAX_SHIFT / step)
    offsets = np.stack(np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij"), -1).reshape(-1, 2) * step
    offsets = offsets[np.linalg.norm(offsets, axis=1) <= MAX_SHIFT + 1e-9]
    boxes = obstacles(arm, skip)
    need = BASE_RADIUS + BASE_CLEARANCE
    spots = home[:2] + offsets
    ok = footprint_clearance(spots, boxes, keep_out) >= need
    ok[np.argmin(np.linalg.norm(offsets, axis=1))] = True  # home itself stays a choice
    dist = np.linalg.norm(spots - np.asarray(point[:2]), axis=1)
    score = np.abs(dist - desired) + 0.3 * np.linalg.norm(offsets, axis=1)
    chosen: list[np.ndarray] = []
    for i in np.argsort(np.where(ok, score, np.inf), kind="stable"):
        if not ok[i] or len(chosen) == most:
            break
        if any(np.linalg.norm(spots[i] - c[:2]) < apart - 1e-9 for c in chosen):
            continue
        length = float(np.linalg.norm(offsets[i]))
        path = home[:2] + np.linspace(0.0, 1.0, max(2, int(length / 0.03) + 1))[1:, None] * offsets[i]
        if length < 1e-9 or (footprint_clearance(path, boxes, keep_out) >= need).all():
            chosen.append(np.array([spots[i][0], spots[i][1], home[2]]))
    return chosen


def choose_stance(arm: Arm, home: np.ndarray, poses: list[mink.SE3], point: np.ndarray, desired: float,
                  skip: set[int], keep_out: list = (), drive: bool = True,
                  seeds: tuple[np.ndarray, ...] = (READY,), held: str | None = None,
                  fingers: float | None = None) -> tuple[np.ndarray, list[np.ndarray], bool] | None:
    """The first of :func:`stances` (for working at ``point``; only ``home`` without ``drive``) from which
    the IK reaches every pose of ``poses`` (in order, the first from each of ``seeds`` in turn, each
    other from the last) with the arm (and ``held``, the fingers at ``fingers`` each) clear of the
    scene at every one of them, the instances ``skip`` aside: (base pose, joint solutions, True);
    where the arm touches something at every reachable stance, the first reachable one (with
    False); None if none is reachable."""
    fallback = None
    for base in stances(arm, home, point, desired, skip, keep_out) if drive else [home]:
        checker = None
        for seed in seeds:
            q, sols = seed, []
            for target in poses:
                q, ok = arm.solve(target, q0=q, base=base)
                if not ok:
                    break
                sols.append(q)
            else:
                fallback = fallback or (base, sols, False)
                checker = checker or arm.checker(base, held, skip, fingers)
                if all(checker.free(q, 0.0) for q in sols):
                    return base, sols, True
    return fallback
