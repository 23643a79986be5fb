"""The expert: ALFRED's high-level subgoals for a task, expanded into low-level actions and run.

:func:`plan_subgoals` chooses instances in the scene and writes the task as ALFRED's subgoals
(``GotoLocation``, ``PickupObject``, ``PutObject``, ``OpenObject``, ``CloseObject``,
``ToggleObject``, ``SliceObject``; heating, cooling and cleaning as ALFRED's macro-sequences).
:func:`solve` expands each into low-level actions in a simulator — shortest paths on the grid to
a pose in front of the target with the camera pitched at it, interactions by object id — and
records them, so that a demonstration is its list of (action, object id) steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.errors import MocaSimError
from moca_sim.expert.navigation import approach_pose, shortest_actions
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


@dataclass
class Demonstration:
    """What the expert did: its subgoals, the low-level (action, object id, subgoal index) steps, the result."""

    subgoals: list[Subgoal]
    steps: list[tuple[str, str | None, int]]
    progress: GoalProgress


def _reachable_instances(sim: Simulator, object_type: str) -> list[str]:
    return [i.object_id for i in sim.spec.instances if i.object_type == object_type]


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


def pitch_towards(sim: Simulator, pose: AgentPose, object_id: str) -> AgentPose:
    """The pose turned up or down (in ALFRED's 15° steps) to look at an instance's centre."""
    from moca_sim.sim.metadata import instance_boxes

    lo, hi = instance_boxes(sim)
    k = sim.built.instance_index(object_id)
    centre = (lo[k] + hi[k]) / 2
    eye = pose.eye(sim.config.eye_height)
    down = math.degrees(math.atan2(eye[2] - centre[2], float(np.linalg.norm(centre[:2] - eye[:2]))))
    horizon = int(np.clip(round(down / HORIZON_STEP) * HORIZON_STEP, HORIZON_MIN, HORIZON_MAX))
    return AgentPose(pose.cell, pose.rotation, horizon)


def _goto(sim: Simulator, object_id: str) -> list[str]:
    """Low-level actions from the current pose to a pose facing ``object_id``, camera pitched at it."""
    inst = sim.spec.instance(object_id)
    front = sim.spec.instance(inst.parent).yaw if inst.parent and get_class(inst.object_type).kind == "object" else inst.yaw
    goal = approach_pose(sim.grid, inst.pos[:2], front, 0.75 if get_class(inst.object_type).kind == "object" else 1.0)
    path = shortest_actions(sim.grid, sim.pose, goal)
    if path is None:
        raise PlanningError(f"no path to {object_id}")
    goal = pitch_towards(sim, goal, object_id)
    dh = (goal.horizon - sim.pose.horizon) // HORIZON_STEP
    return path + (["LookDown"] * dh if dh > 0 else ["LookUp"] * -dh)


def solve(sim: Simulator, task: Task) -> Demonstration:
    """Plan ``task`` and carry it out in ``sim`` (already reset), recording every low-level step."""
    subgoals = plan_subgoals(sim, task)
    steps: list[tuple[str, str | None, int]] = []
    for k, sub in enumerate(subgoals):
        if sub.action == "GotoLocation":
            for action in _goto(sim, sub.object_id):
                ev = sim.step(action)
                if not ev.last_action_success:
                    raise PlanningError(f"subgoal {k} {sub}: {action} failed: {ev.error_message}")
                steps.append((action, None, k))
            continue
        target = sub.object_id
        ev = sim.step(sub.action, object_id=target)
        if not ev.last_action_success:
            raise PlanningError(f"subgoal {k} {sub}: {ev.error_message}")
        steps.append((sub.action, target, k))
    return Demonstration(subgoals, steps, goal_conditions(task, sim.metadata()))
