"""SCoA's network: the target embedding, the view's patch features, WeTA and WaTA, the question-and-answer state
update (eq. 7), the attention–LSTM and the action head (eq. 8), and the critic.

One navigation step from the state ``(h, c)`` of the previous one (``h_0`` is the target feature, as in the paper):

1. the frame's ``P`` patch features ``X_t``: the detector's backbone features pooled to a ``patches`` grid
   (:class:`~agents.scoa.candidates.DetectorViews`: a frozen encoder pretrained on this world's frames, as the
   paper's are a pretrained ResNet-152's), with a learned position embedding per patch added before the
   projection's ReLU (after it, eqs. 4 and 5's sums over the patches would add every position's embedding alike
   and keep nothing of where in the view a thing is), projected to ``d_f``;
   the candidates' question features ``D_t`` (:class:`~agents.scoa.wata.TextEncoder`);
2. WeTA's gate logits on ``h`` (eq. 1) and WaTA's question scores ``α^Q`` (eq. 4), the best question ``i``;
3. eq. 7: ``h ← h + b_{t,0} · [d_i; s_i] W^d``, ``s_i`` the answer embedding: ``s(Yes.)`` or ``s(No.)`` through
   the question encoder as the oracle confirms the question or not, or the self-answer, their mixture by the
   question score (:meth:`ScoaPolicy.answer_embedding`, :meth:`ScoaPolicy.self_answer`);
4. attention of ``h`` over ``X_t``, ``(h, c) ← LSTM([X̃_t; a_{t-1}], (h, c))``;
5. eq. 8: ``p^a = σ(Z W^p h)``, ``Z`` a learned key per action (the five moves and ``Stop``: the viewpoints of
   this world are its actions), and the critic's ``V(h)``.

:meth:`ScoaPolicy.advance` runs 4–5 from any state, so the same step also gives the action distribution the
agent would have had without asking (the entropy pseudo-label's and the model-confusion gate's input).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from agents.scoa.wata import TextEncoder, WaTA
from agents.scoa.weta import WeTA
from moca_sim.errors import InvalidValueError

#: The self-answer's two ends: what a confirmed and an unconfirmed yes/no question would be answered.
YES, NO = "Yes.", "No."


@dataclass(frozen=True)
class ScoaPolicyConfig:
    """The network's sizes: ``vocab_size`` (the environment's), ``n_actions`` (moves and ``Stop``), word embedding
    ``d_w``, state ``d_i`` (``hidden``), patch feature ``d_f``, question feature ``d_l``, the view features' size
    ``feature_channels`` (the detector backbone's), the ``patches`` grid (rows, columns), the previous-action
    embedding, the candidate slots ``candidates`` (N) and the Gumbel-softmax temperature ``tau``; ``yes_ids`` and
    ``no_ids`` are the token ids of :data:`YES` and :data:`NO` in the environment's vocabulary (the self-answer's
    ends: :func:`agents.scoa.config.policy_config`)."""

    vocab_size: int = 512
    n_actions: int = 6
    word_dim: int = 32
    hidden: int = 64
    frame_dim: int = 64
    question_dim: int = 64
    feature_channels: int = 256
    patches: tuple[int, int] = (2, 3)
    action_dim: int = 16
    candidates: int = 12
    tau: float = 1.0
    yes_ids: tuple[int, ...] = ()
    no_ids: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "patches", tuple(int(c) for c in self.patches))
        object.__setattr__(self, "yes_ids", tuple(int(i) for i in self.yes_ids))
        object.__setattr__(self, "no_ids", tuple(int(i) for i in self.no_ids))
        for name in ("vocab_size", "n_actions", "word_dim", "hidden", "frame_dim", "question_dim", "feature_channels",
                     "action_dim", "candidates"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidValueError(f"SCoA policy {name} must be an integer >= 1, got {value!r}")
        if not self.tau > 0:
            raise InvalidValueError(f"SCoA policy tau must be > 0, got {self.tau!r}")

    def to_dict(self) -> dict:
        return asdict(self) | {k: list(getattr(self, k)) for k in ("patches", "yes_ids", "no_ids")}


def yes_probability(score, n_valid: int):
    """The self-answer's probability of yes from the chosen question's score ``α`` (a tensor or a float) among
    ``n_valid`` candidates: the score read as odds against a uniform one, ``p = n α / (n α + 1)``."""
    odds = score * n_valid
    return odds / (odds + 1)


class ScoaPolicy(nn.Module):
    """π_θ = {π_φ (WeTA), π_κ (WaTA), π_μ (navigation)} and the critic (see the module doc)."""

    def __init__(self, config: ScoaPolicyConfig):
        super().__init__()
        self.config = c = config
        rows, cols = c.patches
        self.patch = nn.Linear(c.feature_channels, c.frame_dim)
        self.position = nn.Parameter(torch.zeros(rows * cols, c.frame_dim))
        self.embed = nn.Embedding(c.vocab_size, c.word_dim, padding_idx=0)
        self.text = TextEncoder(self.embed, c.question_dim)
        self.target_state = nn.Linear(c.word_dim, c.hidden)
        self.weta = WeTA(c.hidden)
        self.wata = WaTA(c.word_dim, c.frame_dim, c.question_dim, c.n_actions)
        self.w_d = nn.Linear(2 * c.question_dim, c.hidden, bias=False)
        self.query = nn.Linear(c.hidden, c.frame_dim, bias=False)
        self.prev_action = nn.Embedding(c.n_actions + 1, c.action_dim)
        self.lstm = nn.LSTMCell(c.frame_dim + c.action_dim, c.hidden)
        self.w_p = nn.Linear(c.hidden, c.frame_dim, bias=False)
        self.action_keys = nn.Parameter(torch.randn(c.n_actions, c.frame_dim) / c.frame_dim ** 0.5)
        self.value = nn.Linear(c.hidden, 1)
        if not c.yes_ids or not c.no_ids:
            raise InvalidValueError("the SCoA policy needs the token ids of its self-answers (yes_ids, no_ids)")
        length = max(len(c.yes_ids), len(c.no_ids))
        ends = torch.zeros(2, length, dtype=torch.long)
        ends[0, :len(c.yes_ids)] = torch.tensor(c.yes_ids)
        ends[1, :len(c.no_ids)] = torch.tensor(c.no_ids)
        self.register_buffer("answer_ends", ends)

    @property
    def start(self) -> int:
        """The previous-action id before the first action."""
        return self.config.n_actions

    # --- encoders ------------------------------------------------------------------------------
    def target(self, instruction: torch.Tensor) -> torch.Tensor:
        """The target embedding ``t̃_o`` (B, d_w): the mean word embedding of the instruction's tokens (B, L)."""
        ids = instruction.long().clamp(0, self.config.vocab_size - 1)
        words = (ids != 0).float().unsqueeze(-1)
        return (self.embed(ids) * words).sum(1) / words.sum(1).clamp_min(1.0)

    def initial_state(self, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``h_0`` from the target feature (the paper's footnote 2), ``c_0`` zero."""
        h = torch.tanh(self.target_state(target))
        return h, torch.zeros_like(h)

    def patches(self, features: torch.Tensor) -> torch.Tensor:
        """Patch features ``X_t`` (B, P, d_f) of the views' detector features (B, P, feature_channels)."""
        if features.shape[1:] != self.position.shape[:1] + (self.config.feature_channels,):
            raise InvalidValueError(f"view features must be (B, {self.position.shape[0]}, "
                                    f"{self.config.feature_channels}), got {tuple(features.shape)}")
        return torch.relu(self.patch(features) + self.position)

    def questions(self, ids: torch.Tensor) -> torch.Tensor:
        """Question (or answer) features (B, N, d_l) of token ids (B, N, L); an all-pad row encodes to something
        finite, and is masked out by the caller."""
        b, n, length = ids.shape
        return self.text(ids.reshape(b * n, length)).reshape(b, n, -1)

    def answer_embedding(self, yes: torch.Tensor) -> torch.Tensor:
        """The answer embedding (B, d_l) ``p·s(Yes.) + (1 − p)·s(No.)`` of the probabilities of yes ``yes`` (B,):
        1 or 0 for the oracle's confirmation, the question score's reading for a self-answer. The oracle's and
        the self-answer share this basis, so the states SCoA learns from with the oracle are the ones it meets
        answering itself. (The oracle's full text, "No, go left.", would also tell the way, which no self-answer
        can: a policy trained on it turns in place once the oracle is gone.)"""
        ends = self.text(self.answer_ends)
        p = yes.to(ends.dtype).unsqueeze(-1)
        return p * ends[0] + (1 - p) * ends[1]

    def self_answer(self, score: torch.Tensor, n_valid: int) -> torch.Tensor:
        """The self-answer embedding (B, d_l) standing in for the oracle's: :meth:`answer_embedding` of the question
        score read as odds against a uniform score, ``p = n α / (n α + 1)`` (``p`` = ½ when the score is uniform
        over the ``n`` candidates, towards 1 the more it stands out)."""
        return self.answer_embedding(yes_probability(score, n_valid))

    # --- the step ------------------------------------------------------------------------------
    def ask_with(self, h: torch.Tensor, ask: torch.Tensor, question: torch.Tensor, answer: torch.Tensor
                 ) -> torch.Tensor:
        """Eq. 7: ``h + b_{t,0} · [d_i; s_i] W^d`` with ``ask`` (B,) the gate's ``b_{t,0}``."""
        return h + ask.unsqueeze(-1) * self.w_d(torch.cat([question, answer], -1))

    def advance(self, state: tuple[torch.Tensor, torch.Tensor], x: torch.Tensor, prev_action: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Attention over ``X_t``, the LSTM and eq. 8: action logits (B, n_actions), the value (B,) and the state."""
        h, c = state
        attention = (x @ self.query(h).unsqueeze(-1)).squeeze(-1).softmax(-1)
        attended = (attention.unsqueeze(-1) * x).sum(1)
        h, c = self.lstm(torch.cat([attended, self.prev_action(prev_action.long())], -1), (h, c))
        logits = self.w_p(h) @ self.action_keys.T
        return logits, self.value(h).squeeze(-1), (h, c)
