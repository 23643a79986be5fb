"""The expert: ALFRED's high-level subgoals for a task, expanded into low-level actions and run.

:func:`plan_subgoals` chooses instances in the scene and writes the task as ALFRED's subgoals
(``GotoLocation``, ``PickupObject``, ``PutObject``, ``OpenObject``, ``CloseObject``,
``ToggleObject``, ``SliceObject``; heating, cooling and cleaning as ALFRED's macro-sequences).
:func:`solve` expands each into low-level actions in a simulator — shortest paths on the grid to
a pose in front of the target with the camera pitched at it, interactions by mask — and
records them, interactions by the target's ground-truth mask, so that a demonstration replays
from its actions and masks alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.data.rle import decode_mask, encode_mask
from moca_sim.errors import MocaSimError
from moca_sim.expert.navigation import facing, shortest_actions
from moca_sim.sim.agent import HORIZON_MAX, HORIZON_MIN, HORIZON_STEP, AgentPose
from moca_sim.sim.simulator import Simulator
from moca_sim.tasks.goals import GoalProgress, goal_conditions
from moca_sim.tasks.types import Task

KNIVES = ("Knife", "ButterKnife")


class PlanningError(MocaSimError, RuntimeError):
    """The expert found no way to do a task in this scene."""


@dataclass(frozen=True)
class Subgoal:
    """One of ALFRED's high-level steps: an action and the instance it is about."""

    action: str
    object_id: str


@dataclass(frozen=True)
class Step:
    """One low-level step of a demonstration: the action, its subgoal, and for an interaction the
    target and its ground-truth mask (the target's instance mask in the frame it was taken in, as
    ALFRED's run-length runs)."""

    action: str
    high_idx: int
    object_id: str | None = None
    mask_runs: list | None = None


@dataclass
class Demonstration:
    """What the expert did: where it started, its subgoals, its low-level steps, and the result."""

    start: AgentPose
    subgoals: list[Subgoal]
    steps: list[Step]
    progress: GoalProgress


def _reachable_instances(sim: Simulator, object_type: str) -> list[str]:
    """Instances of a class, those lying in the open first (nothing to open first), nearest first."""
    found = [i for i in sim.spec.instances if i.object_type == object_type]

    def shut_in(inst) -> bool:
        return bool(inst.parent) and get_class(sim.built.type_of(inst.parent)).openable

    here = np.asarray(sim.pose.position)
    found.sort(key=lambda i: (shut_in(i), float(np.linalg.norm(np.asarray(i.pos[:2]) - here)), i.object_id))
    return [i.object_id for i in found]


def _fetch(sim: Simulator, oid: str) -> list[Subgoal]:
    """Go to an object and pick it up, opening (and closing) what it is shut in."""
    parent = sim.spec.instance(oid).parent
    if parent and get_class(sim.built.type_of(parent)).openable and not sim.states[parent].isOpen:
        return [Subgoal("GotoLocation", parent), Subgoal("OpenObject", parent), Subgoal("PickupObject", oid),
                Subgoal("CloseObject", parent)]
    return [Subgoal("GotoLocation", oid), Subgoal("PickupObject", oid)]


def _place(sim: Simulator, receptacle: str) -> list[Subgoal]:
    """Go to a receptacle and put the held object in or on it (opening and closing it if it opens)."""
    if get_class(sim.built.type_of(receptacle)).openable:
        return [Subgoal("GotoLocation", receptacle), Subgoal("OpenObject", receptacle), Subgoal("PutObject", receptacle),
                Subgoal("CloseObject", receptacle)]
    return [Subgoal("GotoLocation", receptacle), Subgoal("PutObject", receptacle)]


def _one(sim: Simulator, object_type: str) -> str:
    found = _reachable_instances(sim, object_type)
    if not found:
        raise PlanningError(f"{sim.spec.scene_id} has no {object_type}")
    return found[0]


def plan_subgoals(sim: Simulator, task: Task) -> list[Subgoal]:
    """ALFRED's high-level plan for ``task`` in the simulator's current scene (before slicing)."""
    t = task.task_type
    objects = _reachable_instances(sim, task.object_target)
    if not objects:
        raise PlanningError(f"{sim.spec.scene_id} has no {task.object_target}")
    obj = objects[0]
    plan: list[Subgoal] = []
    if task.object_sliced:
        knife = next((k for name in KNIVES for k in _reachable_instances(sim, name)), None)
        if knife is None:
            raise PlanningError(f"{sim.spec.scene_id} has no knife to slice with")
        plan += _fetch(sim, knife) + [Subgoal("GotoLocation", obj), Subgoal("SliceObject", obj)]
        host = sim.spec.instance(obj).parent
        plan += [Subgoal("PutObject", host)]  # put the knife down where the object lay
        obj = f"{obj}|{get_class(task.object_target).sliced_form}_1"  # the first slice
        plan += [Subgoal("PickupObject", obj)]
    else:
        plan += _fetch(sim, obj)
    if t == "look_at_obj_in_light":
        lamp = _one(sim, task.toggle_target)
        return plan + [Subgoal("GotoLocation", lamp), Subgoal("ToggleObjectOn", lamp)]
    parent = _one(sim, task.parent_target) if t != "pick_and_place_with_movable_recep" else None
    if t == "pick_clean_then_place_in_recep":
        basin, faucet = _one(sim, "SinkBasin"), _one(sim, "Faucet")
        plan += [Subgoal("GotoLocation", basin), Subgoal("PutObject", basin), Subgoal("ToggleObjectOn", faucet),
                 Subgoal("ToggleObjectOff", faucet), Subgoal("PickupObject", obj)]
    elif t == "pick_heat_then_place_in_recep":
        mw = _one(sim, "Microwave")
        plan += [Subgoal("GotoLocation", mw), Subgoal("OpenObject", mw), Subgoal("PutObject", mw), Subgoal("CloseObject", mw),
                 Subgoal("ToggleObjectOn", mw), Subgoal("ToggleObjectOff", mw), Subgoal("OpenObject", mw),
                 Subgoal("PickupObject", obj), Subgoal("CloseObject", mw)]
    elif t == "pick_cool_then_place_in_recep":
        fridge = _one(sim, "Fridge")
        plan += [Subgoal("GotoLocation", fridge), Subgoal("OpenObject", fridge), Subgoal("PutObject", fridge),
                 Subgoal("CloseObject", fridge), Subgoal("OpenObject", fridge), Subgoal("PickupObject", obj),
                 Subgoal("CloseObject", fridge)]
    elif t == "pick_and_place_with_movable_recep":
        mrecep = _one(sim, task.mrecep_target)
        parent = _one(sim, task.parent_target)
        return plan + _place(sim, mrecep) + [Subgoal("PickupObject", mrecep)] + _place(sim, parent)
    plan += _place(sim, parent)
    if t == "pick_two_obj_and_place":
        if len(objects) < 2:
            raise PlanningError(f"{sim.spec.scene_id} has only one {task.object_target}")
        plan += _fetch(sim, objects[1]) + _place(sim, parent)
    return plan


def interaction_pose(sim: Simulator, object_id: str, candidates: int = 10) -> AgentPose:
    """The grid pose within reach of an instance from which it shows the most pixels.

    The nearest ``candidates`` cells within reach are tried, each facing the instance, at every
    horizon (probed with the renderer, then the agent is put back where it stood).
    """
    from moca_sim.sim.metadata import instance_boxes

    here = sim.pose
    lo, hi = instance_boxes(sim)
    k = sim.built.instance_index(object_id)
    pts = sim.grid.points
    dx = np.maximum(0.0, np.maximum(lo[k, 0] - pts[:, 0], pts[:, 0] - hi[k, 0]))
    dy = np.maximum(0.0, np.maximum(lo[k, 1] - pts[:, 1], pts[:, 1] - hi[k, 1]))
    reach = np.hypot(dx, dy)
    order = [int(i) for i in np.argsort(reach + 1e-6 * np.arange(len(reach)), kind="stable")
             if reach[i] <= 0.8 * sim.config.visibility_distance][:candidates]
    if not order:
        raise PlanningError(f"no grid cell within reach of {object_id}")
    centre = (lo[k] + hi[k]) / 2
    best = None
    for i in order:
        cell = sim.grid.cells[i]
        rotation = facing(cell, sim.grid.step, centre[:2])
        for horizon in range(HORIZON_MIN, HORIZON_MAX + 1, HORIZON_STEP):
            sim.teleport(AgentPose(cell, rotation, horizon))
            pixels = int((sim.instance_segmentation() == k).sum())
            score = (pixels, -reach[i], -abs(horizon - 30))
            if best is None or score > best[0]:
                best = (score, AgentPose(cell, rotation, horizon))
    sim.teleport(here)
    if best[0][0] < sim.config.min_visible_pixels:
        raise PlanningError(f"{object_id} cannot be seen from any grid cell within reach")
    return best[1]


def _goto(sim: Simulator, object_id: str) -> list[str]:
    """Low-level actions from the current pose to the best interaction pose for ``object_id``."""
    goal = interaction_pose(sim, object_id)
    path = shortest_actions(sim.grid, sim.pose, goal)
    if path is None:
        raise PlanningError(f"no path to {object_id}")
    dh = (goal.horizon - sim.pose.horizon) // HORIZON_STEP
    return path + (["LookDown"] * dh if dh > 0 else ["LookUp"] * -dh)


def _best_horizon(sim: Simulator, object_id: str) -> int:
    """The camera horizon, from where the agent stands, that shows the most of an instance (probed, then restored)."""
    idx = sim.built.instance_index(object_id)
    here = sim.pose
    scores = []
    for horizon in range(HORIZON_MIN, HORIZON_MAX + 1, HORIZON_STEP):
        sim.teleport(AgentPose(here.cell, here.rotation, horizon))
        scores.append((int((sim.instance_segmentation() == idx).sum()), -abs(horizon - here.horizon), horizon))
    sim.teleport(here)
    return max(scores)[2]


def _interact(sim: Simulator, sub: Subgoal, k: int, steps: list[Step]) -> None:
    """Tilt to see the target if need be, then act on it by its ground-truth mask, recording both."""
    idx = sim.built.instance_index(sub.object_id)
    if (sim.instance_segmentation() == idx).sum() < 4 * sim.config.min_visible_pixels:
        target = _best_horizon(sim, sub.object_id)
        while sim.pose.horizon != target:
            action = "LookDown" if target > sim.pose.horizon else "LookUp"
            sim.step(action)
            steps.append(Step(action, k))
    mask = sim.instance_segmentation() == idx
    if not mask.any():
        raise PlanningError(f"subgoal {k} {sub}: the target cannot be seen from {sim.pose}")
    ev = sim.step(sub.action, mask=mask)
    if not ev.last_action_success or ev.target != sub.object_id:
        raise PlanningError(f"subgoal {k} {sub}: {ev.error_message or f'the mask selected {ev.target}'}")
    steps.append(Step(sub.action, k, sub.object_id, encode_mask(mask)))


def solve(sim: Simulator, task: Task) -> Demonstration:
    """Plan ``task`` and carry it out in ``sim`` (already reset), recording every low-level step.

    Interactions go through ALFRED's mask rule with the target's own instance mask, so the
    recorded actions and masks alone replay the demonstration (:func:`replay`).
    """
    start = sim.pose
    subgoals = plan_subgoals(sim, task)
    steps: list[Step] = []
    for k, sub in enumerate(subgoals):
        if sub.action != "GotoLocation":
            _interact(sim, sub, k, steps)
            continue
        for action in _goto(sim, sub.object_id):
            ev = sim.step(action)
            if not ev.last_action_success:
                raise PlanningError(f"subgoal {k} {sub}: {action} failed: {ev.error_message}")
            steps.append(Step(action, k))
    return Demonstration(start, subgoals, steps, goal_conditions(task, sim.metadata()))


def replay(spec, demo: Demonstration, task: Task, config=None) -> GoalProgress:
    """Run a demonstration's recorded actions and masks alone in a fresh simulator; the goal progress reached."""
    from moca_sim.sim.simulator import SimConfig

    with Simulator(config or SimConfig()) as sim:
        sim.reset(spec, pose=demo.start)
        shape = (sim.config.height, sim.config.width)
        for k, step in enumerate(demo.steps):
            mask = None if step.mask_runs is None else decode_mask(step.mask_runs, shape)
            ev = sim.step(step.action, mask=mask)
            if not ev.last_action_success:
                raise PlanningError(f"replay step {k} {step.action} failed: {ev.error_message}")
        return goal_conditions(task, sim.metadata())
