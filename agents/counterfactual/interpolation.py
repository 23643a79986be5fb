"""Counterfactual observations (seed 003, Parvaneh et al. 2020): interpolation, its prior, the minimal intervention.

A counterfactual observation replaces each visual feature ``z_t`` of a trajectory by
``z_u = u ⊙ z_t + (1 − u) ⊙ z'_t`` (eq. 9), ``z'`` the features of a trajectory in another training
environment (the shorter one repeats its last feature), ``u ∈ [0, 1]^d`` one exogenous vector per trajectory
(``d`` the feature size). Its prior is Beta(0.75, 0.75) per element (:func:`draw_prior`); the counterfactual
used for training is the *minimal intervention that changes the action* (eq. 11): starting from a prior draw,
``iterations`` steps of gradient ascent (rate ``lr``) on

    ‖u‖ − γ Σ_t log p(a_t | s̃_t)

keep ``u`` near 1 (a small edit) while pushing the policy off the factual actions ``a_t``, ``u`` clipped to
[0, 1] after each step. The paper's settings: 5 iterations, rate 0.1, γ = 0.1 (:data:`PAPER`). Eq. 11's
speaker term ``log p(c | τ̃)`` is left out here: the interpolation lives in the navigation policy's own frame
features, which the speaker (:mod:`agents.speaker`, reading pixels with its own encoder) cannot read, so the
instruction's likelihood of an interpolated trajectory is not defined; the paper drops the term likewise for
its EQA experiments.

:func:`minimal_intervention` takes the policy as a function from features (B, T, d) to action logits (B, T, A)
(:func:`nav_logits` makes one from a :class:`~agents.nav.policy.NavPolicy`), so it is tested on a toy policy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from agents.nav.policy import NavPolicy
from moca_sim.errors import InvalidValueError


@dataclass(frozen=True)
class InterventionConfig:
    """Eq. 11's settings: the Beta prior's two concentrations, the ascent's ``iterations`` and rate ``lr``, and
    ``gamma``, the weight of the term that fools the policy."""

    prior: tuple[float, float] = (0.75, 0.75)
    iterations: int = 5
    lr: float = 0.1
    gamma: float = 0.1

    def __post_init__(self) -> None:
        if min(self.prior) <= 0 or self.iterations < 0 or self.lr < 0 or self.gamma < 0:
            raise InvalidValueError(f"intervention settings must be positive (prior) and non-negative, got {self}")


#: The paper's settings (section 4).
PAPER = InterventionConfig()


def draw_prior(shape: tuple[int, ...], rng: np.random.Generator,
               concentration: tuple[float, float] = PAPER.prior) -> torch.Tensor:
    """``u`` drawn from the prior: independent Beta(a, b) elements of ``shape`` from ``rng`` (float32)."""
    a, b = concentration
    return torch.as_tensor(rng.beta(a, b, size=shape), dtype=torch.float32)


def align(z_prime: torch.Tensor, valid_prime: torch.Tensor, length: int) -> torch.Tensor:
    """``z'`` (B, T', d) with its valid steps (B, T') brought to ``length`` steps, each trajectory's last valid
    feature repeated past its end (the paper's rule for a shorter second trajectory)."""
    b, _, d = z_prime.shape
    last = valid_prime.sum(1).long().clamp_min(1) - 1  # (B,)
    index = torch.minimum(torch.arange(length).unsqueeze(0).expand(b, length), last.unsqueeze(1))
    return torch.gather(z_prime, 1, index.unsqueeze(2).expand(b, length, d))


def interpolate(z: torch.Tensor, z_prime: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Eq. 9: ``u ⊙ z + (1 − u) ⊙ z'`` for features (B, T, d) and one ``u`` (B, d) per trajectory."""
    u = u.unsqueeze(1)
    return u * z + (1 - u) * z_prime


def minimal_intervention(logits_of: Callable[[torch.Tensor], torch.Tensor], z: torch.Tensor, z_prime: torch.Tensor,
                         actions: torch.Tensor, valid: torch.Tensor, u0: torch.Tensor,
                         config: InterventionConfig = PAPER) -> torch.Tensor:
    """Eq. 11 by ``config.iterations`` steps of projected gradient ascent from ``u0`` (B, d): the ``u`` whose
    counterfactual ``interpolate(z, z', u)`` stays closest to the factual features while making the policy
    (``logits_of``: features (B, T, d) to logits (B, T, A)) least likely to take the factual ``actions`` (B, T) at
    the ``valid`` steps. ``z`` and ``z'`` are read, not differentiated; the result is detached."""
    z, z_prime = z.detach(), z_prime.detach()
    u = u0.detach().clone().clamp(0.0, 1.0).requires_grad_(True)
    mask = valid.float()
    for _ in range(config.iterations):
        logp = torch.log_softmax(logits_of(interpolate(z, z_prime, u)), -1)
        taken = logp.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)
        objective = u.norm(dim=1) - config.gamma * (taken * mask).sum(1)
        (grad,) = torch.autograd.grad(objective.sum(), u)
        with torch.no_grad():
            u += config.lr * grad
            u.clamp_(0.0, 1.0)
    return u.detach()


def nav_logits(policy: NavPolicy, batch: dict) -> Callable[[torch.Tensor], torch.Tensor]:
    """The function from frame features (B, T, frame_dim) to the policy's action logits (B, T, n_actions) over a
    batch's steps (its previous actions, instruction and dialog, as :meth:`NavPolicy.unroll` reads them)."""
    return lambda frames: policy.action_head(sequence_from_frames(policy.core, frames, batch))


def sequence_from_frames(core, frames: torch.Tensor, batch: dict) -> torch.Tensor:
    """:meth:`NavCore.sequence`'s features (B, T, hidden), from given frame features instead of the frames."""
    b, t = batch["prev_action"].shape
    dialog = batch["dialog"]
    if dialog.dim() == 2:
        dialog = dialog.unsqueeze(1).expand(b, t, dialog.shape[-1])
    same = bool((dialog == dialog[:, :1]).all())
    if same:
        keys, mask = core.tokens(batch["instruction"], dialog[:, 0])
    else:
        keys, mask = core.tokens(batch["instruction"].repeat_interleave(t, 0), dialog.reshape(b * t, -1))
        keys, mask = keys.reshape(b, t, *keys.shape[1:]), mask.reshape(b, t, -1)
    state = core.initial_state(b)
    out = []
    for i in range(t):
        k, m = (keys, mask) if same else (keys[:, i], mask[:, i])
        feature, state = core.step(frames[:, i], batch["prev_action"][:, i], k, m, state, batch["valid"][:, i])
        out.append(feature)
    return torch.stack(out, 1)


def frame_features(policy: NavPolicy, rgb: torch.Tensor) -> torch.Tensor:
    """The policy's frame features (B, T, frame_dim) of frames (B, T, H, W, 3)."""
    b, t = rgb.shape[:2]
    return policy.core.frames(rgb.reshape(b * t, *rgb.shape[2:])).reshape(b, t, -1)
