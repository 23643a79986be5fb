"""A scripted task for the demo and the docs: put a piece of food from the counter into the fridge.

Not the expert planner (that plans ALFRED's seven task types); a fixed sequence of subgoals —
go to the food, pick it up, go to the fridge, open it, put the food in, close it — expanded into
low-level actions by :func:`moca_sim.expert.navigation.shortest_actions`.
"""

from __future__ import annotations

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.expert.navigation import approach_pose, shortest_actions
from moca_sim.scene.navgrid import build_nav_grid
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.agent import AgentPose

FOODS = ("Apple", "Tomato", "Potato", "Egg", "Lettuce", "Bread")


def fridge_task(spec: SceneSpec, seed: int = 0) -> tuple[AgentPose, list[str]]:
    """A start pose and the actions that put a food item from an open surface into the fridge."""
    fridge = next(i for i in spec.fixtures if i.object_type == "Fridge")
    loose = [o for o in spec.objects if o.object_type in FOODS and not get_class(spec.instance(o.parent).object_type).openable]
    if not loose:
        raise RuntimeError(f"{spec.scene_id}: no food lies in the open")
    food = min(loose, key=lambda o: FOODS.index(o.object_type))  # an apple if there is one
    host = spec.instance(food.parent)
    grid = build_nav_grid(spec)
    first = start = AgentPose(grid.cells[int(np.random.default_rng(seed).integers(len(grid.cells)))], 0)
    at_food = approach_pose(grid, food.pos[:2], host.yaw, 0.75)
    at_fridge = approach_pose(grid, fridge.pos[:2], fridge.yaw, 1.1)
    actions: list[str] = []
    for goal, interactions in ((at_food, [f"PickupObject:{food.object_id}"]),
                               (at_fridge, [f"OpenObject:{fridge.object_id}", f"PutObject:{fridge.object_id}",
                                            f"CloseObject:{fridge.object_id}"])):
        path = shortest_actions(grid, start, goal)
        if path is None:
            raise RuntimeError(f"{spec.scene_id}: no path from {start} to {goal}")
        actions += path + interactions
        start = goal
    return first, actions
