"""WeTA, whether to ask (SCoA eqs. 1–3): an MLP on the agent's state, a Gumbel-softmax over {ask, don't ask},
and the entropy pseudo-label that supervises it.

Index 0 of the two-way decision ``b_t`` is *ask* and index 1 *don't ask*, as in the paper: eq. 7 adds the
question with weight ``b_{t,0}``, and eq. 2's label ``one_hot([H(p) < ε])`` is 1 (don't ask) when the action
distribution is sure of itself and 0 (ask) when it is close to uniform. The entropy is normalised by
``log |A|`` so that ε lies in [0, 1] whatever the number of actions (the paper's ε ∈ [0, 1]).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from moca_sim.errors import InvalidValueError

#: The two choices of ``b_t``: index 0 asks, index 1 does not.
ASK, NO_ASK = 0, 1


def gumbel_softmax(logits: torch.Tensor, tau: float, generator: torch.Generator | None, hard: bool = True
                   ) -> torch.Tensor:
    """Eq. 1's GS: ``softmax((logits + g) / tau)`` with Gumbel noise ``g`` drawn from ``generator`` (None: no
    noise, the greedy decision). ``hard``: the forward value is the one-hot argmax and the gradient that of the
    soft sample (straight-through)."""
    if not tau > 0:
        raise InvalidValueError(f"the Gumbel-softmax temperature must be > 0, got {tau!r}")
    if generator is not None:
        u = torch.rand(logits.shape, generator=generator).clamp(1e-10, 1 - 1e-10)
        logits = logits - torch.log(-torch.log(u))
    soft = F.softmax(logits / tau, dim=-1)
    if not hard:
        return soft
    one_hot = F.one_hot(soft.argmax(-1), soft.shape[-1]).to(soft.dtype)
    return one_hot - soft.detach() + soft


def normalised_entropy(probs: torch.Tensor) -> torch.Tensor:
    """``H(p) / log |A|`` of distributions over the last axis, in [0, 1] (1: uniform)."""
    n = probs.shape[-1]
    if n < 2:
        raise InvalidValueError(f"an entropy needs at least 2 actions, got {n}")
    return -(probs * probs.clamp_min(1e-12).log()).sum(-1) / math.log(n)


def pseudo_label(entropies: torch.Tensor, epsilon: float) -> torch.Tensor:
    """Eq. 2: the class index of ``one_hot([H(p) < ε])`` of the action distributions' normalised entropies
    ``entropies`` (:func:`normalised_entropy`): :data:`NO_ASK` (1) where it is below ``epsilon``, :data:`ASK` (0)
    where it is not. No gradient flows through it."""
    if not 0.0 <= epsilon <= 1.0:
        raise InvalidValueError(f"the entropy threshold epsilon must be in [0, 1], got {epsilon!r}")
    return (entropies.detach() < epsilon).long()


def relative_label(entropies: torch.Tensor, share: float) -> torch.Tensor:
    """Eq. 2's label relative to the episode: :data:`ASK` at the ``round(share · T)`` of its ``T`` steps whose
    normalised entropies ``entropies`` (T,) are highest (the earlier of equals first), :data:`NO_ASK` elsewhere:
    "uncertain" measured against the policy's own entropy in that episode rather than a fixed ``ε``, which a
    policy's entropy drifts past as it trains (see :class:`agents.scoa.config.ScoaConfig`)."""
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
        raise InvalidValueError(f"the asking share must be a number in [0, 1], got {share!r}")
    order = torch.sort(-entropies.detach().reshape(-1), stable=True).indices
    label = torch.full((order.numel(),), NO_ASK, dtype=torch.long)
    label[order[:round(share * order.numel())]] = ASK
    return label


def weta_loss(logits: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
    """Eq. 3: ``-E_y[log b]``, the cross-entropy of the gate's logits (…, 2) against the pseudo-labels (…)."""
    return F.cross_entropy(logits.reshape(-1, 2), label.reshape(-1))


class WeTA(nn.Module):
    """The whether-to-ask policy π_φ: ``MLP(h_t)`` to two logits (ask, don't ask)."""

    def __init__(self, hidden: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 2))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        """The gate's logits (N, 2) of states (N, hidden)."""
        return self.mlp(h)
