"""Episodes: a task, the scene populated for it, and where the agent starts, all from one seed.

:func:`sample_episode` draws a task valid in a room type (:func:`sampler.sample_task`), asks the
generator for the scene's floor plan populated with what the task needs (1–4 copies of the
object, at least 2 for pick_two; a knife; the movable receptacle), and draws the agent's start.
A draw whose scene lacks a fixture the task names (a floor plan without a desk lamp, say) is
drawn again from the next sub-seed, so an episode is still a pure function of its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moca_sim.catalog.classes import check_room_type
from moca_sim.errors import InvalidValueError
from moca_sim.scene import generate_scene
from moca_sim.scene.spec import SceneSpec
from moca_sim.tasks.sampler import sample_task, scene_supports, task_requirements
from moca_sim.tasks.types import Task

#: How many task draws an episode may take before a floor plan is declared unable to host one.
MAX_DRAWS = 50


@dataclass(frozen=True)
class Episode:
    """One task in one populated scene; ``start_seed`` draws the agent's start (``Simulator.reset``)."""

    task: Task
    spec: SceneSpec
    start_seed: int


def sample_episode(room_type: str, scene_seed: int, trial_seed: int, style_split: str = "seen",
                   task_type: str | None = None) -> Episode:
    """The episode of trial ``trial_seed`` in floor plan ``(room_type, scene_seed, style_split)``.

    The floor plan (room, fixtures, materials) depends on ``scene_seed`` alone; the task, the
    small objects and the start pose on ``trial_seed`` as well.
    """
    check_room_type(room_type)
    for draw in range(MAX_DRAWS):
        rng = np.random.default_rng([int(scene_seed), int(trial_seed), draw])
        task = sample_task(room_type, rng, task_type)
        need = task_requirements(task, rng)
        try:
            spec = generate_scene(room_type, scene_seed, style_split, require=need, objects_seed=int(rng.integers(2**31)))
        except InvalidValueError:  # this floor plan cannot hold that many copies: draw another task
            continue
        if scene_supports(task, spec):
            return Episode(task.check(room_type), spec, int(rng.integers(2**31)))
    raise InvalidValueError(f"no {task_type or 'task'} fits floor plan {room_type} {scene_seed} ({style_split}) "
                            f"in {MAX_DRAWS} draws")

