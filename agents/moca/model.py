"""The MOCA network (Singh et al. 2021, Sec. 3.1–3.3, Fig. 2) on precomputed visual features.

Both modules see the frozen ResNet-18 features v_t (C×7×7, computed elsewhere) and the previous
action's embedding a_{t-1}; each has its own language encoder, attention and dynamic filters:

- VPM (Sec. 3.1.1): goal encoder → attention with h_{t-1,m} → x̂_goal → dynamic filters (eq. 6) →
  v̂_goal → class decoder h_{t,m} = LSTM_m([v̂_goal; x̂_goal; a_{t-1}]) (eq. 2) → target class
  FC_m(h_{t,m}) (eq. 4), which picks the instance mask at inference (:mod:`agents.moca.association`).
- APM (Sec. 3.1.2): instruction encoder → attention with h_{t-1,a} → dynamic filters → action
  decoder h_{t,a} = LSTM_a([v̂_instr; x̂_instr; a_{t-1}]) → FC_a([v̂; x̂; a_{t-1}; h_{t,a}]) (eq. 3),
  with ALFRED's subgoal and overall progress monitors (sigmoid) on the same input.

The ablations of Table 2 are :class:`MocaConfig` switches:

- ``dynamic_filters=False``: v̂_t is a linear map of the flattened v_t, of the filters' size
  (N_DF · 49), blind to the language;
- ``decoupled=False``: "the concatenation of the goal statement and instructions as the language
  input ... action and mask prediction from the same pipeline": one encoder, one attention, one set
  of filters and one LSTM feed every head;
- ``object_centric=False``: the class head gives way to ALFRED's class-agnostic mask decoder, which
  upsamples the class decoder's [h_{t,m}; input] by transposed convolutions ("similar to Shridhar et
  al."); the model then outputs ``mask_logits`` (B, T, 1, h, w) instead of ``class_logits``.

Where the paper is silent this follows the code release (gistvision/moca): each decoder's hidden
size is its encoder's output size (2 × ``hidden``); h_0 is a self-attention summary of the encoder's
outputs and c_0 = 0; dropout acts on the visual features and on the decoder states (h and c, as the
release); FC_m is Linear(H, H/2)–ReLU–Linear(H/2, N_class) on h_{t,m} alone. Unlike the release,
whose two streams share one attention and one filter generator, each stream has its own (as Fig. 2
draws them), and FC_a is a plain linear layer rather than one tied to the action embedding.

A batch is a dict of tensors over B episodes of up to T steps (T_b = ``lengths[b]`` real steps):

- ``features`` float (B, T, C, 7, 7): the frozen ResNet-18 features of the frame before each step;
- ``goal`` long (B, L) and ``instructions`` long (B, M): word ids padded with ``<<pad>>`` = 0, the
  instructions being every step description of the annotation concatenated (as ALFRED serialises them);
- ``actions`` long (B, T): the targets, :data:`~moca_sim.data.datasets.ACTION_VOCAB` indices ending
  with ``<<stop>>``; anything in [0, A) or −100 at padding;
- ``prev_actions`` long (B, T): the previous action, :data:`START_ACTION` (``<<seg>>``) at t = 0 and
  ``actions[:, t − 1]`` after (teacher forcing), see :func:`previous_actions`;
- ``classes`` long (B, T): :data:`~moca_sim.data.datasets.CLASS_VOCAB` index of each interaction's
  target (read at interaction steps only); ``interact`` bool (B, T): whether a step is an interaction;
- ``subgoal_progress`` and ``overall_progress`` float (B, T): the progress monitors' targets;
- ``lengths`` long (B,): T_b, the dataset's ``n_steps``;
- ``masks_small`` bool (B, T, h, w), only for a mask decoder (``object_centric=False`` and the
  Seq2Seq baseline): each interaction step's ground-truth mask downsampled to the decoder's
  ``mask_size`` (read at interaction steps only).

:class:`~moca_sim.data.datasets.TrajectoryDataset` items give all but ``features`` and
``masks_small`` directly (its T + 1 steps are T here).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from agents.moca.filters import DynamicFilters, LanguageAttention
from agents.moca.loss import LossWeights, moca_loss

#: The target the losses skip.
IGNORE = -100
#: The previous action at t = 0: ACTION_VOCAB's ``<<seg>>``, never a target.
START_ACTION = 1
#: Eq. 1's weights of Sec. 4 (λ_a = 1, λ_s = λ_p = 0.2).
WEIGHTS = LossWeights()
#: The mask decoder's first feature map (ALFRED's ``hshape``); three ×2 transposed convolutions give 56×56.
MASK_MAP = (64, 7, 7)

State = tuple[torch.Tensor, torch.Tensor]


def valid_steps(lengths: torch.Tensor, steps: int) -> torch.Tensor:
    """(B, steps) bool, True at each episode's real steps."""
    return torch.arange(steps, device=lengths.device) < lengths[:, None]


def previous_actions(actions: torch.Tensor, start_action: int = START_ACTION) -> torch.Tensor:
    """A batch's ``prev_actions`` from its ``actions`` (B, T): ``start_action``, then each step's target.

    Padding targets (−100) become ``<<pad>>`` (0); they only feed padded steps.
    """
    prev = actions.roll(1, dims=1).clamp(min=0)
    prev[:, 0] = start_action
    return prev


def concat_tokens(first: torch.Tensor, second: torch.Tensor) -> torch.Tensor:
    """Per row, the real (non-zero) tokens of ``first`` then those of ``second``, zero-padded: (B, L')."""
    tokens = torch.cat([first, second], dim=1)
    # a stable sort on "is padding" moves each row's real tokens to the front, in their order
    order = torch.sort((tokens == 0).to(torch.uint8), dim=1, stable=True).indices
    return tokens.gather(1, order)[:, : int((tokens != 0).sum(1).max())]


class Encoded(NamedTuple):
    """An encoder's outputs (B, L, 2·hidden), their mask (B, L) (True at real words) and summary (B, 2·hidden)."""

    outputs: torch.Tensor
    mask: torch.Tensor
    summary: torch.Tensor


class LanguageEncoder(nn.Module):
    """The release's encoder ("BiLSTM", Fig. 2): a bi-LSTM over embedded words, and a self-attention
    summary of its outputs (``SelfAttn``) that initialises the decoder's hidden state."""

    def __init__(self, word_dim: int, hidden: int):
        super().__init__()
        self.lstm = nn.LSTM(word_dim, hidden, bidirectional=True, batch_first=True)
        self.scorer = nn.Linear(2 * hidden, 1)

    def forward(self, words: torch.Tensor, mask: torch.Tensor) -> Encoded:
        """Encode embedded ``words`` (B, L, word_dim) whose real positions are ``mask`` (B, L), left-aligned.

        Each row's outputs are the bi-LSTM's over its real words alone, 0 at padding. Off the CPU this
        packs the rows; on the CPU, whose packed LSTM's backward costs a full-size addition per word,
        it runs each direction over the padded rows instead, the reverse one on each row's real words
        reversed in place: the same outputs, the padding coming after every real word either way.
        """
        if not words.is_cpu:
            packed = pack_padded_sequence(words, mask.sum(1).cpu(), batch_first=True, enforce_sorted=False)
            outputs, _ = pad_packed_sequence(self.lstm(packed)[0], batch_first=True, total_length=words.shape[1])
        else:
            lengths = mask.sum(1, keepdim=True)
            positions = torch.arange(words.shape[1], device=words.device)
            real = positions < lengths
            flip = torch.where(real, lengths - 1 - positions, positions)[..., None]
            forward = self._direction(words, "")
            backward = self._direction(words.gather(1, flip.expand_as(words)), "_reverse")
            backward = backward.gather(1, flip.expand_as(backward))
            outputs = torch.cat([forward, backward], dim=-1).masked_fill(~real[..., None], 0)
        weights = self.scorer(outputs).squeeze(-1).masked_fill(~mask, float("-inf")).softmax(dim=1)
        return Encoded(outputs, mask, torch.einsum("bl,ble->be", weights, outputs))

    def _direction(self, words: torch.Tensor, suffix: str) -> torch.Tensor:
        """The outputs (B, L, hidden) of one direction of ``lstm`` (its parameters ending ``suffix``) run
        forwards over ``words`` (B, L, word_dim) from a zero state."""
        lstm = self.lstm
        params = [getattr(lstm, f"{name}_l0{suffix}") for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")]
        zeros = words.new_zeros((1, words.shape[0], lstm.hidden_size))
        return torch.lstm(words, (zeros, zeros), params, True, 1, 0.0, self.training, False, True)[0]


class MaskDecoder(nn.Module):
    """ALFRED's class-agnostic interaction mask decoder (Shridhar et al., ``vnn.MaskDecoder``).

    Linear(in → 64·7·7)–ReLU, then three stride-2 transposed convolutions (64 → 32 → 16 → 1, ReLU
    between) to 56×56 mask logits, resized bilinearly when ``size`` differs. ALFRED also upsamples
    by nearest neighbour before two of them and resizes to the 300×300 frame; its BatchNorms are
    left out here, as the padded steps of a batch would enter their statistics.
    """

    def __init__(self, in_dim: int, size: int = 56):
        super().__init__()
        self.fc = nn.Linear(in_dim, MASK_MAP[0] * MASK_MAP[1] * MASK_MAP[2])
        self.deconvs = nn.Sequential(
            nn.ConvTranspose2d(64, 32, kernel_size=4, stride=2, padding=1), nn.ReLU(),
            nn.ConvTranspose2d(32, 16, kernel_size=4, stride=2, padding=1), nn.ReLU(),
            nn.ConvTranspose2d(16, 1, kernel_size=4, stride=2, padding=1),
        )
        self.size = size

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Mask logits (B, 1, size, size) from ``x`` (B, in_dim)."""
        logits = self.deconvs(F.relu(self.fc(x)).view(-1, *MASK_MAP))
        if logits.shape[-1] != self.size:
            logits = F.interpolate(logits, size=(self.size, self.size), mode="bilinear", align_corners=False)
        return logits


def mask_loss(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """ALFRED's interaction-mask loss (``weighted_mask_loss``): per-pixel binary cross entropy, its mean
    over the mask's pixels plus its mean over the others. ``logits`` and ``targets`` are (N, h, w)."""
    targets = targets.to(logits.dtype)
    bce = F.binary_cross_entropy_with_logits(logits, targets, reduction="none")
    inside = (bce * targets).sum() / targets.sum().clamp(min=1)
    outside = (bce * (1 - targets)).sum() / (1 - targets).sum().clamp(min=1)
    return inside + outside


def imitation_loss(outputs: dict, batch: dict, weights: LossWeights = WEIGHTS) -> dict[str, torch.Tensor]:
    """Eq. 1 over a batch (:func:`~agents.moca.loss.moca_loss`'s terms and ``total``).

    The class term is read at the interaction steps. For a model with a mask decoder (``mask_logits``
    in ``outputs``) the class term is replaced by ``mask``, :func:`mask_loss` at the interaction
    steps against ``batch["masks_small"]``, with weight 1 (the release's ``mask_loss_wt``).
    """
    valid = valid_steps(batch["lengths"], outputs["action_logits"].shape[1])
    interact = batch["interact"] & valid
    if "class_logits" in outputs:
        class_logits, class_targets = outputs["class_logits"], batch["classes"].masked_fill(~interact, IGNORE)
    else:  # no class to predict: moca_loss's class term is 0
        class_logits, class_targets = outputs["action_logits"], torch.full_like(interact, IGNORE, dtype=torch.long)
    terms = moca_loss(outputs["action_logits"], batch["actions"], class_logits, class_targets,
                      outputs["subgoal"], batch["subgoal_progress"], outputs["progress"], batch["overall_progress"],
                      valid, ignore_index=IGNORE, weights=weights)
    if "mask_logits" in outputs:
        del terms["class_"]
        terms["mask"] = mask_loss(outputs["mask_logits"][interact][:, 0], batch["masks_small"][interact])
        terms["total"] = terms["total"] + terms["mask"]
    return terms


def unroll(model: nn.Module, batch: dict, mask_steps: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Teacher-forced outputs over a batch's T steps, one step at a time: ``model.start``, then
    ``model.step`` on each step's features and ``prev_actions``; every output stacked along time (dim 1).

    The models' ``forward`` computes the same outputs (and draws the same dropout) with the work
    that does not depend on the recurrent state batched over time; this is the reference it is
    tested against, and what inference does step by step. A mask decoder runs once, batched, after
    the unrolling, as in :func:`decode_masks`.
    """
    state = model.start(batch["goal"], batch["instructions"])
    steps = []
    for t in range(batch["features"].shape[1]):
        out, state = model.step(state, batch["features"][:, t], batch["prev_actions"][:, t], decode_mask=False)
        steps.append(out)
    outputs = {key: torch.stack([out[key] for out in steps], dim=1) for key in steps[0]}
    if "mask_input" in outputs:
        outputs["mask_logits"] = decode_masks(model.mask_head, outputs.pop("mask_input"), mask_steps)
    return outputs


def decode_masks(head: nn.Module, inputs: torch.Tensor, mask_steps: torch.Tensor | None) -> torch.Tensor:
    """Mask logits (B, T, 1, h, w) of the mask decoder ``head`` on its inputs (B, T, D): at every step, or
    only where ``mask_steps`` (B, T) bool is True (0 elsewhere), which is all a loss reads and a fraction
    of the cost."""
    if mask_steps is None:
        return head(inputs.flatten(0, 1)).unflatten(0, inputs.shape[:2])
    picked = head(inputs[mask_steps])
    logits = picked.new_zeros((*inputs.shape[:2], *picked.shape[1:]))
    logits[mask_steps] = picked
    return logits


def dropout_noise(draws: list[tuple[nn.Dropout, tuple[int, ...]]], steps: int,
                  like: torch.Tensor) -> list[torch.Tensor | None]:
    """For each (dropout, shape) of ``draws``, the noise (steps, *shape) that the dropout multiplies a
    tensor of that shape with at each of ``steps`` time steps (0 or 1 / (1 − p)), or None where it is
    off (eval mode, p = 0).

    The noise is drawn from the global generator in the order a step-by-step unrolling draws it:
    step t's draws in the order given, then step t + 1's. Dropout is ``input × noise``, so a batched
    forward that multiplies by these drops exactly what :func:`unroll` drops for the same seed.
    """
    on = [dropout.training and dropout.p > 0 for dropout, _ in draws]
    drawn: list[list[torch.Tensor]] = [[] for _ in draws]
    if any(on):
        ones = [like.new_ones(shape) for _, shape in draws]
        for _ in range(steps):
            for k, (dropout, _) in enumerate(draws):
                if on[k]:
                    drawn[k].append(dropout(ones[k]))
    return [torch.stack(noise) if on[k] else None for k, noise in enumerate(drawn)]


def lstm_update(gates: torch.Tensor, c: torch.Tensor) -> State:
    """:class:`torch.nn.LSTMCell`'s update from its summed gate pre-activations ``gates`` (..., 4H), in
    PyTorch's order (input, forget, cell, output), and the previous cell state ``c`` (..., H): (h, c)."""
    size = c.shape[-1]
    i, f, _, o = gates.sigmoid().chunk(4, dim=-1)
    c = f * c + i * gates[..., 2 * size:3 * size].tanh()
    return o * c.tanh(), c


class StepProduct:
    """``x_t @ operand`` at every step t of a recurrence, ``operand``'s gradient summed over the steps in one product.

    Autograd would compute ``x_tᵀ · g_t`` for ``operand`` at each step, a (B × in) by (B × out) product
    with B rows, and add it to the sum so far: a full-size addition per step. Here each step's
    backward only records g_t (returning x_t's gradient ``g_t · operandᵀ`` at once, which the
    recurrence needs); once every step's backward has run, ``operand``'s gradient is ``Xᵀ · G`` over
    all the steps' rows at once. Same mathematics; only the order of a sum differs. Outside autograd
    (no grad, or an operand that needs none) it is a plain product.

    ``operand`` is (in, out) or (N, in, out) and each ``x_t`` (..., m, in) with the same leading shape.
    """

    def __init__(self, operand: torch.Tensor):
        self.tracked = torch.is_grad_enabled() and operand.requires_grad
        self.inputs: list[torch.Tensor] = []
        self.grads: list[torch.Tensor | None] = []
        self.value, self.transposed = operand.detach(), None
        # the steps' backward holds this object; the operand's, a weak reference (no cycle through the graph)
        self.operand = _SharedOperand.apply(operand, weakref.ref(self)) if self.tracked else operand

    def __call__(self, x: torch.Tensor, bias: torch.Tensor | None = None) -> torch.Tensor:
        """``x @ operand``, plus ``bias`` (broadcast to the product's shape) if given."""
        if self.tracked:
            return _StepProduct.apply(x, self.operand, self, bias)
        return _product(x, self.operand, bias)

    def gradient(self) -> torch.Tensor | None:
        """The operand's gradient, Σ_t x_tᵀ · g_t over the steps whose backward ran (then forgotten)."""
        pairs = [(x, g) for x, g in zip(self.inputs, self.grads) if g is not None]
        self.grads = [None] * len(self.inputs)
        if not pairs:
            return None
        xs, gs = zip(*pairs)
        return torch.matmul(torch.cat(xs, dim=-2).transpose(-1, -2), torch.cat(gs, dim=-2))


class _SharedOperand(torch.autograd.Function):
    """Identity on a :class:`StepProduct`'s operand; its backward, which autograd runs after that of
    every step reading the operand, returns the summed gradient."""

    @staticmethod
    def forward(ctx, operand: torch.Tensor, owner: weakref.ref) -> torch.Tensor:
        ctx.owner = owner
        return operand.view_as(operand)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        owner = ctx.owner()
        return (None if owner is None else owner.gradient()), None


class _StepProduct(torch.autograd.Function):
    """One step's ``x @ operand``: x's gradient now, the operand's recorded for :class:`_SharedOperand`."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, operand: torch.Tensor, owner: StepProduct,
                bias: torch.Tensor | None) -> torch.Tensor:
        ctx.owner, ctx.index = owner, len(owner.inputs)
        ctx.bias_shape = None if bias is None else bias.shape
        owner.inputs.append(x.detach())
        owner.grads.append(None)
        return _product(x, operand, bias)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        owner = ctx.owner
        owner.grads[ctx.index] = grad
        grad_x = grad_bias = None
        if ctx.needs_input_grad[0]:
            if owner.transposed is None:
                owner.transposed = owner.value.transpose(-1, -2).contiguous()
            grad_x = torch.matmul(grad, owner.transposed)
        if ctx.needs_input_grad[3]:
            grad_bias = grad.sum_to_size(ctx.bias_shape)
        return grad_x, None, None, grad_bias


def _product(x: torch.Tensor, operand: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
    """``x @ operand (+ bias)``, in one call where the shapes allow it."""
    if bias is None:
        return torch.matmul(x, operand)
    if x.dim() == operand.dim() == 3:
        return torch.baddbmm(bias, x, operand)
    if x.dim() == operand.dim() == 2:
        return torch.addmm(bias, x, operand)
    return torch.matmul(x, operand) + bias


def padded_to(x: torch.Tensor, length: int) -> torch.Tensor:
    """``x`` (B, L, ...) zero-padded (False for bool) along dim 1 to ``length``."""
    if x.shape[1] == length:
        return x
    return torch.cat([x, x.new_zeros((x.shape[0], length - x.shape[1], *x.shape[2:]))], dim=1)


@dataclass(frozen=True)
class MocaConfig:
    """MOCA's sizes (defaults: the release's) and the ablation switches of Table 2.

    ``hidden`` is each encoder LSTM's size per direction; encoder outputs and decoder states have
    2 × ``hidden``. ``word_dim`` sizes the word and the action embeddings. ``mask_size`` is the mask
    decoder's output size (``object_centric=False`` only).
    """

    vocab_size: int
    n_actions: int
    n_classes: int
    word_dim: int = 100
    hidden: int = 512
    num_filters: int = 3
    attn_dim: int = 128
    visual_channels: int = 512
    visual_size: int = 7
    dropout: float = 0.3
    mask_size: int = 56
    dynamic_filters: bool = True
    decoupled: bool = True
    object_centric: bool = True


class _LinearVisual(nn.Module):
    """The "w/o dynamic filters" ablation: v̂_t = W · flatten(v_t), ignoring the language."""

    def __init__(self, channels: int, positions: int, out_dim: int):
        super().__init__()
        self.fc = nn.Linear(channels * positions, out_dim)

    def forward(self, lang: torch.Tensor, visual: torch.Tensor) -> torch.Tensor:
        return self.fc(visual.flatten(1))


class _Stream(nn.Module):
    """One decoder stream of Fig. 2: attended language x̂_t (attention with h_{t-1}), attended visual
    features v̂_t, and an LSTM cell on [v̂_t; x̂_t; a_{t-1}] (eqs. 2 and 3)."""

    def __init__(self, c: MocaConfig):
        super().__init__()
        enc = 2 * c.hidden
        visual_dim = c.num_filters * c.visual_size**2
        self.attention = LanguageAttention(enc, enc, c.attn_dim)
        self.visual = (DynamicFilters(enc, c.visual_channels, c.num_filters) if c.dynamic_filters
                       else _LinearVisual(c.visual_channels, c.visual_size**2, visual_dim))
        self.input_dim = visual_dim + enc + c.word_dim
        self.cell = nn.LSTMCell(self.input_dim, enc)
        self.dropout = nn.Dropout(c.dropout)

    def forward(self, language: Encoded, visual: torch.Tensor, action: torch.Tensor, state: State,
                keys: torch.Tensor | None = None):
        """[h_t; input_t] (B, 2·hidden + input_dim) and the new (h_t, c_t); ``keys`` are the attention's
        keys of ``language`` (None: computed here)."""
        lang, _ = self.attention(language.outputs, state[0], language.mask, keys)
        inp = torch.cat([self.visual(lang, visual), lang, action], dim=1)
        h, c = (self.dropout(s) for s in self.cell(inp, state))
        return torch.cat([h, inp], dim=1), (h, c)


@dataclass
class MocaState:
    """What :meth:`Moca.step` carries from step to step: each stream's encoded language and (h, c), and
    its attention keys of the language (None: recomputed at each step)."""

    language: list[Encoded]
    lstm: list[State]
    keys: list[torch.Tensor] | None = None


class Moca(nn.Module):
    """MOCA's action policy and visual perception modules (Fig. 2).

    ``streams[0]`` is the VPM's (goal, class decoder), ``streams[-1]`` the APM's (instructions,
    action decoder), likewise ``encoders``; without decoupling there is one of each, over goal and
    instructions concatenated, feeding all the heads. Outputs per step: ``action_logits`` (A),
    ``class_logits`` (N_class) or ``mask_logits`` (1, h, w), ``subgoal`` and ``progress`` in (0, 1).
    """

    def __init__(self, config: MocaConfig):
        super().__init__()
        self.config = c = config
        hidden = 2 * c.hidden
        self.words = nn.Embedding(c.vocab_size, c.word_dim, padding_idx=0)
        self.actions = nn.Embedding(c.n_actions, c.word_dim)
        n_streams = 2 if c.decoupled else 1
        self.encoders = nn.ModuleList(LanguageEncoder(c.word_dim, c.hidden) for _ in range(n_streams))
        self.streams = nn.ModuleList(_Stream(c) for _ in range(n_streams))
        cont_dim = hidden + self.streams[0].input_dim
        self.action_head = nn.Linear(cont_dim, c.n_actions)
        self.subgoal_head = nn.Linear(cont_dim, 1)
        self.progress_head = nn.Linear(cont_dim, 1)
        if c.object_centric:
            self.class_head = nn.Sequential(
                nn.Linear(hidden, hidden // 2), nn.ReLU(), nn.Linear(hidden // 2, c.n_classes)
            )
        else:
            self.mask_head = MaskDecoder(cont_dim, c.mask_size)
        self.dropout = nn.Dropout(c.dropout)

    def start(self, goal: torch.Tensor, instructions: torch.Tensor) -> MocaState:
        """Encode an episode's language once: ``goal`` (B, L) and ``instructions`` (B, M), 0-padded."""
        texts = (goal, instructions) if self.config.decoupled else (concat_tokens(goal, instructions),)
        language = [encoder(self.words(tokens), tokens != 0) for encoder, tokens in zip(self.encoders, texts)]
        return MocaState(language, [(enc.summary, torch.zeros_like(enc.summary)) for enc in language],
                         [stream.attention.keys(enc.outputs) for stream, enc in zip(self.streams, language)])

    def step(self, state: MocaState, features: torch.Tensor, prev_action: torch.Tensor,
             decode_mask: bool = True) -> tuple[dict, MocaState]:
        """One step's outputs (each (B, ...)) from ``features`` (B, C, 7, 7) and ``prev_action`` (B,)
        (:data:`START_ACTION` at the first step), and the next state. With a mask decoder and
        ``decode_mask=False`` the output has the decoder's input ``mask_input`` instead of ``mask_logits``."""
        visual, action = self.dropout(features), self.actions(prev_action)
        keys = state.keys or [None] * len(self.streams)
        conts, lstm = zip(*(stream(language, visual, action, s, k)
                            for stream, language, s, k in zip(self.streams, state.language, state.lstm, keys)))
        perception, policy = conts[0], conts[-1]
        out = {
            "action_logits": self.action_head(policy),
            "subgoal": torch.sigmoid(self.subgoal_head(policy)).squeeze(1),
            "progress": torch.sigmoid(self.progress_head(policy)).squeeze(1),
        }
        if self.config.object_centric:
            out["class_logits"] = self.class_head(perception[:, : 2 * self.config.hidden])
        else:
            out["mask_logits" if decode_mask else "mask_input"] = (
                self.mask_head(perception) if decode_mask else perception
            )
        return out, MocaState(state.language, list(lstm), state.keys)

    def forward(self, batch: dict, mask_steps: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Teacher-forced outputs over the batch (module docstring): each (B, T, ...); masks as :func:`decode_masks`.

        The same outputs as :func:`unroll` (:meth:`step` at each time step, the same dropout drawn),
        with only what depends on the decoder states left in the loop over time, the streams side
        by side in batched products: the attention keys once per episode; the input dropout, the
        actions' share of the LSTM gates (without dynamic filters, the visual features' too) and
        every head batched over time; the mask decoder at ``mask_steps`` only; the gradients of what
        every step reads (weights, encoder outputs, keys) summed in one product (:class:`StepProduct`).
        """
        c = self.config
        features = batch["features"]
        n, steps = features.shape[:2]
        size, n_streams = 2 * c.hidden, len(self.streams)
        streams = list(self.streams)
        start = self.start(batch["goal"], batch["instructions"])
        draws = [(self.dropout, (n, *features.shape[2:]))]
        draws += [(stream.dropout, (n, size)) for stream in streams for _ in "hc"]
        feature_noise, *state_noise = dropout_noise(draws, steps, features)
        visual = features.transpose(0, 1)  # (T, B, C, H, W)
        if feature_noise is not None:
            visual = visual * feature_noise
        state_noise = ([None] * steps, [None] * steps) if state_noise[0] is None else [
            torch.stack(state_noise[k::2], dim=1).unbind(0) for k in (0, 1)]  # h's, c's: T × (S, B, size)
        actions = self.actions(batch["prev_actions"])  # (B, T, word_dim)

        # The streams' language side by side (S·B rows), padded to the longer text; keys pre-scaled.
        length = max(enc.outputs.shape[1] for enc in start.language)
        outputs = torch.cat([padded_to(enc.outputs, length) for enc in start.language])  # (S·B, L, size)
        keys = torch.cat([padded_to(k, length) for k in start.keys]) / math.sqrt(c.attn_dim)
        blocked = torch.cat([padded_to(enc.mask, length) for enc in start.language]).logical_not()
        no_word = outputs.new_zeros(blocked.shape).masked_fill(blocked, float("-inf"))[:, None]  # (S·B, 1, L)
        read = StepProduct(outputs)  # attention weights (S·B, 1, L) → attended language
        score = StepProduct(keys.transpose(1, 2).contiguous())  # queries (S·B, 1, attn) → scores
        query = StepProduct(torch.stack([s.attention.query.weight.t() for s in streams]))  # (S, size, attn)
        query_b = torch.stack([s.attention.query.bias for s in streams])[:, None]

        # The LSTM input [v̂; x̂; a]: the actions' share of the gates (and the biases) batched over time.
        n_vis = c.num_filters * features.shape[-2] * features.shape[-1]
        w_ih = [s.cell.weight_ih for s in streams]
        bias = [s.cell.bias_ih + s.cell.bias_hh for s in streams]
        if c.dynamic_filters:
            pre = [F.linear(actions, w[:, n_vis + size:], b) for w, b in zip(w_ih, bias)]
            loop_w = [torch.cat([w[:, :n_vis + size], s.cell.weight_hh], dim=1) for w, s in zip(w_ih, streams)]
            filter_w, filter_b = zip(*(s.visual.fused() for s in streams))
            generate = StepProduct(torch.stack([w.t() for w in filter_w]))  # (S, size, k·C)
            filter_b = torch.stack(filter_b)[:, None]
            scaled = visual.flatten(3)  # (T, B, C, H·W)
            if streams[0].visual.scaled:
                scaled = scaled / math.sqrt(features.shape[2])
            scaled = (scaled.repeat(1, n_streams, 1, 1) if n_streams > 1 else scaled).unbind(0)  # T × (S·B, C, H·W)
            vis = []
        else:
            lin = [s.visual.fc(visual.flatten(2)).transpose(0, 1) for s in streams]  # (B, T, n_vis)
            pre = [F.linear(torch.cat([v, actions], dim=-1), torch.cat([w[:, :n_vis], w[:, n_vis + size:]], dim=1), b)
                   for v, w, b in zip(lin, w_ih, bias)]
            loop_w = [torch.cat([w[:, n_vis:n_vis + size], s.cell.weight_hh], dim=1) for w, s in zip(w_ih, streams)]
        pre = torch.stack(pre).permute(2, 0, 1, 3).unbind(0)  # T × (S, B, 4·size)
        gates = StepProduct(torch.stack([w.t() for w in loop_w]))  # (S, in, 4·size)

        h = torch.stack([enc.summary for enc in start.language])  # (S, B, size)
        cell = torch.zeros_like(h)
        hs, langs = [], []
        for t in range(steps):
            q = query(h, query_b).relu().view(-1, 1, c.attn_dim)
            weights = score(q, no_word).softmax(dim=-1)
            lang = read(weights).view(h.shape)  # (S, B, size)
            inputs = [lang, h]
            if c.dynamic_filters:
                filters = generate(lang, filter_b).tanh().view(-1, c.num_filters, features.shape[2])
                v = torch.bmm(F.normalize(filters, p=2, dim=-1), scaled[t]).view(n_streams, n, n_vis)
                vis.append(v)
                inputs.insert(0, v)
            h, cell = lstm_update(gates(torch.cat(inputs, dim=2), pre[t]), cell)
            if state_noise[0][t] is not None:
                h, cell = h * state_noise[0][t], cell * state_noise[1][t]
            hs.append(h)
            langs.append(lang)

        hs, langs = torch.stack(hs, dim=2), torch.stack(langs, dim=2)  # (S, B, T, size)
        vis = torch.stack(vis, dim=2) if c.dynamic_filters else torch.stack(lin)

        def cont(k: int) -> torch.Tensor:  # stream k's [h_t; v̂_t; x̂_t; a_{t-1}] (B, T, ·), as step's
            return torch.cat([hs[k], vis[k], langs[k], actions], dim=-1)

        policy = cont(-1)
        out = {
            "action_logits": self.action_head(policy),
            "subgoal": torch.sigmoid(self.subgoal_head(policy)).squeeze(-1),
            "progress": torch.sigmoid(self.progress_head(policy)).squeeze(-1),
        }
        if c.object_centric:
            out["class_logits"] = self.class_head(hs[0])
        else:
            out["mask_logits"] = decode_masks(self.mask_head, cont(0), mask_steps)
        return out

    def loss(self, outputs: dict, batch: dict, weights: LossWeights = WEIGHTS) -> dict[str, torch.Tensor]:
        """Eq. 1 (:func:`imitation_loss`): its terms and their weighted ``total``."""
        return imitation_loss(outputs, batch, weights)
