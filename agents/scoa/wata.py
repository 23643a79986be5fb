"""WaTA, what to ask (SCoA eqs. 4–6): question features, question scores from language and vision, answer scores
from the oracle's view of the next optimal step, and the KL distillation of one into the other.

Shapes: ``D`` (B, N, d_l) the candidates' question features (:class:`TextEncoder` over each question's words),
``valid`` (B, N) which of the N slots hold a candidate (a view shows a varying number of things), ``t`` (B, d_w)
the target embedding, ``X`` and ``X_opt`` (B, P, d_f) the patch features of the current view and of the view
after the oracle's next optimal action. Every softmax runs over the valid slots only.

The paper trains ``W^a`` only through eq. 6, which alone would let both scores settle on anything equal. Here
the answer score is also taught what the oracle would confirm (:func:`confirm_loss`: the cross-entropy of
``α^A`` against the candidates whose direction begins a shortest path to the goal), and eq. 6 distils that
teacher (detached) into the question score, which then stands for the oracle when it is gone.

Eq. 5 here also reads the oracle's next optimal action ``a*`` beside its view: ``α^A = σ(D (Σ_i x^opt_i W^a +
e(a*))^T)``. The view after a turn does not say which way the turn went, and the target's four questions differ
only in their direction, so from the view alone the answer score could not learn what the oracle confirms. In the
cpu run without ``e(a*)``, at update 269, the answer score's top candidate was one the oracle confirms at 3 % of
139 teacher-walked train steps, where 47 % of the candidates were confirmed; with it, at update 110 of the next
run, at 93 %.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from moca_sim.errors import InvalidValueError

_FLOOR = 1e-8


def masked_softmax(scores: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Softmax over the last axis among ``valid`` slots (0 elsewhere); a row with no valid slot is an error."""
    if not bool(valid.any(-1).all()):
        raise InvalidValueError("every row needs at least one valid question candidate")
    return F.softmax(scores.masked_fill(~valid, float("-inf")), dim=-1)


class TextEncoder(nn.Module):
    """Word embedding and a one-layer LSTM (the paper's question encoder): token ids (B, L), 0-padded, to the
    LSTM's hidden state after the last real token (B, d_l)."""

    def __init__(self, embed: nn.Embedding, dim: int):
        super().__init__()
        self.embed = embed
        self.lstm = nn.LSTM(embed.embedding_dim, dim, batch_first=True)

    def forward(self, ids: torch.Tensor) -> torch.Tensor:
        lengths = (ids != 0).sum(-1).clamp_min(1)
        out, _ = self.lstm(self.embed(ids.long()))
        return out[torch.arange(ids.shape[0]), lengths - 1]


class WaTA(nn.Module):
    """The what-to-ask policy π_κ: ``W^l`` (d_w → d_l), ``W^v`` and ``W^a`` (d_f → d_l), and ``e``, an embedding
    (d_l) of each of the ``n_actions`` actions the oracle's next optimal step can be."""

    def __init__(self, word_dim: int, frame_dim: int, question_dim: int, n_actions: int):
        super().__init__()
        self.w_l = nn.Linear(word_dim, question_dim, bias=False)
        self.w_v = nn.Linear(frame_dim, question_dim, bias=False)
        self.w_a = nn.Linear(frame_dim, question_dim, bias=False)
        self.optimal_action = nn.Embedding(n_actions, question_dim)

    def question_scores(self, d: torch.Tensor, valid: torch.Tensor, target: torch.Tensor, x: torch.Tensor
                        ) -> torch.Tensor:
        """Eq. 4: ``α^Q = σ(σ(D (t W^l)^T) + σ(Σ_i D (x_i W^v)^T))`` (B, N)."""
        language = masked_softmax((d @ self.w_l(target).unsqueeze(-1)).squeeze(-1), valid)
        vision = masked_softmax((d @ self.w_v(x).sum(1).unsqueeze(-1)).squeeze(-1), valid)
        return masked_softmax(language + vision, valid)

    def answer_scores(self, d: torch.Tensor, valid: torch.Tensor, x_opt: torch.Tensor, action: torch.Tensor
                      ) -> torch.Tensor:
        """Eq. 5 with the oracle's next optimal ``action`` (B,) beside its view (see the module doc):
        ``α^A = σ(D (Σ_i x^opt_i W^a + e(a*))^T)`` (B, N)."""
        key = self.w_a(x_opt).sum(1) + self.optimal_action(action.long())
        return masked_softmax((d @ key.unsqueeze(-1)).squeeze(-1), valid)


def wata_kl(alpha_q: torch.Tensor, alpha_a: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Eq. 6: ``E_{α^Q}[log α^Q] − E_{α^Q}[log α^A]`` = KL(α^Q ‖ α^A) over the valid slots, averaged over the batch;
    the answer score is the teacher (no gradient reaches it)."""
    teacher = alpha_a.detach()
    terms = alpha_q * (alpha_q.clamp_min(_FLOOR).log() - teacher.clamp_min(_FLOOR).log())
    return terms.masked_fill(~valid, 0.0).sum(-1).mean()


def confirm_loss(alpha_a: torch.Tensor, confirmed: torch.Tensor, valid: torch.Tensor) -> torch.Tensor | None:
    """The answer score's target: ``-Σ_i c_i log α^A_i / Σ_i c_i`` with ``c`` (B, N) the candidates the oracle
    confirms, averaged over the rows that have one; None if no row has."""
    c = (confirmed & valid).float()
    rows = c.sum(-1) > 0
    if not bool(rows.any()):
        return None
    ce = -(c * alpha_a.clamp_min(_FLOOR).log()).sum(-1) / c.sum(-1).clamp_min(1.0)
    return ce[rows].mean()


def best_question(alpha_q: torch.Tensor) -> torch.Tensor:
    """Eq. 7's ``i = argmax_i α^Q_{t,i}`` (B,)."""
    return alpha_q.argmax(-1)
