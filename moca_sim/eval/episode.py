"""One evaluation episode under ALFRED's leaderboard rules, and subgoal evaluation.

:func:`run_episode` resets the simulator where the trial's expert started, tells the agent the
goal and the instructions, and steps it: at most ``MAX_STEPS`` actions, at most ``MAX_FAILS``
failed ones, ``Stop`` ends it (ALFRED's ``eval_task.py``: ``Stop`` is not a step). An unknown
action or a malformed mask is a failed step with a message, never a crash of the run. An agent
that declares ``wants_ground_truth`` gets each frame's instance segmentation and object classes in
its observations (:func:`ground_truth`); no other agent pays for rendering them. The
record it returns says what happened step by step and how many of the task's goal conditions
hold at the end (:func:`moca_sim.tasks.goals.goal_conditions`, the one definition).

:func:`run_subgoal` is ALFRED's ``eval_subgoals.py``: the expert's actions up to subgoal ``k`` are
replayed (the agent may watch them), then the agent acts until subgoal ``k`` is done
(:class:`SubgoalCheck`) or the limits are hit.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from moca_sim.data.alfred_format import HighAction, LowAction, Trajectory, read_answers, read_traj
from moca_sim.sim.rle import encode_mask
from moca_sim.data.trajectory import load_episode
from moca_sim.errors import InvalidValueError, MocaSimError
from moca_sim.eval.agent import Agent, AgentAction, EpisodeStart, Observation, wants_ground_truth
from moca_sim.expert.navigation import shortest_actions
from moca_sim.sim.actions import INTERACTION, STOP, canonical_action
from moca_sim.sim.agent import AgentPose
from moca_sim.sim.metadata import receptacle_chain
from moca_sim.sim.simulator import Simulator
from moca_sim.sim.slicing import class_of
from moca_sim.tasks.episode import Episode
from moca_sim.tasks.goals import goal_conditions

MAX_STEPS = 1000  # ALFRED's leaderboard: at most this many actions
MAX_FAILS = 10  # ... and at most this many failed ones
GOTO_STEPS = 3  # a GotoLocation is done when fewer than this many shortest-path actions remain (ALFRED)


@dataclass(frozen=True)
class EvalTrial:
    """A trial as the harness needs it: the agent's view (language) and the answers (task, expert plan).

    For a test split the answers come from ``answers/<split>/<trial>/``, which agents never see.
    """

    folder: Path
    rel: str
    split: str
    view: Trajectory
    answers: Trajectory
    episode: Episode
    start: AgentPose

    @property
    def task_id(self) -> str:
        return self.view.task_id

    @property
    def expert_actions(self) -> tuple[LowAction, ...]:
        return self.answers.expert().low_actions

    @property
    def subgoals(self) -> tuple[HighAction, ...]:
        return self.answers.expert().high_pddl

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.answers.frame_size

    def start_for(self, annotation: int, subgoal: int = 0) -> EpisodeStart:
        anns = self.view.annotations
        if not anns:
            raise InvalidValueError(f"{self.view.path} has no annotations: an agent would get no goal")
        ann = anns[annotation % len(anns)]
        return EpisodeStart(self.task_id, ann.task_desc, ann.high_descs, self.frame_size, self.folder, self.split,
                            subgoal)


def load_trial(data: Path, folder: Path, split: str) -> EvalTrial:
    """Read a trial folder of dataset ``data`` (and, for a test split, its answers)."""
    view = read_traj(folder / "traj_data.json")
    answers = read_answers(view, data, split)
    episode, start = load_episode(answers)
    return EvalTrial(folder, str(folder.relative_to(data)), split, view, answers, episode, start)


class SubgoalCheck:
    """Whether each of a trial's expert subgoals is done in the current state (ALFRED's subgoal tests).

    GotoLocation: fewer than ``GOTO_STEPS`` shortest-path actions from the expert's pose at its end.
    PickupObject: an object of the class is in the hand. PutObject: one that was not there when
    the subgoal began (:meth:`begin`) is in or on the expert's receptacle, not in the hand.
    Heat/Cool/CleanObject: one was heated / cooled / cleaned and is in the hand again (the macro
    ends by picking it up). SliceObject: one of the class is sliced. ToggleObject: one of the
    class is on.
    """

    def __init__(self, subgoals: Sequence[HighAction]):
        self.subgoals = subgoals
        self._already: dict[int, set[str]] = {}

    def begin(self, sim: Simulator, k: int) -> None:
        """Note the state as subgoal ``k`` begins: what a PutObject finds in its receptacle already
        (the first of two apples) does not count as put."""
        sub = self.subgoals[k]
        if sub.action == "PutObject":
            cls = class_of(sub.object_id)
            self._already[k] = {o for o in sim.built.free_qpos
                                if class_of(o) == cls and sub.receptacle_id in receptacle_chain(sim, o)}

    def done(self, sim: Simulator, k: int) -> bool:
        sub = self.subgoals[k]
        action = sub.action
        if action == "GotoLocation":
            path = shortest_actions(sim.grid, sim.pose, sub.location)
            return path is not None and len(path) < GOTO_STEPS
        cls = class_of(sub.object_id)
        held = sim.held is not None and class_of(sim.held) == cls
        of_class = [o for o in sim.built.free_qpos if class_of(o) == cls]
        if action == "PickupObject":
            return held
        if action == "PutObject":
            already = self._already.get(k, set())
            return any(o != sim.held and o not in already and sub.receptacle_id in receptacle_chain(sim, o)
                       for o in of_class)
        record = {"HeatObject": sim.states.heated, "CoolObject": sim.states.cooled, "CleanObject": sim.states.cleaned}
        if action in record:
            return held and sim.held in record[action]
        if action == "SliceObject":
            return any(sim.states[o].isSliced for o in sim.built.free_qpos if class_of(o).startswith(cls))
        if action == "ToggleObject":
            return any(sim.states[o].isToggled for o in sim.built.object_ids if class_of(o) == cls)
        raise InvalidValueError(f"subgoal {k} has an unknown action {action!r}")


class SubgoalTracker:
    """The expert's subgoals done in order, as evaluation tracks "the current instruction": subgoal
    ``k`` counts once all before it have, and is checked from the state in which it began."""

    def __init__(self, sim: Simulator, subgoals: Sequence[HighAction]):
        self.sim, self.total = sim, len(subgoals)
        self.check = SubgoalCheck(subgoals)
        self.done = 0  # the first subgoal not yet done
        if subgoals:
            self.check.begin(sim, 0)

    def advance(self) -> int:
        """Mark done the subgoals, in order, that the current state completes; return how many."""
        start = self.done
        while self.done < self.total and self.check.done(self.sim, self.done):
            self.done += 1
            if self.done < self.total:
                self.check.begin(self.sim, self.done)
        return self.done - start


@dataclass
class _Stepper:
    """Drives an agent through the simulator under the episode limits, recording every action."""

    sim: Simulator
    agent: Agent
    max_steps: int
    max_fails: int
    on_step: Callable[[dict], None] | None = None  # called with each record as it is taken
    actions: list[dict] = field(default_factory=list)
    failures: int = 0
    end: str = ""

    def observation(self, last: dict | None) -> Observation:
        truth = ground_truth(self.sim) if wants_ground_truth(self.agent) else {}
        if last is None:
            return Observation(self.sim.rgb(), len(self.actions), **truth)
        return Observation(self.sim.rgb(), len(self.actions), last["action"], last["success"], last["error"], **truth)

    def step(self) -> dict | None:
        """One agent action (None once the episode has ended: Stop or a limit)."""
        if len(self.actions) >= self.max_steps:
            self.end = "max_steps"
            return None
        reply = self.agent.act(self.observation(self.actions[-1] if self.actions else None))
        record = self._apply(reply)
        if record is None:
            self.end = "stop"
            return None
        self.actions.append(record)
        if self.on_step is not None:
            self.on_step(record)
        if not record["success"]:
            self.failures += 1
            if self.failures >= self.max_fails:
                self.end = "max_fails"
                return None
        return record

    def _apply(self, reply) -> dict | None:
        """The record of the agent's reply once taken (None for Stop), with its note if it gave one."""
        if isinstance(reply, AgentAction):
            name, mask, note = reply.action, reply.mask, reply.note
        else:
            name, mask, note = reply, None, ""
        record = self._outcome(name, mask)
        if record is not None and note:
            record["note"] = str(note)
        return record

    def _outcome(self, name, mask) -> dict | None:
        """Take action ``name`` with ``mask``: its record (an invalid one is a failed step), None for Stop."""
        sim = self.sim
        try:
            action = canonical_action(str(name))
            if action == STOP:
                return None
            if action in INTERACTION and mask is None:  # an agent names its target by a mask, never by id
                raise InvalidValueError(f"{action} needs a mask")
            mask = None if mask is None else np.asarray(mask)
            ev = sim.step(
                action, mask=mask
            )  # the simulator's rule for masks: bool, the frame's shape, interactions only
        except (MocaSimError, ValueError, TypeError) as e:  # the agent's mistake: a failed step, not a crash
            return {
                "action": str(name),
                "success": False,
                "error": f"invalid action: {e}",
                "mask": None,
                "target": None,
                "pose": pose_record(sim.pose),
            }
        return {"action": action, "success": ev.last_action_success, "error": ev.error_message,
                "mask": encode_mask(mask) if mask is not None else None, "target": ev.target,
                "pose": pose_record(ev.pose)}


def ground_truth(sim: Simulator) -> dict:
    """The ground-truth fields of an :class:`Observation` of the current state, for an agent that
    wants them: the instance segmentation (a read-only view of the simulator's, which its mask rule
    reuses on the same state) and the class of each of the scene's objects (:func:`class_of`)."""
    instances = sim.instance_segmentation().view()
    instances.flags.writeable = False
    return {"instances": instances, "instance_classes": tuple(class_of(o) for o in sim.built.object_ids)}


def pose_record(pose: AgentPose) -> list[int]:
    """A pose as episode records write it: [i, j, rotation, horizon]."""
    return [pose.cell[0], pose.cell[1], pose.rotation, pose.horizon]


def run_episode(sim: Simulator, agent: Agent, trial: EvalTrial, annotation: int = 0, max_steps: int = MAX_STEPS,
                max_fails: int = MAX_FAILS) -> dict:
    """Evaluate ``agent`` on one trial; its record (see the module docstring and docs/evaluation.md)."""
    t0 = time.perf_counter()
    sim.reset(trial.episode.spec, pose=trial.start)
    agent.reset(trial.start_for(annotation))
    subgoals = SubgoalTracker(sim, trial.subgoals)  # for pictures of "the current instruction"

    def track(record: dict) -> None:
        subgoals.advance()
        record["subgoal"] = subgoals.done

    stepper = _Stepper(sim, agent, max_steps, max_fails, track)
    while stepper.step() is not None:
        pass
    progress = goal_conditions(trial.episode.task, sim.metadata())
    return {
        "trial": trial.rel, "task_id": trial.task_id, "task_type": trial.episode.task.task_type, "split": trial.split,
        "annotation": annotation, "success": progress.goal_satisfied, "goal_satisfied": progress.satisfied,
        "goal_total": progress.total, "expert_length": len(trial.expert_actions), "steps": len(stepper.actions),
        "failures": stepper.failures, "end": stepper.end, "start": pose_record(trial.start), "actions": stepper.actions,
        "seconds": round(time.perf_counter() - t0, 2),
    }


def replay_expert(sim: Simulator, trial: EvalTrial, upto: int, agent: Agent | None = None) -> int:
    """Reset and replay the expert's actions of the subgoals before ``upto``; the number replayed.

    An agent with an ``observe_expert(observation, action)`` method sees each frame and the
    expert's action on it, as ALFRED's subgoal evaluation feeds the expert's trajectory in (with
    the ground-truth view if the agent wants it, as in :func:`run_episode`).
    """
    sim.reset(trial.episode.spec, pose=trial.start)
    watch = getattr(agent, "observe_expert", None)
    truth = wants_ground_truth(agent)
    done = 0
    for k, low in enumerate(trial.expert_actions):
        if low.high_idx >= upto:
            break
        mask = low.mask(trial.frame_size)
        if watch is not None:
            watch(Observation(sim.rgb(), k, **(ground_truth(sim) if truth else {})), AgentAction(low.action, mask))
        ev = sim.step(low.action, mask=mask)
        if not ev.last_action_success:
            raise MocaSimError(f"{trial.rel}: expert step {k} {low.action} failed on replay: {ev.error_message}")
        done += 1
    return done


def run_subgoal(sim: Simulator, agent: Agent, trial: EvalTrial, k: int, annotation: int = 0,
                max_steps: int = MAX_STEPS, max_fails: int = MAX_FAILS) -> dict:
    """ALFRED's subgoal evaluation of subgoal ``k``: its record (success, steps, the expert's length of it,
    and for a GotoLocation the cells the agent stood on and the goal cell, for the navigation metrics)."""
    check = SubgoalCheck(trial.subgoals)
    agent.reset(trial.start_for(annotation, subgoal=k))
    replay_expert(sim, trial, k, agent)
    check.begin(sim, k)
    stepper = _Stepper(sim, agent, max_steps, max_fails)
    cells = [list(sim.pose.cell)]
    success = check.done(sim, k)
    while not success and stepper.step() is not None:
        cells.append(list(sim.pose.cell))
        success = check.done(sim, k)
    sub = trial.subgoals[k]
    record = {"trial": trial.rel, "task_id": trial.task_id, "split": trial.split, "subgoal_index": k,
              "subgoal": sub.action, "success": success, "steps": len(stepper.actions),
              "expert_length": max(1, sum(1 for low in trial.expert_actions if low.high_idx == k)),
              "failures": stepper.failures, "actions": stepper.actions}
    if sub.action == "GotoLocation":
        record.update(path=cells, goal_cell=list(sub.location.cell))
    return record
