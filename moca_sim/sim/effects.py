"""What interactions do to the world: pick up, put, open, close, toggle, slice, and the state rules.

Effects are physical: a picked-up object stops colliding and rides in front of the camera; a put
object is set on a free spot of the receptacle's surface and the physics settles it; opening and
closing drive the joint's servo through its range while the physics runs, so that what lies in a
drawer moves with it. State rules (ALFRED's): a closed microwave switched on heats and cooks what
is in it; a burner whose knob is on heats the pan or pot on it and what is in that; closing a
fridge cools what is in it; a faucet switched on cleans what lies in its basin.
"""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from moca_sim.catalog import get_class
from moca_sim.scene.free_space import free_spots
from moca_sim.scene.settle import settle
from moca_sim.sim.metadata import geom_boxes, inside, receptacle_chain, surface_frame
from moca_sim.sim.slicing import sliced_spec

if TYPE_CHECKING:
    from moca_sim.sim.simulator import Simulator

HAND_AHEAD, HAND_DROP = 0.45, 0.3  # where a held object rides: ahead of and below the eye
#: Simulated seconds to drive a joint through its range: slow enough for drawers that what is in
#: them rides along (peak acceleration 4·range/T², under 8 m/s² for a 0.4 m drawer, below
#: friction's grip), faster for doors, which carry nothing.
OPEN_TIME = {"slide": 0.45, "hinge": 0.3}
#: At most this long (s) after the ramp for the joints to come to rest at their target.
JOINT_WAIT = 0.5
PUT_SETTLE = 0.6  # at most this long for a put object to come to rest
PUT_TRIES, PUT_APART = 4, 0.05  # spots a put tries before it fails, and how far apart (m)
KNIVES = ("Knife", "ButterKnife")


def apply(sim: Simulator, action: str, object_id: str) -> tuple[bool, str]:
    """Carry out ``action`` on ``object_id`` (already selected); return (success, error message)."""
    return _HANDLERS[action](sim, object_id)


# --- holding ---------------------------------------------------------------------------------
def carry(sim: Simulator, object_id: str) -> None:
    """Set a held object in front of the camera, facing where the agent faces, with what rides in it."""
    fx, fy = sim.pose.forward
    x, y = sim.pose.position
    inst = sim.spec.instance(object_id)
    z = sim.config.eye_height - HAND_DROP - inst.size[2] / 2
    yaw = np.radians(90.0 - sim.pose.rotation)
    _set_free_pose(sim, object_id, np.array([x + fx * HAND_AHEAD, y + fy * HAND_AHEAD, z]),
                   np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]))
    _move_riders(sim, object_id)


def _set_free_pose(sim: Simulator, object_id: str, pos: np.ndarray, quat: np.ndarray) -> None:
    adr = sim.built.free_qpos[object_id]
    sim.data.qpos[adr:adr + 3] = pos
    sim.data.qpos[adr + 3:adr + 7] = quat
    dof = sim.built.model.jnt_dofadr[sim.built.model.body_jntadr[sim.built.root_body[object_id]]]
    sim.data.qvel[dof:dof + 6] = 0.0


def _free_pose(sim: Simulator, object_id: str) -> tuple[np.ndarray, np.ndarray]:
    adr = sim.built.free_qpos[object_id]
    return sim.data.qpos[adr:adr + 3].copy(), sim.data.qpos[adr + 3:adr + 7].copy()


def _relative(
    base: tuple[np.ndarray, np.ndarray], other: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """``other``'s pose in ``base``'s frame."""
    inv = np.empty(4)
    mujoco.mju_negQuat(inv, base[1])
    pos, quat = np.empty(3), np.empty(4)
    mujoco.mju_rotVecQuat(pos, other[0] - base[0], inv)
    mujoco.mju_mulQuat(quat, inv, other[1])
    return pos, quat


def _move_riders(sim: Simulator, object_id: str) -> None:
    """Put what rides in a held receptacle (an apple on a plate) where it sits relative to it."""
    base_pos, base_quat = _free_pose(sim, object_id)
    for rider, (rel_pos, rel_quat) in sim.riders.items():
        pos, quat = np.empty(3), np.empty(4)
        mujoco.mju_rotVecQuat(pos, rel_pos, base_quat)
        mujoco.mju_mulQuat(quat, base_quat, rel_quat)
        _set_free_pose(sim, rider, base_pos + pos, quat)


def _set_held_physics(sim: Simulator, object_id: str, held: bool) -> None:
    """A held object neither collides nor falls; a released one does both again."""
    model, built = sim.built.model, sim.built
    geoms = np.flatnonzero(built.geom_instance == built.instance_index(object_id))
    collide = sim.contact_masks(object_id)
    model.geom_contype[geoms] = 0 if held else collide[0]
    model.geom_conaffinity[geoms] = 0 if held else collide[1]
    body = built.root_body[object_id]
    model.body_gravcomp[body] = 1.0 if held else 0.0


def pickup(sim: Simulator, object_id: str) -> tuple[bool, str]:
    if sim.held is not None:
        return False, f"the hand already holds {sim.held}"
    for parent in receptacle_chain(sim, object_id):
        cls = get_class(sim.built.type_of(parent))
        if cls.openable and not sim.states[parent].isOpen:
            return False, f"{object_id} is inside {parent}, which is closed"
    hold(sim, object_id)
    return True, ""


def hold(sim: Simulator, object_id: str) -> None:
    """Take an object into the hand: it stops colliding and falling and rides in front of the camera.

    What lies in or on a picked-up receptacle (a pencil in a mug, an apple on a plate) comes
    along, as in AI2-THOR, keeping its place in it until the receptacle is put down.
    """
    base = _free_pose(sim, object_id)
    sim.grasp(object_id, {r: _relative(base, _free_pose(sim, r)) for r in inside(sim, object_id) if r != object_id})
    sim.states[object_id].isPickedUp = True
    for oid in (object_id, *sim.riders):
        _set_held_physics(sim, oid, True)
    carry(sim, object_id)
    mujoco.mj_forward(sim.built.model, sim.data)


def put(sim: Simulator, receptacle: str) -> tuple[bool, str]:
    """Put the held object on a free spot of ``receptacle`` and let the physics settle it.

    A spot where it does not stay (it rolls off a plate's rim, topples out of a pot) is undone and
    the next free spot at least ``PUT_APART`` away is tried, up to ``PUT_TRIES``; where none holds
    it, the object is back in the hand and the action fails.
    """
    if sim.held is None:
        return False, "PutObject needs an object in the hand"
    held = sim.held
    held_type = sim.built.type_of(held)
    rec_cls = get_class(sim.built.type_of(receptacle))
    if held_type not in rec_cls.accepts:
        return False, f"a {rec_cls.name} does not accept a {held_type}"
    if rec_cls.openable and not sim.states[receptacle].isOpen:
        return False, f"{receptacle} is closed"
    before, riders, tried = _snapshot(sim), dict(sim.riders), []
    for pos, quat in put_spots(sim, receptacle, held):
        if len(tried) == PUT_TRIES:
            break
        if any(np.linalg.norm(pos - t) < PUT_APART for t in tried):
            continue
        tried.append(pos)
        _set_free_pose(sim, held, pos, quat)
        _move_riders(sim, held)
        for oid in (held, *riders):
            _set_held_physics(sim, oid, False)
        sim.release()
        sim.states[held].isPickedUp = False
        _run(sim, PUT_SETTLE)
        sim.state_changed()
        if receptacle in receptacle_chain(sim, held):
            _after_put(sim, held, receptacle)
            return True, ""
        _restore(sim, before)  # it rolled or slid off: back into the hand as it was
        sim.grasp(held, riders)
        sim.states[held].isPickedUp = True
        for oid in (held, *riders):
            _set_held_physics(sim, oid, True)
    if not tried:
        return False, f"no free space for the {held_type} on or in {receptacle}"
    return False, f"the {held_type} does not stay on or in {receptacle}"


def _snapshot(sim: Simulator) -> tuple:
    d = sim.data
    return d.time, d.qpos.copy(), d.qvel.copy(), d.act.copy(), d.ctrl.copy(), d.qacc_warmstart.copy()


def _restore(sim: Simulator, snapshot: tuple) -> None:
    d = sim.data
    d.time = snapshot[0]
    for field, saved in zip((d.qpos, d.qvel, d.act, d.ctrl, d.qacc_warmstart), snapshot[1:]):
        field[:] = saved
    mujoco.mj_forward(sim.built.model, d)


def put_spots(sim: Simulator, receptacle: str, held: str):
    """Positions (bottom centre) and orientations for ``held`` (in the hand, or not yet) on the
    surfaces of ``receptacle``, best first (:func:`moca_sim.scene.free_space.free_spots` among the
    solid geoms as they are now).

    Surfaces are tried nearest the camera first (the shelf the agent looks at, not the one at its
    feet). A spot is free when the object's box there overlaps no solid geom but the receptacle's
    own (and what carries it): no other object, no appliance standing there, no wall. Only where
    no spot of any surface is free, spots on top of what already lies within walls (a bin with a
    sponge in it, a full drawer) are offered; on an open surface (a burner with a pan on it)
    nothing is stacked.
    """
    size = sim.spec.instance(held).size
    built, model = sim.built, sim.built.model
    bearers = {receptacle, *receptacle_chain(sim, receptacle)} if receptacle in built.free_qpos else {receptacle}
    skip = np.array([built.instance_index(o) for o in bearers | {held}])
    solid = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    obstacles = np.flatnonzero(solid & ~np.isin(built.geom_instance, skip))  # walls, fixtures, appliances, objects
    lo, hi = geom_boxes(sim, obstacles)
    contents = {built.instance_index(o) for o in inside(sim, receptacle)}
    stackable = np.isin(built.geom_instance[obstacles], list(contents))
    eye = sim.pose.eye(sim.config.eye_height)
    frames = [(info, *surface_frame(sim, info)) for info in sim.built.surfaces if info.object_id == receptacle]
    frames.sort(key=lambda f: float(np.linalg.norm(f[1] - eye)))
    for stack in (False, True):
        for info, center, xmat in frames:
            if stack and not (info.surface.walled or info.surface.enclosed):
                continue
            yaw = float(np.arctan2(xmat[1, 0], xmat[0, 0]))
            for pos, turn in free_spots(info.surface, center, yaw, size, lo, hi, stackable if stack else None):
                yield pos + [0.0, 0.0, 0.003], np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)])


def _after_put(sim: Simulator, obj: str, receptacle: str) -> None:
    """Rules that fire when something arrives: on a lit burner it heats, in running water it is cleaned."""
    name = sim.built.type_of(receptacle)
    if name == "StoveBurner" and _burner_on(sim, receptacle):
        for o in [obj, *inside(sim, obj)]:
            sim.states.heat(o)
    if name in ("SinkBasin", "BathtubBasin") and _faucet_on(sim, receptacle):
        for o in [obj, *inside(sim, obj)]:
            sim.states.clean(o)


# --- opening ---------------------------------------------------------------------------------
def _drive(sim: Simulator, object_id: str, opening: bool) -> tuple[bool, str]:
    joints = [j for j in sim.built.joints if j.object_id == object_id]
    if not joints:
        return False, f"{object_id} has nothing to open"
    st = sim.states[object_id]
    if st.isOpen == opening:
        return False, f"{object_id} is already {'open' if opening else 'closed'}"
    if opening and sim.built.type_of(object_id) == "Microwave" and st.isToggled:
        return False, "the microwave is running; switch it off first"
    goal = [j.range[1] if opening else j.range[0] for j in joints]
    start = [sim.data.ctrl[j.actuator_id] for j in joints]
    _ramp(sim, joints, start, goal)
    reached = all(abs(sim.data.qpos[j.qpos_adr] - g) < 0.1 * (j.range[1] - j.range[0]) for j, g in zip(joints, goal))
    if not reached:  # blocked: go back to where it was
        _ramp(sim, joints, [sim.data.qpos[j.qpos_adr] for j in joints], start)
        return False, f"{object_id} is blocked and cannot {'open' if opening else 'close'}"
    st.isOpen = opening
    sim.state_changed()
    if not opening and sim.built.type_of(object_id) == "Fridge":
        for o in inside(sim, object_id):
            sim.states.cool(o)
    return True, ""


# --- toggling --------------------------------------------------------------------------------
def _toggle(sim: Simulator, object_id: str, on: bool) -> tuple[bool, str]:
    st = sim.states[object_id]
    if st.isToggled == on:
        return False, f"{object_id} is already {'on' if on else 'off'}"
    name = sim.built.type_of(object_id)
    if name == "Microwave" and on and st.isOpen:
        return False, "close the microwave before switching it on"
    st.isToggled = on
    sim.states.refresh_look(object_id)  # a lamp's bulb, a screen, a burner follow the switch
    if on and name == "Microwave":
        for o in inside(sim, object_id):
            sim.states.heat(o)
    if name == "StoveKnob":
        burner = _burner_of(sim, object_id)
        if burner is not None:
            sim.states[burner].isToggled = on  # the knob works its burner, which glows while on
            sim.states.refresh_look(burner)
            if on:
                for o in inside(sim, burner):
                    sim.states.heat(o)
    if on and name == "Faucet":
        for basin in _basins_of(sim, object_id):
            for o in inside(sim, basin):
                sim.states.clean(o)
    return True, ""


def _siblings(sim: Simulator, object_id: str, object_type: str) -> list[str]:
    """Parts of the same fixture as ``object_id`` of class ``object_type``, in mount order."""
    parent = sim.spec.instance(object_id).parent
    return [i.object_id for i in sim.spec.fixtures if i.parent == parent and i.object_type == object_type]


def _burner_of(sim: Simulator, knob: str) -> str | None:
    """The burner a stove knob controls: the k-th knob of a stove works its k-th burner."""
    knobs, burners = _siblings(sim, knob, "StoveKnob"), _siblings(sim, knob, "StoveBurner")
    k = knobs.index(knob)
    return burners[k] if k < len(burners) else None


def _burner_on(sim: Simulator, burner: str) -> bool:
    knobs, burners = _siblings(sim, burner, "StoveKnob"), _siblings(sim, burner, "StoveBurner")
    k = burners.index(burner)
    return k < len(knobs) and sim.states[knobs[k]].isToggled


def _basins_of(sim: Simulator, faucet: str) -> list[str]:
    return _siblings(sim, faucet, "SinkBasin") + _siblings(sim, faucet, "BathtubBasin")


def _faucet_on(sim: Simulator, basin: str) -> bool:
    return any(sim.states[f].isToggled for f in _siblings(sim, basin, "Faucet"))


# --- slicing ---------------------------------------------------------------------------------
def slice_object(sim: Simulator, object_id: str) -> tuple[bool, str]:
    held = sim.held
    if held is None or sim.built.type_of(held) not in KNIVES:
        return False, "SliceObject needs a knife in the hand"
    if sim.states[object_id].isSliced:
        return False, f"{object_id} is already sliced"
    if object_id == held:
        return False, "put the object down before slicing it"
    return finish_slice(sim, object_id)


def finish_slice(sim, object_id: str) -> tuple[bool, str]:
    """Replace ``object_id`` by its slices where it lies (they inherit its cooked state and temperature)
    and let them settle; the step's outcome. The one place a slice happens, in abstract and arm mode."""
    adr = sim.built.free_qpos[object_id]
    pos, quat = sim.data.qpos[adr:adr + 3].copy(), sim.data.qpos[adr + 3:adr + 7]
    yaw = np.degrees(2 * np.arctan2(quat[3], quat[0]))
    before = sim.states[object_id]
    spec, pieces = sliced_spec(sim.spec, object_id, pos, float(yaw))
    sim.replace_spec(spec)
    for piece in pieces:
        st = sim.states[piece]
        st.isSliced, st.isCooked, st.temperature = True, before.isCooked, before.temperature
        sim.states.refresh_look(piece)
    _run(sim, PUT_SETTLE)
    return True, ""


def _ramp(sim: Simulator, joints, start: list[float], goal: list[float]) -> None:
    """Move the joints' servo targets smoothly from ``start`` to ``goal`` over ``OPEN_TIME`` while
    the physics runs (gently enough that what lies in a drawer rides along), then let it settle."""
    model, data = sim.built.model, sim.data
    duration = max(OPEN_TIME[j.kind] for j in joints)
    chunks = int(round(duration / model.opt.timestep / 25))
    for c in range(1, chunks + 1):
        t = c / chunks
        # constant acceleration, then constant deceleration: the gentlest peak for the time
        s = 2 * t * t if t < 0.5 else 1 - 2 * (1 - t) ** 2
        for j, a, b in zip(joints, start, goal):
            data.ctrl[j.actuator_id] = a + (b - a) * s
        mujoco.mj_step(model, data, nstep=25)
        if sim.held is not None:
            carry(sim, sim.held)
    dofs = [model.jnt_dofadr[model.actuator_trnid[j.actuator_id, 0]] for j in joints]
    for _ in range(int(round(JOINT_WAIT / model.opt.timestep / 25))):  # a light link may lag its target
        if np.abs(data.qvel[dofs]).max() < 0.05:
            break
        mujoco.mj_step(model, data, nstep=25)
        if sim.held is not None:
            carry(sim, sim.held)
    _run(sim, 0.3)


def _run(sim: Simulator, seconds: float) -> None:
    """Step the physics until everything is still again (at most ``seconds``), the held object riding along."""
    settle(sim.built.model, sim.data, max_time=seconds, tol=0.01, min_time=0.05, window=0.05)
    if sim.held is not None:
        carry(sim, sim.held)
        mujoco.mj_kinematics(sim.built.model, sim.data)


_HANDLERS = {
    "PickupObject": pickup,
    "PutObject": put,
    "OpenObject": partial(_drive, opening=True),
    "CloseObject": partial(_drive, opening=False),
    "ToggleObjectOn": partial(_toggle, on=True),
    "ToggleObjectOff": partial(_toggle, on=False),
    "SliceObject": slice_object,
}

