"""Seed 002's explaining controller: the navigation policy's choices weighed by the speaker.

At each step, for every candidate action (the moves and ``Stop``), the controller scores the trajectory so far
with that action appended by how well the speaker's likelihood of the *given* instruction matches it
(:meth:`~agents.speaker.model.Speaker.log_likelihood`, per word), plus the policy's own log-probability of the
action, and takes the best (``speaker_weight`` weighs the two). The partial path's speaker input at step t is
the frames seen so far with the actions taken from them, so a candidate needs no look-ahead rendering. Each
step's explanation (``explanations``): the given instruction, the instruction the speaker writes for the path
so far with the chosen action (the controller's account of what it did), and every candidate's scores.
"""

from __future__ import annotations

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
