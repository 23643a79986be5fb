"""The gates SCoA is compared with, beside its own learned one: never ask, ask at random at a given rate (SCoA's
measured asking rate), always ask, and the model-confusion gate (ask when the top two action probabilities are
within a margin of each other). The ablations without ``L_WeTA`` or ``L_WaTA`` are training settings
(:class:`~agents.scoa.config.ScoaConfig` ``weta_loss`` / ``wata_loss``), not gates.

A :class:`Gate` is plain data; :meth:`Gate.decide` gives ``b_{t,0}`` of one step as a tensor (the learned gate's
is eq. 1's Gumbel-softmax sample, straight-through; the others' carry no gradient). The random gate draws from
the generator the episode gives it, itself seeded by (gate seed, episode); so does the learned gate's Gumbel noise
outside training (:meth:`Gate.episode_noise`). The learned gate samples at evaluation too, as eq. 1 defines
``b_t``: trained towards asking at the most uncertain 30 % of steps, its ask probability stayed under ½ at every
step of the cpu run's validations (0.15–0.28 on 180 valid_seen steps at update ~280), so its argmax never asked,
and SCoA was the never-ask baseline by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from agents.scoa.weta import ASK, gumbel_softmax
from moca_sim.errors import InvalidValueError, check_choice

#: The gates: SCoA's WeTA, then the baselines.
GATES = ("learned", "never", "always", "random", "confusion")


@dataclass(frozen=True)
class Gate:
    """Whether to ask at a step: ``kind`` (:data:`GATES`), the random gate's ``rate`` and ``seed``, the confusion
    gate's ``margin`` (ask when ``p_1 − p_2 < margin``, the top two action probabilities)."""

    kind: str = "learned"
    rate: float = 0.4
    margin: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        check_choice("gate", self.kind, GATES)
        for name in ("rate", "margin"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
                raise InvalidValueError(f"gate {name} must be a number in [0, 1], got {value!r}")

    def episode_rng(self, episode_index: int) -> np.random.Generator:
        """The random gate's draws in episode ``episode_index``: a pure function of (seed, episode)."""
        return np.random.default_rng((self.seed, int(episode_index), 41))

    def episode_noise(self, episode_index: int) -> torch.Generator:
        """The learned gate's Gumbel noise in episode ``episode_index`` outside training: a pure function of (seed,
        episode)."""
        seed = int(np.random.default_rng((self.seed, int(episode_index), 43)).integers(2 ** 62))
        return torch.Generator().manual_seed(seed)

    def decide(self, gate_logits: torch.Tensor, action_probs: torch.Tensor, tau: float,
               noise: torch.Generator | None, rng: np.random.Generator) -> torch.Tensor:
        """``b_{t,0}`` (B,): 1 to ask, 0 not. ``gate_logits`` (B, 2) are WeTA's, ``action_probs`` (B, A) the action
        distribution without a question, ``noise`` the Gumbel noise's generator (None: the learned gate's argmax)."""
        b = gate_logits.shape[0]
        if self.kind == "learned":
            return gumbel_softmax(gate_logits, tau, noise)[:, ASK]
        if self.kind == "never":
            ask = torch.zeros(b)
        elif self.kind == "always":
            ask = torch.ones(b)
        elif self.kind == "random":
            ask = torch.as_tensor(rng.random(b) < self.rate, dtype=torch.float32)
        else:
            top = action_probs.detach().topk(2, dim=-1).values
            ask = ((top[:, 0] - top[:, 1]) < self.margin).float()
        return ask
