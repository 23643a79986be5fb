"""The agent protocol: what an outside agent implements to be evaluated, and how agents are named.

An agent sees what an ALFRED agent sees and nothing else: at the start of an episode the goal
statement and the step-by-step instructions (:class:`EpisodeStart`); at every step the egocentric
RGB frame and whether its last action succeeded (:class:`Observation`). It answers with an
action name and, for an interaction, a boolean mask over the frame (:class:`AgentAction`); the
simulator picks the object under the mask by ALFRED's rule. ``Stop`` ends the episode.

Agents are named on the command line by the names installed packages register in the entry-point
group ``moca_sim.agents`` (:mod:`moca_sim.plugins`): the reference ones are ``random``, ``expert``
(the floor and the ceiling), ``moca``, ``moca-random-instance``, ``moca-no-obstruction`` and
``seq2seq`` (trained policies, which need a ``--checkpoint``), and ``moca-oracle-masks`` and
``seq2seq-oracle-masks`` (the same policies with ground-truth instance masks, see
:class:`Observation`). An agent not registered anywhere can
be named as ``package.module:factory``. A factory is called as ``factory(seed=..., data=...)``,
plus ``checkpoint=...`` when one is given.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from moca_sim import plugins
from moca_sim.errors import InvalidValueError


@dataclass(frozen=True)
class EpisodeStart:
    """What an agent is told before its first step.

    ``trial`` is the trial's folder (an agent may read its language from there too; the built-in
    expert-replay baseline reads the expert's actions, which is why it is the ceiling, not an
    agent); ``subgoal`` is the instruction an agent starts at (0, or k in subgoal evaluation,
    after the expert has done the ones before, see :meth:`Agent.observe_expert`).
    """

    task_id: str
    goal: str
    instructions: tuple[str, ...]
    frame_size: tuple[int, int]
    trial: Path
    split: str
    subgoal: int = 0


@dataclass(frozen=True)
class Observation:
    """One step's view: the RGB frame (H, W, 3 uint8), the step count, and the last action's outcome.

    ``instances`` and ``instance_classes`` are a ground-truth view that an ALFRED agent does not
    get: they are filled only for an agent that declares ``wants_ground_truth = True`` (a class or
    instance attribute, see :func:`wants_ground_truth`), such as the oracle-perception agents that
    separate a policy's errors from its perception's, and are ``None`` for every other agent, which
    then pays nothing for them. ``instances`` is the frame's instance segmentation (H, W int32,
    read-only): −1 where no object is seen (walls, floor, nothing), else an index into the scene's
    objects; ``instance_classes[k]`` is the ALFRED class name of object ``k`` (a sliced piece's is
    its sliced class, e.g. ``AppleSliced``, as :data:`~moca_sim.data.datasets.CLASS_VOCAB` names it).
    """

    rgb: np.ndarray
    step: int
    last_action: str | None = None
    last_action_success: bool = True
    error_message: str = ""
    instances: np.ndarray | None = None
    instance_classes: tuple[str, ...] | None = None


def wants_ground_truth(agent: object) -> bool:
    """Whether ``agent`` asks for the ground-truth view of :class:`Observation` (its attribute
    ``wants_ground_truth`` is true; an agent without it gets none)."""
    return bool(getattr(agent, "wants_ground_truth", False))


@dataclass(frozen=True)
class AgentAction:
    """An action name (ALFRED's or an alias) and, for an interaction, a boolean mask over the frame.

    ``note`` is the agent's own word on the step (e.g. the class it predicted); episode records
    keep it and ``moca-sim viz`` draws it.
    """

    action: str
    mask: np.ndarray | None = None
    note: str = ""


@runtime_checkable
class Agent(Protocol):
    """An agent the harness can drive. ``observe_expert`` is optional: in subgoal evaluation it is
    called for each expert step before the agent takes over, so that a recurrent agent can follow."""

    def reset(self, start: EpisodeStart) -> None: ...

    def act(self, observation: Observation) -> AgentAction: ...


def agent_names() -> list[str]:
    """The names of the installed agents (entry points of the group ``moca_sim.agents``)."""
    return list(plugins.installed(plugins.AGENTS))


def load_agent(name: str, seed: int = 0, data: str | Path | None = None, checkpoint: str | Path | None = None) -> Agent:
    """The agent called ``name``: an installed one (:func:`agent_names`) or ``package.module:factory``.

    A ``checkpoint`` (trained agents need one) is passed to the factory as ``checkpoint=``; an agent
    whose factory takes none is refused one.
    """
    module_name, sep, attr = name.partition(":")
    if sep:
        try:
            factory = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError, ValueError) as e:
            raise InvalidValueError(f"agent {name!r}: cannot load {name} ({e})") from e
    else:
        factory = plugins.load(plugins.AGENTS, name, "agent", "or name one as 'package.module:factory'")
    kwargs = {"seed": seed, "data": None if data is None else Path(data)}
    if checkpoint is not None:
        if "checkpoint" not in inspect.signature(factory).parameters:
            raise InvalidValueError(f"agent {name!r} takes no checkpoint; drop --checkpoint")
        kwargs["checkpoint"] = Path(checkpoint)
    agent = factory(**kwargs)
    if not isinstance(agent, Agent):
        raise InvalidValueError(f"agent {name!r} made a {type(agent).__name__}, which has no reset() and act()")
    return agent
