"""Doors on the floor plan: which instances are doors, whether each is open, where its leaf stands.

A door (class ``Door``, kind ``door``: :mod:`moca_sim.catalog.shapes.doors`) stands in a house's door
way (``Doorway.door``). Its shape, drawn from its ``shape_seed`` as the builder draws it, says at which
jamb it hinges and how far it opens; its ``state["isOpen"]`` says whether it starts open. The navigation
grid (:mod:`moca_sim.scene.navgrid`) keeps the agent clear of a leaf where it stands (square to the wall
when open, across the passage when closed), and the portals (:mod:`moca_sim.scene.portals`) see through
a door way only while its door is open (:func:`shut_doors` says which stand shut in a running model).
:func:`set_doors` makes the same house with its doors starting otherwise.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.catalog.parts import Link
from moca_sim.catalog.shapes.registry import make_shape
from moca_sim.errors import UnknownNameError
from moca_sim.scene.geometry import Rect, yaw_matrix
from moca_sim.scene.spec import Doorway, Instance, SceneSpec

#: An instance's kind that makes it a door.
DOOR_KIND = "door"
#: How far (radians) a door's leaf may stand from its closed angle and still count as shut to sight (the culling
#: of :mod:`moca_sim.sim.render`, the house map): the frame's stops overlap its edges by more than it moves.
SHUT_TOLERANCE = 0.01


def is_door(inst: Instance) -> bool:
    """Whether an instance is a door."""
    return get_class(inst.object_type).kind == DOOR_KIND


def doors(spec: SceneSpec) -> list[Instance]:
    """The doors of a scene, in the spec's order."""
    return [inst for inst in spec.fixtures if is_door(inst)]


def door_states(spec: SceneSpec, states: Mapping[str, bool] | None = None) -> dict[str, bool]:
    """Whether each door of ``spec`` is open (objectId -> open): as ``states`` says, else as it starts."""
    states = states or {}
    return {d.object_id: bool(states.get(d.object_id, d.state.get("isOpen", False))) for d in doors(spec)}


def doorway_of(spec: SceneSpec, object_id: str) -> Doorway | None:
    """The door way a door stands in (None for a door in no house's door way)."""
    return next((d for d in spec.doorways if d.door == object_id), None)


def leaf(inst: Instance) -> Link:
    """A door's hinged leaf, as its shape (the builder's) has it."""
    return make_shape(inst.object_type, tuple(inst.size), inst.shape_seed).links[0]


def leaf_corners(inst: Instance, is_open: bool, angle: float | None = None) -> np.ndarray:
    """The floor-plan corners (4, 2) of a door's leaf (its colliding board), open or closed, or at hinge angle
    ``angle`` (radians along the joint's axis, as its qpos) when given."""
    link = leaf(inst)
    board = next(p for p in link.parts if p.collide)
    (cx, cy, _), (hx, hy, _) = board.pos, board.size
    local = np.array([(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)])
    if angle is None:
        angle = math.radians(link.range[1] if is_open else link.range[0])
    turned = local @ yaw_matrix(math.degrees(angle * math.copysign(1.0, link.axis[2]))).T + np.asarray(link.anchor[:2])
    return turned @ yaw_matrix(inst.yaw).T + np.asarray(inst.pos[:2])


def leaf_rect(inst: Instance, is_open: bool) -> Rect:
    """The floor-plan box around a door's leaf, open or closed (exact for a door square to the axes, as a
    house's are)."""
    corners = leaf_corners(inst, is_open)
    (x0, y0), (x1, y1) = corners.min(axis=0), corners.max(axis=0)
    return Rect(float(x0), float(y0), float(x1), float(y1))


def swept_rect(inst: Instance, samples: int = 7) -> Rect | None:
    """The floor-plan box around every place an instance's links (doors, drawers, a door's leaf) pass through
    their ranges (None for an instance without links): each part's box (a bounding cube for what is not an
    unturned box) at ``samples`` positions of its joint, in the world (conservative; heights are ignored)."""
    shape = make_shape(inst.object_type, tuple(inst.size), inst.shape_seed)
    if not shape.links:
        return None
    points = []
    for link in shape.links:
        corners = []
        for part in link.parts:
            half = np.asarray(part.size, dtype=float)
            if part.kind != "box" or any(part.euler):
                half = np.full(3, float(np.max(part.size)))
            signs = np.array([(i, j, k) for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
            corners.append(np.asarray(part.pos, dtype=float) + signs * half)
        local = np.concatenate(corners)
        axis = np.asarray(link.axis, dtype=float) / np.linalg.norm(link.axis)
        for q in np.linspace(link.range[0], link.range[1], samples):
            if link.joint == "slide":
                moved = local + axis * q
            else:  # Rodrigues' rotation about the hinge's axis
                a = math.radians(q)
                k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                moved = local @ (np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k).T
            points.append(moved[:, :2] + np.asarray(link.anchor[:2]))
    world = np.concatenate(points) @ yaw_matrix(inst.yaw).T + np.asarray(inst.pos[:2])
    (x0, y0), (x1, y1) = world.min(axis=0), world.max(axis=0)
    return Rect(float(x0), float(y0), float(x1), float(y1))


def set_doors(spec: SceneSpec, states: bool | Mapping[str, bool] = True) -> SceneSpec:
    """``spec`` with its doors starting open or closed: all of them as ``states`` says when it is a bool, else
    those it names (objectId -> open). Another scene (its hash differs); to open doors in a running simulator
    without rebuilding it, ``Simulator.set_doors``."""
    wanted = {d.object_id: states for d in doors(spec)} if isinstance(states, bool) else dict(states)
    unknown = sorted(set(wanted) - {d.object_id for d in doors(spec)})
    if unknown:
        raise UnknownNameError("door", unknown[0], sorted(d.object_id for d in doors(spec)))
    fixtures = tuple(dataclasses.replace(f, state={**f.state, "isOpen": bool(wanted[f.object_id])})
                     if f.object_id in wanted else f for f in spec.fixtures)
    return dataclasses.replace(spec, fixtures=fixtures)


def shut_doors(built, data) -> frozenset[str]:
    """The doors of a built scene (a ``BuiltScene``) whose leaves stand shut in ``data`` (an ``MjData``): within
    :data:`SHUT_TOLERANCE` of their closed angle."""
    ids = {d.object_id for d in doors(built.spec)}
    return frozenset(j.object_id for j in built.joints
                     if j.object_id in ids and abs(float(data.qpos[j.qpos_adr]) - j.range[0]) < SHUT_TOLERANCE)
