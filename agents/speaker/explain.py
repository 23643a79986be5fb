"""Seed 002's explaining controller: the navigation policy's choices weighed by the speaker.

At each step, for every candidate action (MoveAhead, RotateLeft, RotateRight and ``Stop`` by default), the
controller scores the trajectory so far with that action appended by how well the speaker's likelihood of the
*given* instruction matches it (:meth:`~agents.speaker.model.Speaker.log_likelihood`, per word), plus the policy's
own log-probability of the action, and takes the best (``speaker_weight`` weighs the two). The partial path's
speaker input at step t is the frames seen so far with the actions taken from them, so a candidate needs no
look-ahead rendering. Each step's explanation (``explanations``): the given instruction, the instruction the
speaker writes for the path so far with the chosen action (the controller's account of what it did), and every
candidate's scores.

:func:`explain_episode` runs it on one episode and writes a :mod:`moca_sim.viz.nav_trace` file with each step's
synthesized instruction and the chosen action's scores (``moca-sim explain``; ``moca-sim viz --nav-trace`` draws it).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from agents.nav.policy import NavPolicy, as_tensors
from agents.speaker.model import Speaker


class ExplainingController:
    """A policy for ``moca_sim.envs.vdn.evaluate`` (``reset(info)``, ``__call__(obs, info) -> action``)."""

    def __init__(self, policy: NavPolicy, speaker: Speaker, vocab, speaker_weight: float = 1.0,
                 candidates: tuple[int, ...] = (0, 1, 2, 5)):
        self.policy, self.speaker, self.vocab = policy.eval(), speaker.eval(), vocab
        self.speaker_weight, self.candidates = float(speaker_weight), tuple(candidates)

    def reset(self, info: dict) -> None:
        self.state = self.policy.core.initial_state(1)
        self.prev = self.policy.config.start
        self.frames: list[np.ndarray] = []
        self.actions: list[int] = []
        self.explanations: list[dict] = []

    @torch.no_grad()
    def __call__(self, obs: dict, info: dict) -> int:
        o = as_tensors(obs)
        core = self.policy.core
        keys, mask = core.tokens(o["instruction"], o["dialog"])
        feature, self.state = core.step(core.frames(o["rgb"]), torch.tensor([self.prev]), keys, mask, self.state)
        policy_logp = torch.log_softmax(self.policy.action_head(feature), -1)[0]
        self.frames.append(obs["rgb"])
        words = torch.as_tensor(np.asarray(obs["instruction"]))[None]
        n = len(self.candidates)
        rgb = torch.as_tensor(np.stack(self.frames))[None].expand(n, -1, -1, -1, -1)
        actions = torch.tensor([self.actions + [a] for a in self.candidates])
        valid = torch.ones(actions.shape)
        speaker_logp = self.speaker.log_likelihood(rgb, actions, valid, words.expand(n, -1))
        speaker_logp = speaker_logp / max(int((words != 0).sum()) + 1, 1)
        scores = policy_logp[list(self.candidates)] + self.speaker_weight * speaker_logp
        best = int(scores.argmax())
        action = self.candidates[best]
        self.actions.append(action)
        written = self.speaker.generate(rgb[best:best + 1], actions[best:best + 1], valid[best:best + 1])[0]
        self.explanations.append({
            "step": len(self.actions) - 1, "action": action, "given": info.get("instruction", ""),
            "synthesized": " ".join(self.vocab.decode(written)),
            "scores": {int(a): {"policy": float(policy_logp[a]), "speaker": float(s)}
                       for a, s in zip(self.candidates, speaker_logp)}})
        self.prev = action
        return action


def explain_episode(env, policy: NavPolicy, speaker: Speaker, index: int, path: str | os.PathLike, seed: int = 0,
                    speaker_weight: float = 1.0) -> tuple[Path, dict]:
    """Episode ``index`` of ``seed`` of ``env`` (MocaSim/VDN-v0, possibly wrapped) walked by an
    :class:`ExplainingController`, written as a navigation trace at ``path``: each step's action, the speaker's
    instruction for the path up to and with it (``synthesized``) and the chosen action's ``scores`` (``policy``
    and ``speaker`` log-probabilities); the trace's path and the episode's metrics."""
    from moca_sim.envs.vdn import MOVES, check_int
    from moca_sim.viz.nav_trace import write_nav_trace

    controller = ExplainingController(policy, speaker, env.unwrapped.vocab, speaker_weight)
    obs, info = env.reset(seed=int(seed), options={"episode_index": check_int("episode", index, 0)})
    controller.reset(info)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(controller(obs, info))
        done = terminated or truncated
    steps = [{"action": MOVES[e["action"]], "synthesized": e["synthesized"], "scores": e["scores"][e["action"]]}
             for e in controller.explanations]
    base = env.unwrapped
    trace = write_nav_trace(path, base.sim.spec, base.episode, (base.width, base.height), base.instruction, steps)
    return trace, info["metrics"]
