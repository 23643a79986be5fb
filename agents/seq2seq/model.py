"""The Seq2Seq+PM baseline of ALFRED (Shridhar et al. 2020, Sec. 5), as MOCA compares against it (Sec. 2, 4.1).

One encoder reads the goal statement and the step-by-step instructions concatenated; one decoder
does everything, so policy and perception are not decoupled and the mask is class-agnostic:

    x̂_t = attn(enc, h_{t-1}),  u_t = [VisEnc(v_t); x̂_t; a_{t-1}],  h_t = LSTM(u_t, h_{t-1}),
    action logits = FC([h_t; u_t]),  mask logits = deconv([h_t; u_t]),
    subgoal, progress = σ(FC([h_t; u_t])).

As ALFRED's code (``seq2seq_im_mask``, ``vnn.ConvFrameMaskDecoderProgressMonitor``): word and action
embeddings 100, bi-LSTM encoder (hidden 512, outputs 1,024) with a self-attention summary as h_0 and
c_0 = 0, decoder state 1,024, dot-product attention with a linear map of h_{t-1}, the visual encoder
VisEnc (1×1 convolutions 512 → 256 → 64, ReLU, flattened, linear to 2,500), dropout 0.3 on the
visual features and the decoder state, and the mask decoder and loss shared with MOCA's
``object_centric=False`` ablation (:class:`~agents.moca.model.MaskDecoder`, 56×56 logits by
default; ALFRED resizes to the 300×300 frame). Left out or changed: the BatchNorms (the padded steps
of a batch would enter their statistics) and the action head's tying to the action embedding (a
plain linear layer here). Batches are MOCA's (:mod:`agents.moca.model`), ``masks_small`` included
and ``classes`` unused; the loss is :func:`~agents.moca.model.imitation_loss`: action cross entropy,
the mask loss at the interaction steps and 0.2 × each progress monitor's mean squared error.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from agents.moca.loss import LossWeights
from agents.moca.model import (
    WEIGHTS,
    Encoded,
    LanguageEncoder,
    MaskDecoder,
    State,
    StepProduct,
    concat_tokens,
    decode_masks,
    dropout_noise,
    imitation_loss,
    lstm_update,
)


class DotAttention(nn.Module):
    """ALFRED's soft attention (``DotAttn`` on ``h_tm1_fc(h)``): scores e_i · W h_{t-1}, softmax over the real words."""

    def __init__(self, enc_dim: int, query_dim: int):
        super().__init__()
        self.query = nn.Linear(query_dim, enc_dim)

    def forward(self, enc: torch.Tensor, query: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Attended language (B, enc_dim) from ``enc`` (B, L, enc_dim), ``query`` (B, query_dim), ``mask`` (B, L)."""
        scores = torch.einsum("ble,be->bl", enc, self.query(query)).masked_fill(~mask, float("-inf"))
        return torch.einsum("bl,ble->be", scores.softmax(dim=1), enc)


class VisualEncoder(nn.Module):
    """ALFRED's ``ResnetVisualEncoder``: 1×1 convolutions C → 256 → 64 with ReLU, flattened, linear to ``out_dim``."""

    def __init__(self, channels: int = 512, size: int = 7, out_dim: int = 2500):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(channels, 256, kernel_size=1), nn.ReLU(),
            nn.Conv2d(256, 64, kernel_size=1), nn.ReLU(),
            nn.Flatten(), nn.Linear(64 * size * size, out_dim),
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """(B, out_dim) from ``features`` (B, C, size, size)."""
        return self.net(features)


@dataclass(frozen=True)
class Seq2SeqConfig:
    """The baseline's sizes (defaults: ALFRED's). ``hidden`` is the encoder LSTM's size per direction;
    the decoder state has 2 × ``hidden``; ``frame_dim`` is VisEnc's output; ``mask_size`` the mask logits'."""

    vocab_size: int
    n_actions: int
    word_dim: int = 100
    hidden: int = 512
    frame_dim: int = 2500
    visual_channels: int = 512
    visual_size: int = 7
    dropout: float = 0.3
    mask_size: int = 56


@dataclass
class Seq2SeqState:
    """What :meth:`Seq2Seq.step` carries from step to step: the encoded language and the decoder's (h, c)."""

    language: Encoded
    lstm: State


class Seq2Seq(nn.Module):
    """Shridhar et al.'s Seq2Seq+PM. Outputs per step: ``action_logits`` (A), ``mask_logits`` (1, h, w),
    ``subgoal`` and ``progress`` in (0, 1)."""

    def __init__(self, config: Seq2SeqConfig):
        super().__init__()
        self.config = c = config
        hidden = 2 * c.hidden
        self.words = nn.Embedding(c.vocab_size, c.word_dim, padding_idx=0)
        self.actions = nn.Embedding(c.n_actions, c.word_dim)
        self.encoder = LanguageEncoder(c.word_dim, c.hidden)
        self.visual = VisualEncoder(c.visual_channels, c.visual_size, c.frame_dim)
        self.attention = DotAttention(hidden, hidden)
        input_dim = c.frame_dim + hidden + c.word_dim
        self.cell = nn.LSTMCell(input_dim, hidden)
        self.action_head = nn.Linear(hidden + input_dim, c.n_actions)
        self.mask_head = MaskDecoder(hidden + input_dim, c.mask_size)
        self.subgoal_head = nn.Linear(hidden + input_dim, 1)
        self.progress_head = nn.Linear(hidden + input_dim, 1)
        self.dropout = nn.Dropout(c.dropout)

    def start(self, goal: torch.Tensor, instructions: torch.Tensor) -> Seq2SeqState:
        """Encode an episode's goal (B, L) and instructions (B, M), 0-padded, concatenated, once."""
        tokens = concat_tokens(goal, instructions)
        language = self.encoder(self.words(tokens), tokens != 0)
        return Seq2SeqState(language, (language.summary, torch.zeros_like(language.summary)))

    def step(self, state: Seq2SeqState, features: torch.Tensor, prev_action: torch.Tensor,
             decode_mask: bool = True) -> tuple[dict, Seq2SeqState]:
        """One step's outputs (each (B, ...)) from ``features`` (B, C, 7, 7) and ``prev_action`` (B,)
        (:data:`~agents.moca.model.START_ACTION` at the first step), and the next state; with
        ``decode_mask=False``, the mask decoder's input ``mask_input`` instead of ``mask_logits``."""
        language = state.language
        lang = self.attention(language.outputs, state.lstm[0], language.mask)
        inp = torch.cat([self.visual(self.dropout(features)), lang, self.actions(prev_action)], dim=1)
        h, c = (self.dropout(s) for s in self.cell(inp, state.lstm))
        cont = torch.cat([h, inp], dim=1)
        out = {
            "action_logits": self.action_head(cont),
            "subgoal": torch.sigmoid(self.subgoal_head(cont)).squeeze(1),
            "progress": torch.sigmoid(self.progress_head(cont)).squeeze(1),
        }
        out["mask_logits" if decode_mask else "mask_input"] = self.mask_head(cont) if decode_mask else cont
        return out, Seq2SeqState(language, (h, c))

    def forward(self, batch: dict, mask_steps: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Teacher-forced outputs over the batch: each (B, T, ...); masks as :func:`~agents.moca.model.decode_masks`.

        The same outputs as :func:`~agents.moca.model.unroll` (:meth:`step` at each time step, the same
        dropout drawn), with only the attention and the LSTM in the loop over time: the visual
        encoder, the input dropout, the frames' and actions' share of the LSTM gates and the heads
        batched over time, the mask decoder at ``mask_steps`` only, and the gradients of what every
        step reads summed in one product (:class:`~agents.moca.model.StepProduct`).
        """
        c = self.config
        features = batch["features"]
        n, steps = features.shape[:2]
        size = 2 * c.hidden
        start = self.start(batch["goal"], batch["instructions"])
        draws = [(self.dropout, (n, *features.shape[2:])), (self.dropout, (n, size)), (self.dropout, (n, size))]
        feature_noise, h_noise, c_noise = dropout_noise(draws, steps, features)
        visual = features.transpose(0, 1)  # (T, B, C, H, W)
        if feature_noise is not None:
            visual = visual * feature_noise
        frames = self.visual(visual.flatten(0, 1)).unflatten(0, (steps, n))  # (T, B, frame_dim)
        actions = self.actions(batch["prev_actions"])  # (B, T, word_dim)
        w_ih, split = self.cell.weight_ih, c.frame_dim + size
        pre = F.linear(torch.cat([frames, actions.transpose(0, 1)], dim=-1),
                       torch.cat([w_ih[:, :c.frame_dim], w_ih[:, split:]], dim=1),
                       self.cell.bias_ih + self.cell.bias_hh).unbind(0)  # T × (B, 4·size)
        gates = StepProduct(torch.cat([w_ih[:, c.frame_dim:split], self.cell.weight_hh], dim=1).t())
        language = start.language
        no_word = language.outputs.new_zeros(language.mask.shape).masked_fill(~language.mask, float("-inf"))
        no_word = no_word[:, None]  # (B, 1, L)
        query = StepProduct(self.attention.query.weight.t())
        score = StepProduct(language.outputs.transpose(1, 2).contiguous())  # (B, size, L)
        read = StepProduct(language.outputs)
        h, cell = start.lstm
        hs, langs = [], []
        for t in range(steps):
            q = query(h, self.attention.query.bias)[:, None]  # (B, 1, size)
            lang = read(score(q, no_word).softmax(dim=-1))[:, 0]  # (B, size)
            h, cell = lstm_update(gates(torch.cat([lang, h], dim=1), pre[t]), cell)
            if h_noise is not None:
                h, cell = h * h_noise[t], cell * c_noise[t]
            hs.append(h)
            langs.append(lang)
        cont = torch.cat([torch.stack(hs, dim=1), frames.transpose(0, 1), torch.stack(langs, dim=1), actions], dim=-1)
        return {
            "action_logits": self.action_head(cont),
            "subgoal": torch.sigmoid(self.subgoal_head(cont)).squeeze(-1),
            "progress": torch.sigmoid(self.progress_head(cont)).squeeze(-1),
            "mask_logits": decode_masks(self.mask_head, cont, mask_steps),
        }

    def loss(self, outputs: dict, batch: dict, weights: LossWeights = WEIGHTS) -> dict[str, torch.Tensor]:
        """Action cross entropy + mask loss + λ_s, λ_p × progress terms (:func:`~agents.moca.model.imitation_loss`)."""
        return imitation_loss(outputs, batch, weights)
