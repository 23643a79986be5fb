"""Episodes: a task, the scene populated for it, and where the agent starts, all from one seed.

:func:`sample_episode` draws a task valid in a room type (:func:`sampler.sample_task`), asks the
generator for the scene's floor plan populated with what the task needs (1–4 copies of the
object, at least 2 for pick_two; a knife; the movable receptacle), and draws the agent's start.
A draw whose scene lacks a fixture the task names (a floor plan without a desk lamp, say), or
whose receptacles cannot physically take its object (a cloth larger than the sink basin), is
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
#: Free surface area a put needs, as a multiple of the object's footprint: spots are drawn at random,
#: and appliances standing on a counter are not counted as taking room (3.0 halves the expert's
#: discards against 1.5, measured by tools/bench_generate.py).
FREE_MARGIN = 3.0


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
        if scene_supports(task, spec) and receptacles_take(task, spec):
            return Episode(task.check(room_type), spec, int(rng.integers(2**31)))
    raise InvalidValueError(f"no {task_type or 'task'} fits floor plan {room_type} {scene_seed} ({style_split}) "
                            f"in {MAX_DRAWS} draws")



#: The fixture each treatment puts the object in.
_TREATED_IN = {"pick_clean_then_place_in_recep": "SinkBasin", "pick_heat_then_place_in_recep": "Microwave",
               "pick_cool_then_place_in_recep": "Fridge"}


def receptacles_take(task: Task, spec: SceneSpec) -> bool:
    """Whether the task's receptacles can physically take its objects as the scene starts.

    Every copy of the object must fit, and find room among what already stands there, on some
    instance of each receptacle it must go in (the final one, the sink basin, microwave or fridge
    it is treated in, the movable one); the movable receptacle likewise on its final one; and for
    pick_two, two copies on one receptacle (side by side, or one on the other inside walls).
    """
    from moca_sim.catalog.shapes.registry import make_shape

    def surfaces(inst):
        shape = make_shape(inst.object_type, inst.size, inst.shape_seed)
        return [*shape.surfaces, *(s for link in shape.links for s in link.surfaces)]

    movers = {i.object_id for i in spec.objects if i.object_type in (task.object_target, task.mrecep_target)}

    def room(holder, surface, size, count: int) -> bool:
        """Whether ``count`` things of ``size`` find room on a holder beside what stands on it already."""
        w, d, h = size
        if not surface.takes(size):
            return False
        standing = [o for o in spec.objects if o.parent == holder.object_id and o.object_id not in movers]
        occupied = sum(o.size[0] * o.size[1] for o in standing)
        if count * w * d > 4 * surface.half[0] * surface.half[1]:  # it overhangs (a pan on a burner): alone, or stacked
            stacked = (surface.enclosed or surface.walled) and count * h <= surface.clearance
            return (count == 1 and not standing) or stacked
        area = sum(4 * s.half[0] * s.half[1] for s in surfaces(holder) if s.takes(size))
        return area - occupied >= FREE_MARGIN * count * w * d

    def fits(things, receptacle: str, count: int = 1) -> bool:
        holders = [i for i in spec.instances if i.object_type == receptacle]
        return all(any(room(hd, s, t.size, count) for hd in holders for s in surfaces(hd)) for t in things)

    objects = [i for i in spec.objects if i.object_type == task.object_target]
    chain = [_TREATED_IN.get(task.task_type), task.mrecep_target or task.parent_target]
    if not all(fits(objects, r) for r in chain if r):
        return False
    if task.task_type == "pick_two_obj_and_place" and not fits(objects, task.parent_target, count=2):
        return False
    if task.mrecep_target:
        return fits([i for i in spec.objects if i.object_type == task.mrecep_target], task.parent_target)
    return True
