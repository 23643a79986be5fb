"""The Gymnasium environment: one ALFRED episode, a task in a generated room, as ``AlfredEnv``.

**Episode.** ``reset(seed, options)`` draws a task: a trial of a dataset split (``data=``,
``split=``; see :mod:`moca_sim.envs.episodes`) or, without a dataset, a fresh one from the task
sampler, which the expert solves first (seconds) for its subgoals and instructions. The agent
starts where the expert did.

**Observation.** ``{"rgb": H×W×3 uint8, "goal": (goal_length,) int64, "instructions":
(instructions_length,) int64}``: the egocentric frame and the token ids of the goal statement and
of the step-by-step instructions, framed as ALFRED's agents read them (see
:mod:`moca_sim.envs.language`) and padded with ``<<pad>>`` (0). The text itself is in ``info``
(``goal``, ``instructions``). Token ids are a ``Box`` rather than ``spaces.Text`` because
stable-baselines3 accepts only Box, Discrete, MultiDiscrete and MultiBinary inside a ``Dict``
(its ``MultiInputPolicy`` rejects ``Text``), ``Text``'s default charset has no punctuation, and a
``MultiDiscrete`` of a vocabulary's size would be one-hot encoded by SB3 into hundreds of thousands
of inputs; a ``Box`` of ids goes to any policy as is, for it to embed.

**Action.** ``{"action": index into ACTIONS, "mask": H×W 0/1}``; an interaction's target is the
instance the mask selects by ALFRED's rule (navigation and ``Stop`` ignore the mask). A mask
with no object under it is a normal failed step. ``moca_sim.envs.wrappers.GridTargets`` turns
this into one ``Discrete`` space for RL libraries.

**Reward.** Per step, with typed constructor coefficients (``gymnasium.make(id, **kw)``):
``goal_condition_reward × (goal conditions satisfied now − before)`` (a condition undone costs
what it earned) ``+ subgoal_reward × expert subgoals completed`` (in the expert's order, each
once) ``+ success_reward`` on the step all goal conditions hold ``+ step_penalty`` ``+
failure_penalty`` if the action failed. Goal conditions and subgoals are the evaluation's own
(:mod:`moca_sim.envs.progress`). ``info["reward_terms"]`` splits a step's reward into these terms.

**End.** ``terminated`` on success or ``Stop``; ``truncated`` at ALFRED's tenth failed action
(``max_failures``); ALFRED's 1,000-step limit is Gymnasium's ``TimeLimit``, added by
``gymnasium.make`` (see :mod:`moca_sim.envs`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from moca_sim.catalog.classes import ROOM_TYPES, check_room_type
from moca_sim.catalog.materials import check_split
from moca_sim.data.splits import check_split as check_dataset_split
from moca_sim.envs.episodes import EnvEpisode, dataset_episode, dataset_trials, sampled_episode
from moca_sim.envs.language import encode_language, resolve_vocab
from moca_sim.envs.progress import TaskProgress
from moca_sim.errors import InvalidValueError, MocaSimError, check_choice
from moca_sim.language.vocab import Vocab
from moca_sim.scene.builder import MAX_FRAME
from moca_sim.sim.actions import ACTIONS, INTERACTION, STOP
from moca_sim.sim.simulator import EpisodeFinishedError, Event, SimConfig, Simulator
from moca_sim.tasks.alfred import TASK_ROOM_TYPES, TASK_TYPES

#: ALFRED's limit on failed actions in one episode (``models/eval/eval_task.py``).
MAX_FAILURES = 10
#: Reset options that draw the task from the sampler (the rest are drawn from ``np_random``).
SAMPLER_OPTIONS = ("room_type", "scene_seed", "trial_seed", "task_type")
#: Reset options that take the task from a dataset (``data`` and ``split`` default to the constructor's).
DATASET_OPTIONS = ("data", "split", "trial")
#: Keys ``reset(options=...)`` understands; ``annotation`` picks the annotation of either source.
RESET_OPTIONS = SAMPLER_OPTIONS + DATASET_OPTIONS + ("annotation",)
#: Scene and trial seeds drawn by ``reset`` lie in ``[0, SEED_BOUND)``.
SEED_BOUND = 2**31
#: How many sampled tasks one reset tries before it gives up (the expert cannot solve every one).
SAMPLE_DRAWS = 6
#: The names of the reward terms of ``info["reward_terms"]``.
REWARD_TERMS = ("goal_conditions", "subgoals", "success", "step", "failure")


def check_int(what: str, value: object, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer in ``[low, high]``, else raise naming it."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    if value < low or (high is not None and value > high):
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    return int(value)


def _check_coefficient(what: str, value: object, sign: int) -> float:
    """A reward coefficient: a finite number >= 0 (``sign`` 1, a reward) or <= 0 (``sign`` -1, a penalty)."""
    allowed = "a finite number >= 0 (a reward)" if sign > 0 else "a finite number <= 0 (it is added to the reward)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value * sign < 0:
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    return float(value)


def _check_room_types(value: object) -> tuple[str, ...]:
    """A non-empty tuple (or list) of ALFRED room types."""
    if not isinstance(value, (tuple, list)) or not value:
        raise InvalidValueError(f"room_types must be a non-empty tuple of room types from {ROOM_TYPES}, got {value!r}")
    return tuple(check_room_type(room) for room in value)


def _check_task_types(task_types: object, room_types: tuple[str, ...]) -> tuple[str, ...] | None:
    """None (any task type), or a non-empty tuple of task types of which each room type hosts one at least."""
    if task_types is None:
        return None
    if not isinstance(task_types, (tuple, list)) or not task_types:
        raise InvalidValueError(f"task_types must be None or a non-empty tuple of task types from {TASK_TYPES}, "
                                f"got {task_types!r}")
    for t in task_types:
        check_choice("task type", t, TASK_TYPES)
    for room in room_types:
        if not _posed_in(tuple(task_types), room):
            raise InvalidValueError(f"none of task_types {tuple(task_types)} is posed in a {room}; "
                                    f"drop {room} from room_types or add a task type valid there")
    return tuple(task_types)


def _posed_in(task_types: tuple[str, ...], room: str) -> tuple[str, ...]:
    """Those of ``task_types`` that ALFRED poses in room type ``room``."""
    return tuple(t for t in task_types if room in TASK_ROOM_TYPES[t])


class AlfredEnv(gymnasium.Env[dict[str, np.ndarray], dict[str, Any]]):
    """An ALFRED episode: a task, its goal and instructions, in a generated room (see the module docstring).

    Each ``reset`` draws the episode from ``self.np_random``: with ``data`` (a dataset folder) a
    trial of ``split`` and one of its annotations; otherwise a room type out of ``room_types``, a
    task type out of ``task_types`` (None: any valid there), scene and trial seeds for
    :func:`moca_sim.tasks.episode.sample_episode` in ``style_split`` rooms, and an annotation.
    ``vocab`` numbers the words (a :class:`~moca_sim.language.vocab.Vocab`, the path of a saved
    one, or None for :func:`~moca_sim.envs.language.template_vocab`); longer token sequences than
    ``goal_length`` / ``instructions_length`` are cut (``info["language_truncated"]``).
    ``interaction_mode="arm"`` executes every interaction with the robot arm (``docs/arm.md``): the same
    actions and mask rule, each succeeding only if its physical outcome holds; the default,
    ``"abstract"``, is ALFRED's rule.

    ``info`` holds ``task_id``, ``task_type``, ``source``, ``annotation``, ``goal`` and
    ``instructions`` (the text), ``goal_satisfied`` and ``goal_total`` (goal conditions),
    ``success``, ``subgoals_done`` and ``subgoals_total``, ``reward_terms``, ``language_truncated``,
    and the step's ``scene_id``, ``pose`` (an :class:`~moca_sim.sim.agent.AgentPose`),
    ``last_action``, ``last_action_success``, ``error_message``, ``target`` (the object id an
    interaction chose, or None) and ``failures`` (failed actions so far). ``self.episode`` is the
    current :class:`~moca_sim.envs.episodes.EnvEpisode`; :meth:`expert_actions` its expert's actions.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        room_types: tuple[str, ...] = ROOM_TYPES,
        task_types: tuple[str, ...] | None = None,
        style_split: str = "seen",
        data: str | Path | None = None,
        split: str = "train",
        width: int = 300,
        height: int = 300,
        max_failures: int = MAX_FAILURES,
        goal_condition_reward: float = 1.0,
        subgoal_reward: float = 1.0,
        success_reward: float = 5.0,
        step_penalty: float = -0.01,
        failure_penalty: float = -0.1,
        vocab: Vocab | str | Path | None = None,
        goal_length: int = 32,
        instructions_length: int = 320,
        render_mode: str | None = None,
        interaction_mode: str = "abstract",
    ):
        from moca_sim.sim.simulator import INTERACTION_MODES

        check_choice("interaction mode", interaction_mode, INTERACTION_MODES)
        self.interaction_mode = interaction_mode
        self.room_types = _check_room_types(room_types)
        self.task_types = _check_task_types(task_types, self.room_types)
        self.style_split = check_split(style_split)
        self.data = None if data is None else Path(data)
        self.split = check_dataset_split(split)
        self.trials = () if self.data is None else dataset_trials(self.data, self.split)
        self.width = check_int("width", width, 1, MAX_FRAME)
        self.height = check_int("height", height, 1, MAX_FRAME)
        self.max_failures = check_int("max_failures", max_failures, 1)
        self.goal_condition_reward = _check_coefficient("goal_condition_reward", goal_condition_reward, 1)
        self.subgoal_reward = _check_coefficient("subgoal_reward", subgoal_reward, 1)
        self.success_reward = _check_coefficient("success_reward", success_reward, 1)
        self.step_penalty = _check_coefficient("step_penalty", step_penalty, -1)
        self.failure_penalty = _check_coefficient("failure_penalty", failure_penalty, -1)
        self.vocab = resolve_vocab(vocab)
        self.goal_length = check_int("goal_length", goal_length, 1)
        self.instructions_length = check_int("instructions_length", instructions_length, 1)
        if render_mode is not None:
            check_choice("render mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        words = len(self.vocab) - 1
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (self.height, self.width, 3), np.uint8),
            "goal": spaces.Box(0, words, (self.goal_length,), np.int64),
            "instructions": spaces.Box(0, words, (self.instructions_length,), np.int64),
        })
        self.action_space = spaces.Dict(
            {"action": spaces.Discrete(len(ACTIONS)), "mask": spaces.MultiBinary([self.height, self.width])}
        )
        self.sim = Simulator(SimConfig(width=self.width, height=self.height, interaction_mode=self.interaction_mode))
        self.episode: EnvEpisode | None = None
        self.progress: TaskProgress | None = None
        self.failures = 0
        self._event: Event | None = None
        self._language: tuple[np.ndarray, np.ndarray, bool] | None = None
        self._annotation = 0
        self._terms = dict.fromkeys(REWARD_TERMS, 0.0)
        self._done = False

    # --- episodes ----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; ``seed`` (re)seeds ``self.np_random``, which draws the task.

        ``options`` fix parts of the draw. From the sampler: ``room_type``, ``scene_seed``,
        ``trial_seed``, ``task_type``. From a dataset: ``data`` (a dataset folder), ``split``,
        ``trial`` (an index into the split's sorted trial folders). Either: ``annotation``. The
        constructor's source is used where the options name neither; the same draws are made
        whatever the options, so a seed always gives the same choices.
        """
        super().reset(seed=seed)
        options = self._check_options(options)
        rng = self.np_random
        room = self.room_types[int(rng.integers(len(self.room_types)))]
        pick_type, pick_trial, pick_annotation = (float(u) for u in rng.random(3))
        seeds = tuple(int(s) for s in rng.integers(SEED_BOUND, size=2))
        names_dataset = any(key in options for key in DATASET_OPTIONS)
        names_sampler = any(key in options for key in SAMPLER_OPTIONS)
        if names_dataset or (self.data is not None and not names_sampler):
            episode = self._dataset_episode(options, pick_trial)
        else:
            episode = self._sampled_episode(options, room, pick_type, seeds)
        if "annotation" in options:
            annotation = check_int(f"reset option 'annotation' ({episode.source} has {len(episode.annotations)})",
                                   options["annotation"], 0, len(episode.annotations) - 1)
        else:
            annotation = int(pick_annotation * len(episode.annotations))
        self.episode, self._annotation = episode, annotation
        text = episode.annotations[annotation]
        self._language = encode_language(self.vocab, text.task_desc, text.high_descs, self.goal_length,
                                         self.instructions_length)
        self._event = self.sim.reset(episode.episode.spec, pose=episode.start)
        self.progress = TaskProgress(self.sim, episode.episode.task, episode.subgoals)
        self.failures = 0
        self._terms = dict.fromkeys(REWARD_TERMS, 0.0)
        self._done = False
        return self._observation(), self._info()

    @staticmethod
    def _check_options(options: object) -> Mapping[str, Any]:
        """The reset options, or an error naming a key that is not one or a mix of two sources."""
        if options is None:
            return {}
        if not isinstance(options, Mapping):
            raise InvalidValueError(f"reset options must be a dict, got {type(options).__name__}")
        for key in options:
            check_choice("reset option", key, RESET_OPTIONS)
        sampler = sorted(k for k in options if k in SAMPLER_OPTIONS)
        dataset = sorted(k for k in options if k in DATASET_OPTIONS)
        if sampler and dataset:
            raise InvalidValueError(f"reset options {sampler} (the sampler) and {dataset} (a dataset) name two task "
                                    "sources; give options of one")
        return options

    def _dataset_episode(self, options: Mapping[str, Any], pick: float) -> EnvEpisode:
        """The dataset trial the options name (the constructor's dataset and split by default), or the one drawn."""
        data = Path(options["data"]) if "data" in options else self.data
        if data is None:
            raise InvalidValueError("reset options 'split'/'trial' need a dataset: give options['data'] or data= "
                                    "when the environment is made")
        split = check_dataset_split(options.get("split", self.split))
        trials = self.trials if (data, split) == (self.data, self.split) else dataset_trials(data, split)
        if "trial" in options:
            index = check_int(f"reset option 'trial' (split {split!r} of {data} has {len(trials)} trials)",
                              options["trial"], 0, len(trials) - 1)
        else:
            index = int(pick * len(trials))
        return dataset_episode(data, trials[index], split)

    def _sampled_episode(self, options: Mapping[str, Any], room: str, pick: float,
                         seeds: tuple[int, int]) -> EnvEpisode:
        """The sampler's episode the options and the draws (``room``, ``pick`` for the task type, scene
        and trial ``seeds``) name. A draw the expert cannot solve is drawn again, up to
        :data:`SAMPLE_DRAWS` times, where the options leave a seed free."""
        room = check_room_type(options.get("room_type", room))
        if "task_type" in options:
            task_type = options["task_type"]
            check_choice("reset option 'task_type'", task_type, TASK_TYPES)
            if room not in TASK_ROOM_TYPES[task_type]:
                raise InvalidValueError(f"reset options: {task_type} is not posed in a {room}; it is in "
                                        f"{', '.join(TASK_ROOM_TYPES[task_type])}")
        elif self.task_types is None:
            task_type = None
        else:
            allowed = _posed_in(self.task_types, room)
            if not allowed:
                raise InvalidValueError(f"none of task_types {self.task_types} is posed in a {room}")
            task_type = allowed[int(pick * len(allowed))]
        fixed = {key: check_int(f"reset option {key!r}", options[key], 0)
                 for key in ("scene_seed", "trial_seed") if key in options}
        draws = 1 if len(fixed) == 2 else SAMPLE_DRAWS
        for draw in range(draws):
            if draw:
                seeds = tuple(int(s) for s in self.np_random.integers(SEED_BOUND, size=2))
            scene_seed, trial_seed = fixed.get("scene_seed", seeds[0]), fixed.get("trial_seed", seeds[1])
            episode = sampled_episode(room, scene_seed, trial_seed, self.style_split, task_type, self.width,
                                      self.height)
            if episode is not None:
                return episode
        raise InvalidValueError(f"the expert solved no {task_type or 'task'} in a {room} in {draws} draw(s) "
                                f"(reset options {dict(options)}); choose other seeds")

    # --- stepping ----------------------------------------------------------------------------
    def step(self, action: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action; returns ``(observation, reward, terminated, truncated, info)``."""
        if self._event is None:
            raise MocaSimError("call reset() before step()")
        if self._done:
            raise EpisodeFinishedError("the episode has ended (success, Stop or the failure limit); call reset() first")
        name, mask = self._decode(action)
        self._event = self.sim.step(name, mask=mask) if name in INTERACTION else self.sim.step(name)
        failed = not self._event.last_action_success
        self.failures += failed
        change = self.progress.update()
        self._terms = {
            "goal_conditions": self.goal_condition_reward * change.goal_conditions,
            "subgoals": self.subgoal_reward * change.subgoals,
            "success": self.success_reward if change.success else 0.0,
            "step": self.step_penalty,
            "failure": self.failure_penalty if failed else 0.0,
        }
        terminated = name == STOP or change.success
        truncated = not terminated and self.failures >= self.max_failures
        self._done = terminated or truncated
        return self._observation(), float(sum(self._terms.values())), terminated, truncated, self._info()

    def _decode(self, action: Mapping[str, Any]) -> tuple[str, np.ndarray]:
        """The action's name and its mask as an H×W bool array, or an error naming what is wrong."""
        if not isinstance(action, Mapping) or set(action) != {"action", "mask"}:
            keys = sorted(action) if isinstance(action, Mapping) else type(action).__name__
            raise InvalidValueError(f"an action must be a dict with keys 'action' and 'mask', got {keys}")
        index = check_int("action['action'] (an index into ACTIONS)", action["action"], 0, len(ACTIONS) - 1)
        mask = np.asarray(action["mask"])
        if mask.shape != (self.height, self.width):
            raise InvalidValueError(f"action['mask'] must have shape {(self.height, self.width)}, got {mask.shape}")
        if mask.dtype != np.bool_:
            if not np.isin(mask, (0, 1)).all():
                raise InvalidValueError("action['mask'] must hold only 0 and 1 (or be a bool array)")
            mask = mask.astype(bool)
        return ACTIONS[index], mask

    def expert_actions(self) -> list[dict[str, Any]]:
        """The expert's low-level actions for this episode, as actions of this environment.

        Replayed from ``reset`` they reach the goal (every saved or sampled demonstration replays);
        their masks are the trial's, so the environment's frame size must be the trial's.
        """
        if self.episode is None:
            raise MocaSimError("call reset() before expert_actions()")
        shape = (self.height, self.width)
        if self.episode.frame_size != shape:
            raise InvalidValueError(f"the expert's masks of {self.episode.source} are {self.episode.frame_size} (H, W) "
                                    f"and this environment's frames {shape}: make it with that width and height")
        return [{"action": ACTIONS.index(low.action),
                 "mask": np.zeros(shape, dtype=bool) if low.mask_runs is None else low.mask(shape)}
                for low in self.episode.expert_actions]

    # --- what comes back ---------------------------------------------------------------------
    def _observation(self) -> dict[str, np.ndarray]:
        goal, instructions, _ = self._language
        return {"rgb": self._event.rgb.copy(), "goal": goal.copy(), "instructions": instructions.copy()}

    def _info(self) -> dict[str, Any]:
        event, episode, progress = self._event, self.episode, self.progress
        text = episode.annotations[self._annotation]
        return {
            "task_id": episode.task_id,
            "task_type": episode.episode.task.task_type,
            "source": episode.source,
            "annotation": self._annotation,
            "goal": text.task_desc,
            "instructions": text.high_descs,
            "language_truncated": self._language[2],
            "goal_satisfied": progress.goal.satisfied,
            "goal_total": progress.goal.total,
            "success": progress.goal.goal_satisfied,
            "subgoals_done": progress.subgoals_done,
            "subgoals_total": progress.total_subgoals,
            "reward_terms": dict(self._terms),
            "scene_id": self.sim.spec.scene_id,
            "pose": event.pose,
            "last_action": event.last_action,
            "last_action_success": event.last_action_success,
            "error_message": event.error_message,
            "target": event.target,
            "failures": self.failures,
        }

    def render(self) -> np.ndarray | None:
        """The current frame (H×W×3 uint8) in ``rgb_array`` mode; None (with a warning) without a mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() needs render_mode='rgb_array' when the environment is made")
            return None
        if self._event is None:
            raise MocaSimError("call reset() before render()")
        return self._event.rgb.copy()

    def close(self) -> None:
        """Release the simulator's renderer; the environment can be reset again afterwards."""
        self.sim.close()
        self._event = None
