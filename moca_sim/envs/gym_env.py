"""The Gymnasium environment: one ALFRED-style episode in a generated room, as ``AlfredEnv``.

Observations are the egocentric RGB frame; an action is an index into
:data:`moca_sim.sim.actions.ACTIONS` with an H×W 0/1 mask that selects the target of an
interaction by ALFRED's IoU rule (navigation and ``Stop`` ignore it). An episode ends
(``terminated``) with ``Stop`` and is cut short (``truncated``) at ALFRED's tenth failed action;
ALFRED's 1,000-step limit is Gymnasium's ``TimeLimit``, added by ``gymnasium.make`` from the
registration's ``max_episode_steps`` (see :mod:`moca_sim.envs`).

There are no tasks yet, so the reward is only the shaping terms
``step_penalty + failure_penalty * failed``; task rewards come with the task layer.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from moca_sim.catalog.classes import ROOM_TYPES, check_room_type
from moca_sim.catalog.materials import check_split
from moca_sim.errors import InvalidValueError, MocaSimError, check_choice
from moca_sim.scene.builder import MAX_FRAME
from moca_sim.scene.generate import generate_scene
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import ACTIONS, INTERACTION, STOP
from moca_sim.sim.simulator import EpisodeFinishedError, Event, SimConfig, Simulator

#: ALFRED's limit on failed actions in one episode (``models/eval/eval_task.py``).
MAX_FAILURES = 10
#: Keys ``reset(options=...)`` understands.
RESET_OPTIONS = ("scene", "room_type", "scene_seed")
#: Scene and agent seeds drawn by ``reset`` lie in ``[0, SEED_BOUND)``.
SEED_BOUND = 2**31


def check_int(what: str, value: object, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer in ``[low, high]``, else raise naming it."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    if value < low or (high is not None and value > high):
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    return int(value)


def _check_penalty(what: str, value: object) -> float:
    """A reward shaping coefficient: a finite number <= 0 (it is added to the reward)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value > 0:
        raise InvalidValueError(f"{what} must be a finite number <= 0 (it is added to the reward), got {value!r}")
    return float(value)


def _check_room_types(value: object) -> tuple[str, ...]:
    """A non-empty tuple (or list) of ALFRED room types."""
    if not isinstance(value, (tuple, list)) or not value:
        raise InvalidValueError(f"room_types must be a non-empty tuple of room types from {ROOM_TYPES}, got {value!r}")
    return tuple(check_room_type(room) for room in value)


class AlfredEnv(gymnasium.Env[dict[str, np.ndarray], dict[str, Any]]):
    """ALFRED's egocentric agent in a room generated from the episode's seed.

    Each ``reset`` draws, from ``self.np_random``, a room type out of ``room_types``, a scene
    seed and the agent's start; ``reset(options=...)`` can fix the scene instead (see
    :meth:`reset`). Observation: ``{"rgb": H×W×3 uint8}``. Action:
    ``{"action": index into ACTIONS, "mask": H×W 0/1 array}``; a mask with no object under it
    gives a normal failed step, never an exception.

    Reward coefficients are constructor arguments so ``gymnasium.make(id, step_penalty=-0.01)``
    changes them. ``info`` holds ``scene_id``, ``pose`` (an :class:`~moca_sim.sim.agent.AgentPose`),
    ``last_action``, ``last_action_success``, ``error_message``, ``target`` (the object id an
    interaction chose, or None) and ``failures`` (failed actions so far).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        room_types: tuple[str, ...] = ROOM_TYPES,
        style_split: str = "seen",
        width: int = 300,
        height: int = 300,
        max_failures: int = MAX_FAILURES,
        step_penalty: float = 0.0,
        failure_penalty: float = 0.0,
        render_mode: str | None = None,
    ):
        self.room_types = _check_room_types(room_types)
        self.style_split = check_split(style_split)
        self.width = check_int("width", width, 1, MAX_FRAME)
        self.height = check_int("height", height, 1, MAX_FRAME)
        self.max_failures = check_int("max_failures", max_failures, 1)
        self.step_penalty = _check_penalty("step_penalty", step_penalty)
        self.failure_penalty = _check_penalty("failure_penalty", failure_penalty)
        if render_mode is not None:
            check_choice("render mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.observation_space = spaces.Dict({"rgb": spaces.Box(0, 255, (self.height, self.width, 3), np.uint8)})
        self.action_space = spaces.Dict(
            {"action": spaces.Discrete(len(ACTIONS)), "mask": spaces.MultiBinary([self.height, self.width])}
        )
        self.sim = Simulator(SimConfig(width=self.width, height=self.height))
        self.failures = 0
        self._event: Event | None = None
        self._done = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; ``seed`` (re)seeds ``self.np_random``, which picks scene and start.

        ``options`` may hold ``{"scene": SceneSpec}`` or ``{"room_type": ..., "scene_seed": ...}``
        (either key alone; the other is drawn). The agent's start is drawn either way, and the
        same draws are made whatever the options, so a seed always gives the same start seed.
        """
        super().reset(seed=seed)
        spec, agent_seed = self._choose_scene(options or {})
        self._event = self.sim.reset(spec, seed=agent_seed)
        self.failures = 0
        self._done = False
        return self._observation(), self._info()

    def _choose_scene(self, options: Mapping[str, Any]) -> tuple[SceneSpec, int]:
        """The episode's scene and the agent's start seed, from ``self.np_random`` and ``options``."""
        for key in options:
            check_choice("reset option", key, RESET_OPTIONS)
        rng = self.np_random
        room_type = self.room_types[int(rng.integers(len(self.room_types)))]
        scene_seed = int(rng.integers(SEED_BOUND))
        agent_seed = int(rng.integers(SEED_BOUND))
        if "scene" in options:
            if "room_type" in options or "scene_seed" in options:
                raise InvalidValueError("reset options: give either 'scene' or 'room_type'/'scene_seed', not both")
            spec = options["scene"]
            if not isinstance(spec, SceneSpec):
                raise InvalidValueError(f"reset option 'scene' must be a SceneSpec, got {type(spec).__name__}")
            return spec, agent_seed
        room_type = check_room_type(options.get("room_type", room_type))
        return generate_scene(room_type, options.get("scene_seed", scene_seed), self.style_split), agent_seed

    def step(self, action: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply one action; returns ``(observation, reward, terminated, truncated, info)``."""
        if self._event is None:
            raise MocaSimError("call reset() before step()")
        if self._done:
            raise EpisodeFinishedError("the episode has ended (Stop or the failure limit); call reset() first")
        name, mask = self._decode(action)
        self._event = self.sim.step(name, mask=mask) if name in INTERACTION else self.sim.step(name)
        failed = not self._event.last_action_success
        self.failures += failed
        terminated = name == STOP
        truncated = self.failures >= self.max_failures
        self._done = terminated or truncated
        reward = self.step_penalty + self.failure_penalty * failed
        return self._observation(), reward, terminated, truncated, self._info()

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

    def _observation(self) -> dict[str, np.ndarray]:
        return {"rgb": self._event.rgb.copy()}

    def _info(self) -> dict[str, Any]:
        event = self._event
        return {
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
