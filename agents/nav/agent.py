"""A trained navigation checkpoint as a policy of ``moca_sim.envs.vdn.evaluate`` (``policy(obs, info)`` with
``reset(info)``), whichever trainer wrote it.

Every navigation checkpoint holds the policy as a :class:`~agents.nav.policy.NavPolicy` state dict, its
config, and its ``kind``: ``nav-il`` (Seq2Seq imitation, run recurrently: the LSTM state over the whole
episode, as it was trained) or ``nav-a2c`` / ``nav-trpo`` (run as they were trained: from a zero state
over the last ``window`` steps, :class:`~agents.nav.policy.History`). Actions are the argmax; with
``obstruction`` the argmax passes through MOCA's obstruction detection
(:class:`~agents.moca.obstruction.ObstructionDetector`: a ``MoveAhead`` repeated on an unchanged view becomes the
likelier rotation). The policy does not see whether a move was blocked, and after a blocked ``MoveAhead`` its
input can be what it was, so without it a greedy walk can stay against a wall to the episode's end.
"""

from __future__ import annotations

from pathlib import Path

import torch

from agents import runs
from agents.moca.obstruction import ObstructionDetector
from agents.nav.policy import History, NavPolicy, NavPolicyConfig, as_tensors

#: The kinds of navigation checkpoints: imitation, then the RL trainers'.
IL_KIND = "nav-il"
RL_KINDS = ("nav-a2c", "nav-trpo")
KINDS = (IL_KIND, *RL_KINDS)


def policy_from_checkpoint(ckpt: dict) -> NavPolicy:
    """The :class:`NavPolicy` of a checkpoint dict (eval mode)."""
    policy = NavPolicy(NavPolicyConfig(**ckpt["policy"]))
    policy.load_state_dict(ckpt["model"])
    return policy.eval()


def load_policy(path: str | Path, kinds: str | tuple[str, ...] = KINDS) -> tuple[NavPolicy, dict]:
    """The policy of a navigation checkpoint and the checkpoint; a checkpoint of another agent (or of
    another kind than ``kinds``) is an error naming both kinds."""
    ckpt = runs.read_checkpoint(path, kinds)
    return policy_from_checkpoint(ckpt), ckpt


class GreedyAction:
    """A navigation policy's greedy choice: the argmax of a step's logits (``1 × n``, over the environment's
    actions: the moves, then any ``Ask``), through obstruction detection when ``obstruction`` (call
    :meth:`reset` at an episode's start)."""

    def __init__(self, obstruction: bool):
        from moca_sim.envs.vdn import MOVES

        self.detector = ObstructionDetector() if obstruction else None
        self.names, self.moves = MOVES, {name: k for k, name in enumerate(MOVES)}

    def reset(self) -> None:
        if self.detector is not None:
            self.detector.reset()

    def __call__(self, logits: torch.Tensor, rgb) -> int:
        action = int(logits.argmax(-1))
        if self.detector is not None:
            n = len(self.names)
            if action < n:  # a move (an Ask leaves the view as it is, and is kept)
                action = self.moves[self.detector.restrict(logits[0, :n], self.moves, rgb)]
            self.detector.update(rgb, self.names[action] if action < n else "Ask")
        return action


class RecurrentAgent:
    """The policy stepped through the episode with its LSTM state (how imitation trains it)."""

    def __init__(self, policy: NavPolicy, obstruction: bool = False):
        self.policy = policy.eval()
        self.greedy = GreedyAction(obstruction)

    def reset(self, info: dict) -> None:
        self.state = self.policy.core.initial_state(1)
        self.prev = self.policy.config.start
        self.greedy.reset()

    @torch.no_grad()
    def __call__(self, obs: dict, info: dict) -> int:
        o = as_tensors(obs)
        core = self.policy.core
        keys, mask = core.tokens(o["instruction"], o["dialog"])
        feature, self.state = core.step(core.frames(o["rgb"]), torch.tensor([self.prev]), keys, mask, self.state)
        self.prev = self.greedy(self.policy.action_head(feature), obs["rgb"])
        return self.prev


class WindowAgent:
    """The policy run over the last ``window`` steps from a zero state (how the RL trainers train it)."""

    def __init__(self, policy: NavPolicy, obstruction: bool = False):
        self.policy = policy.eval()
        self.history = History(policy.config.window, policy.config.n_actions)
        self.prev: int | None = None
        self.greedy = GreedyAction(obstruction)

    def reset(self, info: dict) -> None:
        self.prev = None
        self.greedy.reset()

    @torch.no_grad()
    def __call__(self, obs: dict, info: dict) -> int:
        window = self.history.reset(obs) if self.prev is None else self.history.push(self.prev, obs)
        self.prev = self.greedy(self.policy.window_logits(as_tensors(window)), obs["rgb"])
        return self.prev


def agent_for(path: str | Path, obstruction: bool = False) -> RecurrentAgent | WindowAgent:
    """The evaluation policy of a navigation checkpoint, run as its trainer ran it (``obstruction``: its greedy
    actions through obstruction detection)."""
    policy, ckpt = load_policy(path)
    return (RecurrentAgent if ckpt["kind"] == IL_KIND else WindowAgent)(policy, obstruction)
