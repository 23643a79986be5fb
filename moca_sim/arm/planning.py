"""Collision-free motion of the arm: a kinematic collision checker in a copy of the scene, and a
joint-space planner (RRT-Connect with shortcutting) for the hand's transit between its fold and
the poses the skills reach.

:class:`Checker` poses the robot (and what its hand holds, which moves with the hand) in a copy of
the scene's model in which only the arm's links and the held object collide, and only with the
scene: a check is a forward kinematics and a collision pass (about 0.05 ms in a kitchen). The
arm's links are checked with a margin (:data:`CLEARANCE` in transit, none on the last approach
to what they grasp or push). :func:`connect` returns a path of joint positions from one posture to
another that the checker finds free at every :data:`RESOLUTION`: the straight joint-space move
where it is free, else one found by RRT-Connect (seeded: the same state gives the same path).
"""

from __future__ import annotations

import copy

import mink
import mujoco
import numpy as np

from moca_sim.arm.robot import FINGERS

CLEARANCE = 0.01  # m the arm's links (and the held object) keep from the scene in transit
RESOLUTION = 0.04  # rad (m for the lift): the largest joint step between two checked configurations
RRT_STEP = 0.4  # rad: how far one RRT extension reaches
RRT_ITERATIONS = 600
SHORTCUTS = 40
_ARM_BITS, _SCENE_BITS = (2, 1), (0, 2)  # (contype, conaffinity): the arm meets the scene, nothing else meets


class Checker:
    """Collisions of the arm (and the held object) with the scene at given joint positions, the base
    standing at a given pose; the rest of the scene as it is in the live physics when prepared."""

    def __init__(self, arm):
        self.arm = arm
        self.model = copy.copy(arm.model)
        m = self.model
        m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        self.data = mujoco.MjData(m)
        base = arm.ids.base_body
        solid = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        robot = np.zeros(m.ngeom, dtype=bool)
        robot[arm.ids.geoms] = True
        # the arm's links: every colliding robot geom but the base's own (the footprint is checked apart)
        self.links = np.flatnonzero(robot & solid & (m.geom_bodyid != base))
        self.scene = np.flatnonzero(solid & ~robot)
        self._held: tuple[int, mink.SE3, np.ndarray] | None = None
        self._mine: set[int] = set()
        m.geom_margin[self.links] = CLEARANCE
        own_base = np.flatnonzero(robot & (m.geom_bodyid == base))
        m.geom_contype[own_base] = m.geom_conaffinity[own_base] = 0
        self._margin = m.geom_margin.copy()

    def prepare(self, base: np.ndarray, held: str | None = None, skip: set[int] = frozenset(),
                fingers: float | None = None) -> Checker:
        """Copy the live scene, stand the base at ``base`` (x, y, yaw) with the fingers at ``fingers``
        (m each; as they are if None), carry ``held`` in the hand as it is held now, and leave the
        instances ``skip`` out of the checks (what the hand is about to touch)."""
        arm, m, d = self.arm, self.model, self.data
        d.qpos[:] = arm.data.qpos
        for j, v in zip(("base_x", "base_y", "base_yaw"), base):
            d.qpos[arm.ids.qpos[j]] = v
        if fingers is not None:
            for f in FINGERS:
                d.qpos[arm.ids.qpos[f]] = fingers
        built = arm.built
        m.geom_contype[self.scene], m.geom_conaffinity[self.scene] = _SCENE_BITS
        m.geom_margin[:] = self._margin
        m.geom_contype[self.links], m.geom_conaffinity[self.links] = _ARM_BITS
        off = self.scene[np.isin(built.geom_instance[self.scene], list(skip))]
        m.geom_contype[off] = m.geom_conaffinity[off] = 0
        self._mine = {int(g) for g in self.links}
        self._held = None
        if held is not None:
            k = built.instance_index(held)
            geoms = self.scene[built.geom_instance[self.scene] == k]
            m.geom_contype[geoms], m.geom_conaffinity[geoms] = _ARM_BITS
            m.geom_margin[geoms] = CLEARANCE
            adr = built.free_qpos[held]
            in_hand = arm.tcp().inverse().multiply(_free_pose(arm.data, adr))
            self._held = (adr, in_hand, geoms)
            self._mine |= {int(g) for g in geoms}
        for b in np.unique(m.geom_bodyid):  # the broadphase filters bodies by their geoms' bits
            gs = np.flatnonzero(m.geom_bodyid == b)
            m.body_contype[b] = int(np.bitwise_or.reduce(m.geom_contype[gs]))
            m.body_conaffinity[b] = int(np.bitwise_or.reduce(m.geom_conaffinity[gs]))
        self._base = np.asarray(base, dtype=float).copy()
        return self

    def hits(self, q: np.ndarray, clearance: float = CLEARANCE) -> set[tuple[int, int]]:
        """The (own geom, scene geom) pairs nearer than ``clearance`` with the arm at ``q``."""
        arm, m, d = self.arm, self.model, self.data
        d.qpos[arm.arm_adr] = q
        if self._held is not None:
            adr, in_hand, _ = self._held
            tcp = arm.base_frame(self._base).multiply(arm.ik.fk(q))
            wxyz_xyz = tcp.multiply(in_hand).wxyz_xyz
            d.qpos[adr:adr + 3], d.qpos[adr + 3:adr + 7] = wxyz_xyz[4:], wxyz_xyz[:4]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        out = set()
        for c in d.contact[:d.ncon]:
            if c.dist < clearance:
                g1, g2 = int(c.geom1), int(c.geom2)
                out.add((g1, g2) if g1 in self._mine else (g2, g1))
        return out

    def free(self, q: np.ndarray, clearance: float = CLEARANCE, tolerated: set = frozenset()) -> bool:
        """Whether nothing but the pairs ``tolerated`` is nearer than ``clearance`` with the arm at ``q``."""
        return not (self.hits(q, clearance) - tolerated)

    def segment_free(self, a: np.ndarray, b: np.ndarray, clearance: float = CLEARANCE,
                     tolerated: set = frozenset()) -> bool:
        """Whether the straight joint-space move from ``a`` to ``b`` is free at every :data:`RESOLUTION`
        (``a`` itself is not checked)."""
        n = max(1, int(np.ceil(float(np.abs(b - a).max()) / RESOLUTION)))
        return all(self.free(a + (b - a) * (k / n), clearance, tolerated) for k in range(1, n + 1))

    def refs_free(self, refs: list[np.ndarray], clearance: float = CLEARANCE, tolerated: set = frozenset()) -> bool:
        """Whether every one of a line's joint references (one per tick, a few mm apart) is free."""
        return all(self.free(q, clearance, tolerated) for q in refs[::2] + refs[-1:])


def _free_pose(data: mujoco.MjData, adr: int) -> mink.SE3:
    quat = data.qpos[adr + 3:adr + 7]
    return mink.SE3(np.concatenate([quat / np.linalg.norm(quat), data.qpos[adr:adr + 3]]))


def connect(checker: Checker, start: np.ndarray, goal: np.ndarray, limits: np.ndarray,
            clearance: float = CLEARANCE) -> list[np.ndarray] | None:
    """A path of joint positions from ``start`` to ``goal`` (both included) that is free of the scene
    throughout, or None. Contacts the arm already has at ``start`` are tolerated on the way (it may
    hold something against a shelf's edge, or touch what it just let go of). ``limits``: (n, 2) joint
    ranges to sample in."""
    tolerated = checker.hits(start, clearance)
    if not checker.free(goal, clearance, tolerated):
        return None
    if checker.segment_free(start, goal, clearance, tolerated):
        return [start, goal]
    path = _rrt_connect(checker, start, goal, limits, clearance, tolerated)
    return None if path is None else _shortcut(checker, path, clearance, tolerated)


def _rrt_connect(checker, start, goal, limits, clearance, tolerated) -> list[np.ndarray] | None:
    rng = np.random.default_rng(0)
    trees = [([start], [-1]), ([goal], [-1])]
    from_start = trees[0]
    lo, hi = limits[:, 0], limits[:, 1]

    def extend(tree, target) -> int | None:
        nodes, parents = tree
        near = int(np.argmin([np.abs(n - target).max() for n in nodes]))
        q = nodes[near]
        step = target - q
        dist = float(np.abs(step).max())
        new = target if dist <= RRT_STEP else q + step * (RRT_STEP / dist)
        if not checker.segment_free(q, new, clearance, tolerated):
            return None
        nodes.append(new)
        parents.append(near)
        return len(nodes) - 1

    for _ in range(RRT_ITERATIONS):
        sample = rng.uniform(lo, hi)
        a, b = trees
        i = extend(a, sample)
        if i is not None:
            target = a[0][i]
            while True:  # connect: grow the other tree towards the new node until it gets there or is stopped
                j = extend(b, target)
                if j is None:
                    break
                if np.abs(b[0][j] - target).max() < 1e-9:
                    path_a, path_b = _trace(a, i), _trace(b, j)
                    path = path_a[::-1] + path_b[1:]
                    return path if a is from_start else path[::-1]
        trees.reverse()
    return None


def _trace(tree, i: int) -> list[np.ndarray]:
    nodes, parents = tree
    out = []
    while i != -1:
        out.append(nodes[i])
        i = parents[i]
    return out


def _shortcut(checker, path, clearance, tolerated) -> list[np.ndarray]:
    rng = np.random.default_rng(1)
    path = list(path)
    for _ in range(SHORTCUTS):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False))
        if j - i > 1 and checker.segment_free(path[i], path[j], clearance, tolerated):
            path = path[:i + 1] + path[j:]
    return path
