"""The expert: ALFRED's high-level subgoals for a task, expanded into low-level actions and run.

:func:`plan_subgoals` chooses instances in the scene and writes the task as ALFRED's subgoals
(``GotoLocation``, ``PickupObject``, ``PutObject``, ``OpenObject``, ``CloseObject``,
``ToggleObject``, ``SliceObject``; heating, cooling and cleaning as ALFRED's macro-sequences).
:func:`solve` expands each into low-level actions in a simulator — shortest paths on the grid to
a pose in front of the target with the camera pitched at it, interactions by mask — and
records them, interactions by the target's ground-truth mask, so that a demonstration replays
from its actions and masks alone. The walking is all in GotoLocations, as in ALFRED's data: an
interaction subgoal only tilts the camera and acts, and no GotoLocation is empty. In a house, paths run
on the grid with every door open, and a GotoLocation that comes to a shut door opens it (``OpenObject``
by its mask, recorded in that GotoLocation) before it walks through.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.sim.rle import decode_mask, encode_mask
from moca_sim.errors import MocaSimError
from moca_sim.expert.navigation import facing, shortest_actions
from moca_sim.scene.navgrid import closed_door_cells
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.agent import HORIZON_MAX, HORIZON_MIN, HORIZON_STEP, AgentPose
from moca_sim.sim.effects import put_spots
from moca_sim.sim.simulator import PROBE_SCALE, Simulator
from moca_sim.sim.slicing import piece_id, whole_of
from moca_sim.tasks.family import check_table, table_entry
from moca_sim.tasks.goals import GoalProgress, goal_conditions
from moca_sim.tasks.types import Task

KNIVES = ("Knife", "ButterKnife")


class PlanningError(MocaSimError, RuntimeError):
    """The expert found no way to do a task in this scene; ``culprit`` is the instance it failed on, if one."""

    def __init__(self, message: str, culprit: str | None = None):
        super().__init__(message)
        self.culprit = culprit


@dataclass(frozen=True)
class Subgoal:
    """One of ALFRED's high-level steps and the low-level interactions it expands to.

    ``object_id`` is what the step is about (GotoLocation: where to go; PutObject, HeatObject,
    CoolObject, CleanObject: the held object); ``receptacle_id`` where it goes (the receptacle,
    microwave, fridge or sink basin). ``ops`` are the (action, objectId) interactions, e.g. a
    HeatObject's open, put, close, on, off, open, pick up, close.
    """

    action: str
    object_id: str
    receptacle_id: str | None = None
    ops: tuple[tuple[str, str], ...] = ()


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
    """What the expert did: where it started, its subgoals (as carried out: a GotoLocation it had no need
    to walk is left out), its low-level steps, and the result."""

    start: AgentPose
    subgoals: list[Subgoal]
    steps: list[Step]
    progress: GoalProgress


class _Planner:
    """Writes one task as subgoals in a freshly reset scene; ``attempt`` > 0 draws other instances,
    those in ``avoid`` (that earlier attempts failed on: a full counter, say) last."""

    def __init__(self, sim: Simulator, attempt: int, avoid: frozenset[str] = frozenset()):
        self.sim, self.attempt, self.avoid = sim, attempt, avoid
        self.rng = np.random.default_rng([attempt, 7])
        self.left_open: set[str] = set()  # movable receptacles the plan opens and carries on open

    def instances(self, object_type: str) -> list[str]:
        """A class's instances: those in the open first, then nearest (reshuffled on later attempts)."""
        sim = self.sim
        found = [i for i in sim.spec.instances if i.object_type == object_type]
        here = np.asarray(sim.pose.position)
        found.sort(key=lambda i: (self.container(i.object_id) is not None,
                                  float(np.linalg.norm(np.asarray(i.pos[:2]) - here)), i.object_id))
        ids = [i.object_id for i in found]
        if self.attempt and len(ids) > 1:
            ids = [ids[int(k)] for k in self.rng.permutation(len(ids))]
        return sorted(ids, key=lambda oid: oid in self.avoid)

    def one(self, object_type: str) -> str:
        found = self.instances(object_type)
        if not found:
            raise PlanningError(f"{self.sim.spec.scene_id} has no {object_type}")
        return found[0]

    def receiver(self, object_type: str, thing: str) -> str:
        """The instance of a receptacle class to put ``thing`` in: the first of :meth:`instances` with a
        free spot for it (``PutObject``'s rule, as the scene is now), else the first."""
        found = self.instances(object_type)
        if not found:
            raise PlanningError(f"{self.sim.spec.scene_id} has no {object_type}")
        thing = thing if thing in self.sim.built.free_qpos else whole_of(thing)  # a slice to be: its whole's room
        for receptacle in found:
            if thing and next(put_spots(self.sim, receptacle, thing), None) is not None:
                return receptacle
        return found[0]

    def container(self, oid: str) -> str | None:
        """The closed, openable instance an instance starts shut in (a drawer, the fridge), if any."""
        parent = self.sim.spec.instance(oid).parent if oid in self.sim.states.states else None
        while parent:
            if get_class(self.sim.built.type_of(parent)).openable and not self.sim.states[parent].isOpen:
                return parent
            parent = self.sim.spec.instance(parent).parent
        return None

    def goto(self, oid: str) -> Subgoal:
        """Walk to an instance (to what it is shut in, if it is)."""
        return Subgoal("GotoLocation", self.container(oid) or oid)

    def pickup(self, oid: str) -> Subgoal:
        shut = self.container(oid)
        ops = [("OpenObject", shut), ("PickupObject", oid), ("CloseObject", shut)] if shut else [("PickupObject", oid)]
        return Subgoal("PickupObject", oid, ops=tuple(ops))

    def put(self, held: str, receptacle: str) -> Subgoal:
        """Put the held object in or on a receptacle, opening what must be opened and closing it again
        (a movable receptacle, which will be carried on, stays open)."""
        shut = [c for c in (self.container(receptacle),) if c]
        if get_class(self.sim.built.type_of(receptacle)).openable and receptacle not in self.left_open:
            shut.append(receptacle)
        carried = [c for c in shut if c in self.sim.built.free_qpos]
        self.left_open.update(carried)
        closes = [("CloseObject", c) for c in reversed(shut) if c not in carried]
        ops = [("OpenObject", c) for c in shut] + [("PutObject", receptacle)] + closes
        return Subgoal("PutObject", held, receptacle, tuple(ops))

    def knife_rest(self, knife: str, obj: str) -> str:
        """Where to put the knife down after slicing ``obj``: where the object lay if that takes a
        knife, else the nearest open receptacle that does."""
        spec = self.sim.spec
        host = spec.instance(obj).parent
        kind = spec.instance(knife).object_type
        if host and kind in get_class(spec.instance(host).object_type).accepts:
            return host
        here = np.asarray(spec.instance(obj).pos[:2])
        rests = [i for i in spec.fixtures if kind in get_class(i.object_type).accepts
                 and not get_class(i.object_type).openable and self.container(i.object_id) is None]
        if not rests:
            raise PlanningError(f"{spec.scene_id} has nowhere to put the {kind} down")
        return min(rests, key=lambda i: (float(np.linalg.norm(np.asarray(i.pos[:2]) - here)), i.object_id)).object_id

    def fetch(self, oid: str) -> list[Subgoal]:
        return [self.goto(oid), self.pickup(oid)]

    def place(self, held: str, receptacle: str) -> list[Subgoal]:
        return [self.goto(receptacle), self.put(held, receptacle)]

    def plan(self, task: Task) -> list[Subgoal]:
        """The high-level plan for ``task``: fetch its object (slicing it first if the task slices it),
        then its type's own steps (:data:`PLANS`)."""
        sim = self.sim
        own_steps = table_entry("expert plan", PLANS, task.task_type)
        objects = self.instances(task.object_target)
        if not objects:
            raise PlanningError(f"{sim.spec.scene_id} has no {task.object_target}")
        obj = objects[0]
        plan: list[Subgoal] = []
        if task.object_sliced:
            knife = next((k for name in KNIVES for k in self.instances(name)), None)
            if knife is None:
                raise PlanningError(f"{sim.spec.scene_id} has no knife to slice with")
            shut = self.container(obj)
            host = self.knife_rest(knife, obj)
            piece = piece_id(obj, get_class(task.object_target).sliced_form, 1)  # the first slice
            slice_ops = [("OpenObject", shut), ("SliceObject", obj)] if shut else [("SliceObject", obj)]
            plan += self.fetch(knife) + [self.goto(obj), Subgoal("SliceObject", obj, ops=tuple(slice_ops))]
            if host != sim.spec.instance(obj).parent:  # the knife cannot lie where the object was (the fridge)
                plan += [self.goto(host), Subgoal("PutObject", knife, host, (("PutObject", host),)),
                         Subgoal("GotoLocation", piece)]  # back to the slices (the whole object is gone)
            else:
                plan += [Subgoal("PutObject", knife, host, (("PutObject", host),))]
            pick_ops = [("PickupObject", piece), ("CloseObject", shut)] if shut else [("PickupObject", piece)]
            plan.append(Subgoal("PickupObject", piece, ops=tuple(pick_ops)))
            obj = piece
        else:
            plan += self.fetch(obj)
        return plan + own_steps(self, task, objects, obj)


#: A task type's plan after its object is in hand (sliced, if the task slices it): from the planner,
#: the task, the instances of its object (the one in hand first, as it was before slicing) and the
#: instance in hand.
PlanTail = Callable[[_Planner, Task, list[str], str], list[Subgoal]]


def _place(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_and_place_simple: put it on the final receptacle."""
    return p.place(obj, p.receiver(task.parent_target, obj))


def _place_two(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_two_obj_and_place: put it on the final receptacle, then a second one."""
    parent = p.receiver(task.parent_target, obj)
    plan = p.place(obj, parent)
    if task.object_sliced:  # the second is another slice of the same object, lying where it was cut
        second = piece_id(objects[0], get_class(task.object_target).sliced_form, 2)
        shut = p.container(objects[0])  # shut in again since the first slice was taken out
        ops = [("PickupObject", second)]
        if shut:
            ops = [("OpenObject", shut), *ops, ("CloseObject", shut)]
        plan += [Subgoal("GotoLocation", shut or second), Subgoal("PickupObject", second, ops=tuple(ops))]
        return plan + p.place(second, parent)
    if len(objects) < 2:
        raise PlanningError(f"{p.sim.spec.scene_id} has only one {task.object_target}")
    return plan + p.fetch(objects[1]) + p.place(objects[1], parent)


def _look_at(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """look_at_obj_in_light: walk to the lamp and turn it on."""
    lamp = p.one(task.toggle_target)
    return [p.goto(lamp), Subgoal("ToggleObject", lamp, ops=(("ToggleObjectOn", lamp),))]


def _clean(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_clean_then_place_in_recep: rinse it in a sink basin under its faucet, then place it."""
    parent = p.receiver(task.parent_target, obj)
    basin = p.receiver("SinkBasin", obj)
    mount = p.sim.spec.instance(basin).parent
    faucet = (next((f for f in p.instances("Faucet") if p.sim.spec.instance(f).parent == mount), None)
              or p.one("Faucet"))
    ops = (("PutObject", basin), ("ToggleObjectOn", faucet), ("ToggleObjectOff", faucet), ("PickupObject", obj))
    return [p.goto(basin), Subgoal("CleanObject", obj, basin, ops)] + p.place(obj, parent)


def _heat(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_heat_then_place_in_recep: heat it in a microwave, then place it."""
    parent = p.receiver(task.parent_target, obj)
    mw = p.receiver("Microwave", obj)
    ops = (("OpenObject", mw), ("PutObject", mw), ("CloseObject", mw), ("ToggleObjectOn", mw),
           ("ToggleObjectOff", mw), ("OpenObject", mw), ("PickupObject", obj), ("CloseObject", mw))
    return [p.goto(mw), Subgoal("HeatObject", obj, mw, ops)] + p.place(obj, parent)


def _cool(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_cool_then_place_in_recep: cool it in a fridge, then place it."""
    parent = p.receiver(task.parent_target, obj)
    fridge = p.receiver("Fridge", obj)
    ops = (("OpenObject", fridge), ("PutObject", fridge), ("CloseObject", fridge), ("OpenObject", fridge),
           ("PickupObject", obj), ("CloseObject", fridge))
    return [p.goto(fridge), Subgoal("CoolObject", obj, fridge, ops)] + p.place(obj, parent)


def _movable(p: _Planner, task: Task, objects: list[str], obj: str) -> list[Subgoal]:
    """pick_and_place_with_movable_recep: put it in the movable receptacle, and that on the final one."""
    mrecep = p.receiver(task.mrecep_target, obj)
    parent = p.receiver(task.parent_target, mrecep)
    return p.place(obj, mrecep) + [p.pickup(mrecep)] + p.place(mrecep, parent)


#: The expert's plan of each task type, once its object is in hand.
PLANS: dict[str, PlanTail] = {
    "pick_and_place_simple": _place,
    "pick_two_obj_and_place": _place_two,
    "look_at_obj_in_light": _look_at,
    "pick_clean_then_place_in_recep": _clean,
    "pick_heat_then_place_in_recep": _heat,
    "pick_cool_then_place_in_recep": _cool,
    "pick_and_place_with_movable_recep": _movable,
}
check_table("expert plan", PLANS)


def plan_subgoals(sim: Simulator, task: Task, attempt: int = 0, avoid: frozenset[str] = frozenset()) -> list[Subgoal]:
    """ALFRED's high-level plan for ``task`` in the simulator's current scene (before slicing);
    ``attempt`` > 0 chooses other instances of the classes involved, those in ``avoid`` last."""
    return _Planner(sim, attempt, avoid).plan(task)


def _horizons_towards(sim: Simulator, cell: tuple[int, int], point: np.ndarray) -> list[int]:
    """The camera horizon nearest to looking straight at ``point`` from ``cell``, and its neighbours."""
    x, y = cell[0] * sim.grid.step, cell[1] * sim.grid.step
    pitch = np.degrees(np.arctan2(sim.config.eye_height - point[2], np.hypot(point[0] - x, point[1] - y)))
    best = int(np.clip(round(pitch / HORIZON_STEP) * HORIZON_STEP, HORIZON_MIN, HORIZON_MAX))
    return [h for h in (best, best + HORIZON_STEP, best - HORIZON_STEP) if HORIZON_MIN <= h <= HORIZON_MAX]


def interaction_pose(sim: Simulator, object_id: str, candidates: int = 16) -> AgentPose:
    """The grid pose within reach of an instance from which it shows the most pixels.

    ``candidates`` cells within reach are tried (the nearest half, the rest spread out to the
    edge of reach), each facing the instance, at the horizon that looks at its centre and the two
    beside it (probed with the renderer; the agent does not move); where it is hidden from all of
    those, every cell within the visibility distance at every horizon (the inside of a low
    cabinet shows from further back).
    """
    from moca_sim.sim.metadata import instance_boxes

    lo, hi = instance_boxes(sim)
    k = sim.built.instance_index(object_id)
    pts = sim.grid.points
    dx = np.maximum(0.0, np.maximum(lo[k, 0] - pts[:, 0], pts[:, 0] - hi[k, 0]))
    dy = np.maximum(0.0, np.maximum(lo[k, 1] - pts[:, 1], pts[:, 1] - hi[k, 1]))
    reach = np.hypot(dx, dy)
    near = [int(i) for i in np.argsort(reach + 1e-6 * np.arange(len(reach)), kind="stable")
            if reach[i] <= 0.8 * sim.config.visibility_distance]
    # the nearest cells, and cells spread out to the edge of reach (a low shelf is seen from afar)
    spread = near[candidates // 2::max(1, (len(near) - candidates // 2) // (candidates - candidates // 2))]
    order = near[:candidates // 2] + spread[:candidates - candidates // 2]
    if not order:
        raise PlanningError(f"no grid cell within reach of {object_id}", object_id)
    centre = (lo[k] + hi[k]) / 2
    best = _best_pose(sim, k, order, reach, lambda cell: _horizons_towards(sim, cell, centre), centre)
    if best[0][0] < sim.config.min_visible_pixels:  # hidden from those: every cell within reach, every horizon
        every = list(range(HORIZON_MIN, HORIZON_MAX + 1, HORIZON_STEP))
        within = [int(i) for i in np.flatnonzero(reach <= sim.config.visibility_distance - 0.05)]
        best = max(best, _best_pose(sim, k, within, reach, lambda cell: every, centre), key=lambda b: b[0])
    if best[0][0] < sim.config.min_visible_pixels:
        raise PlanningError(f"{object_id} cannot be seen from any grid cell within reach", object_id)
    return best[1]


def _best_pose(sim: Simulator, k: int, cells: list[int], reach: np.ndarray, horizons, centre: np.ndarray):
    """The (score, pose) showing instance ``k`` with the most pixels among ``cells`` (grid indices),
    each facing ``centre`` at ``horizons(cell)``; ties go to the nearer cell, the level view, then
    the earlier candidate.

    Branch and bound: candidates are probed in order of an upper bound on their pixels from the
    instance's bounding box (:meth:`Simulator.probe_pixel_bound`), and the search stops when no
    bound left can beat the best view found, which gives the same pose as probing them all.
    """
    candidates = []
    for i in cells:
        cell = sim.grid.cells[i]
        rotation = facing(cell, sim.grid.step, centre[:2])
        for horizon in horizons(cell):
            pose = AgentPose(cell, rotation, horizon)
            rest = (-reach[i], -abs(horizon - 30), -len(candidates))
            candidates.append(((sim.probe_pixel_bound(pose, k) * PROBE_SCALE**2, *rest), pose))
    best = None
    for bound, pose in sorted(candidates, key=lambda c: c[0], reverse=True):
        if best is not None and bound < best[0]:
            break
        pixels = int((sim.segmentation_from(pose) == k).sum()) * PROBE_SCALE**2
        score = (pixels, *bound[1:])
        if best is None or score > best[0]:
            best = (score, pose)
    return None if best is None else (best[0][:3], best[1])


def _path_to(sim: Simulator, goal: AgentPose, object_id: str) -> list[str]:
    """Low-level actions from the current pose to ``goal`` (a pose for interacting with ``object_id``), on the
    grid with every door open (:func:`_walk` opens the shut ones)."""
    path = shortest_actions(sim.open_grid, sim.pose, goal)
    if path is None:
        raise PlanningError(f"no path to {object_id}", object_id)
    dh = (goal.horizon - sim.pose.horizon) // HORIZON_STEP
    return path + (["LookDown"] * dh if dh > 0 else ["LookUp"] * -dh)


def _best_horizon(sim: Simulator, object_id: str) -> int:
    """The camera horizon, from where the agent stands, that shows the most of an instance."""
    idx = sim.built.instance_index(object_id)
    here = sim.pose
    poses = [AgentPose(here.cell, here.rotation, h) for h in range(HORIZON_MIN, HORIZON_MAX + 1, HORIZON_STEP)]
    bounds = sorted(((sim.probe_pixel_bound(p, idx), -abs(p.horizon - here.horizon), p.horizon), p) for p in poses)
    best = None
    for bound, pose in reversed(bounds):  # branch and bound, as in _best_pose
        if best is not None and bound < best:
            break
        score = (int((sim.segmentation_from(pose) == idx).sum()), *bound[1:])
        best = score if best is None else max(best, score)
    return best[2]


def _walk(sim: Simulator, actions: list[str], k: int, steps: list[Step]) -> None:
    """Take navigation actions for subgoal ``k``, recording them, first opening a shut door that a move would
    enter; a failed one is a planning error."""
    for action in actions:
        if action == "MoveAhead" and sim.doors:
            _open_doors_ahead(sim, k, steps)
        ev = sim.step(action)
        if not ev.last_action_success:
            raise PlanningError(f"subgoal {k}: {action} failed: {ev.error_message}")
        steps.append(Step(action, k))


def _open_doors_ahead(sim: Simulator, k: int, steps: list[Step]) -> None:
    """Open (by their masks, recorded under subgoal ``k``) the shut doors that take the cell ahead."""
    ahead = sim.pose.ahead()
    if ahead in sim.grid or ahead not in sim.open_grid:
        return
    for door in sim.doors:
        if not sim.states[door].isOpen and ahead in closed_door_cells(sim.open_grid, sim.spec, door):
            _interact(sim, "OpenObject", door, k, steps)


def _in_view(sim: Simulator, target: str, k: int, steps: list[Step]) -> bool:
    """Whether enough of the target shows to act on it, after tilting the camera (recorded as steps of
    subgoal ``k``) to the horizon that shows it best if too little showed."""
    idx = sim.built.instance_index(target)
    enough = 4 * sim.config.min_visible_pixels
    if (sim.instance_segmentation() == idx).sum() < enough:
        best = _best_horizon(sim, target)
        tilt = "LookDown" if best > sim.pose.horizon else "LookUp"
        _walk(sim, [tilt] * (abs(best - sim.pose.horizon) // HORIZON_STEP), k, steps)
    return (sim.instance_segmentation() == idx).sum() >= enough


def _interact(sim: Simulator, action: str, target: str, k: int, steps: list[Step]) -> None:
    """Act on the target by its ground-truth mask in the current frame, recording the step under subgoal ``k``."""
    mask = sim.instance_segmentation() == sim.built.instance_index(target)
    if not mask.any():
        raise PlanningError(f"subgoal {k} {action} {target}: the target cannot be seen from {sim.pose}", target)
    ev = sim.step(action, mask=mask)
    if not ev.last_action_success or ev.target != target:
        why = ev.error_message or f"the mask selected {ev.target}"
        raise PlanningError(f"subgoal {k} {action} {target}: {why}", target)
    steps.append(Step(action, k, target, encode_mask(mask)))


class _Reposition(Exception):
    """Interaction ``index`` of a plan could not see its target from where the agent stood: the
    GotoLocation before it should have ended at ``pose`` (its target's best pose, as things are then)."""

    def __init__(self, index: int, pose: AgentPose):
        super().__init__(f"subgoal {index} needs the agent at {pose}")
        self.index, self.pose = index, pose


def _go(sim: Simulator, object_id: str, goal: AgentPose, done: list[Subgoal], steps: list[Step]) -> None:
    """Walk to ``goal`` as a GotoLocation towards ``object_id``, appended to ``done`` (none where the
    agent is there already)."""
    actions = _path_to(sim, goal, object_id)
    if actions:
        _walk(sim, actions, len(done), steps)
        done.append(Subgoal("GotoLocation", object_id))


def _carry_out(sim: Simulator, plan: list[Subgoal], approach: dict[int, AgentPose]) -> tuple[list[Subgoal], list[Step]]:
    """Expand a plan into low-level steps in ``sim``, recording them; the subgoals as carried out, and the steps.

    A GotoLocation ends at the pose ``approach`` gives for the interaction after it, else at its target's
    best interaction pose; one with nothing to do (the agent is there already) is left out, and an
    interaction that ``approach`` gives a pose and no GotoLocation precedes gets one of its own. So every
    GotoLocation moves the agent, and interactions only tilt the camera: an interaction whose target does
    not come into view so raises :class:`_Reposition`, unless the agent stands where ``approach`` says
    (the best there is).
    """
    done: list[Subgoal] = []
    steps: list[Step] = []
    for k, sub in enumerate(plan):
        if sub.action == "GotoLocation":
            _go(sim, sub.object_id, approach.get(k + 1) or interaction_pose(sim, sub.object_id), done, steps)
            continue
        if k in approach and (k == 0 or plan[k - 1].action != "GotoLocation"):
            _go(sim, sub.object_id, approach[k], done, steps)
        for action, target in sub.ops:
            if not _in_view(sim, target, len(done), steps) and k not in approach:
                raise _Reposition(k, interaction_pose(sim, target))
            _interact(sim, action, target, len(done), steps)
        done.append(sub)
    return done, steps


def _execute(sim: Simulator, spec: SceneSpec, start: AgentPose,
             plan: list[Subgoal]) -> tuple[list[Subgoal], list[Step]]:
    """Carry a plan out in ``sim`` (reset to ``spec`` at ``start``); each time an interaction's target does
    not come into view, again from the start with the walk before it ending at that target's best pose."""
    approach: dict[int, AgentPose] = {}
    while True:  # each retry adds a plan index that never raises again, so this ends
        try:
            with sim.without_frames():
                return _carry_out(sim, plan, approach)
        except _Reposition as r:
            approach[r.index] = r.pose
            sim.reset(spec, pose=start)


#: How many instance choices the expert tries before it gives a task up.
ATTEMPTS = 4


def solve(sim: Simulator, task: Task, attempts: int = ATTEMPTS) -> Demonstration:
    """Plan ``task`` and carry it out in ``sim`` (already reset), recording every low-level step.

    Interactions go through ALFRED's mask rule with the target's own instance mask, so the
    recorded actions and masks alone replay the demonstration (:func:`replay`). The
    demonstration's subgoals are the plan as carried out: only GotoLocations move the agent, and
    each moves it (:func:`_carry_out`). When a plan fails (no free space on the chosen counter, a
    target that cannot be seen), the scene is reset and other instances are tried, those failed on
    last, up to ``attempts`` plans; then the last error is raised.
    """
    spec, start = sim.spec, sim.pose
    error: PlanningError | None = None
    avoid: set[str] = set()
    for attempt in range(attempts):
        if attempt:
            sim.reset(spec, pose=start)
        try:
            subgoals, steps = _execute(sim, spec, start, plan_subgoals(sim, task, attempt, frozenset(avoid)))
        except PlanningError as e:
            error = e
            avoid |= {e.culprit} - {None}
            continue
        progress = goal_conditions(task, sim.metadata())
        if progress.goal_satisfied:
            return Demonstration(start, subgoals, steps, progress)
        error = PlanningError(f"the plan ended with {progress.satisfied} of {progress.total} goal conditions")
        avoid |= {s.receptacle_id for s in subgoals if s.action == "PutObject"}  # where things did not end up right
    raise error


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
