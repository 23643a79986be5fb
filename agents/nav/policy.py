"""The navigation policy every navigation trainer shares (R2R's Seq2Seq agent, sized for a CPU).

At step t, :class:`NavCore` reads the egocentric frame (a small CNN trained here from scratch, rather than
the mask generator's frozen ResNet-18 trunk: the CNN encodes a 64×64 frame in 0.5 ms, the trunk (width 0.5,
at its 128×128 input) in 14 ms, one thread on a loaded 2-core machine, and the trainers encode every frame
of every episode they walk), the previous action (an embedding; :data:`START` before the first), and the instruction and
the dialog so far (token ids: an embedding and a 1-D convolution over them, one key per token, plus a
learned "nothing" key, so that an empty dialog or the vision-only variant still has something to attend
to). An ``LSTMCell`` over ``[frame; previous action]`` carries the state; its hidden state attends over
the tokens (dot-product attention, as R2R's soft attention), and ``tanh(W [h; context])`` is the
feature that :class:`NavPolicy`'s action head (over every action of the environment: the five moves,
``Stop`` and, in MocaSim/VDN-v0, its questions) and value head read.

``modality`` picks the variant: ``both``, ``vision`` (the tokens are not read: only the nothing key) or
``language`` (the frame is not read: its feature is zero), the unimodal ablations of R2R-style baselines.

Two ways to run it: :meth:`NavPolicy.unroll` steps the LSTM through whole episodes (imitation and the
recurrent agent); :meth:`NavCore.window` runs it from a zero state over the last ``window`` steps only
(:class:`History` keeps them), which is how the RL libraries' feed-forward policies use it
(:mod:`agents.nav.sb3`): the same weights either way, so an imitation checkpoint starts RL whole.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from moca_sim.errors import InvalidValueError, UnknownNameError

#: ``modality`` choices.
MODALITIES = ("both", "vision", "language")


@dataclass(frozen=True)
class NavPolicyConfig:
    """The network's sizes: ``n_actions`` (the environment's Discrete size), ``vocab_size`` (its vocabulary),
    ``modality`` (:data:`MODALITIES`), word embedding, hidden (LSTM, attention, feature), CNN ``channels``,
    frame feature and previous-action embedding sizes, and the ``window`` of the feed-forward form."""

    n_actions: int = 13
    vocab_size: int = 512
    modality: str = "both"
    word_dim: int = 32
    hidden: int = 64
    channels: tuple[int, int, int] = (16, 32, 32)
    frame_dim: int = 64
    action_dim: int = 16
    window: int = 8

    def __post_init__(self) -> None:
        if self.modality not in MODALITIES:
            raise UnknownNameError("modality", self.modality, MODALITIES)
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        for name in ("n_actions", "vocab_size", "word_dim", "hidden", "frame_dim", "action_dim", "window"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidValueError(f"policy {name} must be an integer >= 1, got {value!r}")

    @property
    def start(self) -> int:
        """The previous-action id before the first action."""
        return self.n_actions

    @property
    def pad(self) -> int:
        """The previous-action id of a window's steps before the episode began."""
        return self.n_actions + 1

    def to_dict(self) -> dict:
        return asdict(self) | {"channels": list(self.channels)}


class NavCore(nn.Module):
    """Encoders, attention and the LSTM: observations to the feature the heads read (see the module doc)."""

    def __init__(self, config: NavPolicyConfig):
        super().__init__()
        self.config = c = config
        self.vision = c.modality in ("both", "vision")
        self.language = c.modality in ("both", "language")
        c1, c2, c3 = c.channels
        self.cnn = nn.Sequential(
            nn.Conv2d(3, c1, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(c2, c3, 3, stride=2, padding=1), nn.ReLU(),
            nn.AdaptiveAvgPool2d(4), nn.Flatten(), nn.Linear(c3 * 16, c.frame_dim), nn.ReLU(),
        )
        self.embed = nn.Embedding(c.vocab_size, c.word_dim, padding_idx=0)
        self.token_conv = nn.Conv1d(c.word_dim, c.hidden, 3, padding=1)
        self.null_key = nn.Parameter(torch.zeros(c.hidden))
        self.prev_action = nn.Embedding(c.n_actions + 2, c.action_dim)
        self.lstm = nn.LSTMCell(c.frame_dim + c.action_dim, c.hidden)
        self.query = nn.Linear(c.hidden, c.hidden, bias=False)
        self.out = nn.Linear(2 * c.hidden, c.hidden)

    # --- encoders ------------------------------------------------------------------------------
    def frames(self, rgb: torch.Tensor) -> torch.Tensor:
        """(N, H, W, 3) uint8 (or 0–255 floats) to (N, frame_dim); zeros in the language-only variant."""
        if not self.vision:
            return rgb.new_zeros((rgb.shape[0], self.config.frame_dim), dtype=torch.float32)
        return self.cnn(rgb.float().permute(0, 3, 1, 2) / 255.0)

    def tokens(self, instruction: torch.Tensor, dialog: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Keys (N, 1 + L + D, hidden) and their mask (True: attend): the nothing key, then one per token."""
        n = instruction.shape[0]
        null = self.null_key.expand(n, 1, -1)
        if not self.language:
            return null, torch.ones(n, 1, dtype=torch.bool, device=null.device)
        ids = torch.cat([instruction, dialog], 1).long().clamp(0, self.config.vocab_size - 1)
        keys = torch.relu(self.token_conv(self.embed(ids).transpose(1, 2))).transpose(1, 2)
        mask = torch.cat([torch.ones(n, 1, dtype=torch.bool, device=ids.device), ids != 0], 1)
        return torch.cat([null, keys], 1), mask

    def initial_state(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        z = torch.zeros(n, self.config.hidden)
        return z, z.clone()

    # --- one step ------------------------------------------------------------------------------
    def step(self, frame: torch.Tensor, prev_action: torch.Tensor, keys: torch.Tensor, mask: torch.Tensor,
             state: tuple[torch.Tensor, torch.Tensor], valid: torch.Tensor | None = None):
        """One LSTM step on encoded inputs; the feature (N, hidden) and the new state (kept where not ``valid``)."""
        x = torch.cat([frame, self.prev_action(prev_action.long())], 1)
        h, c = self.lstm(x, state)
        if valid is not None:
            keep = valid.float().unsqueeze(1)
            h, c = keep * h + (1 - keep) * state[0], keep * c + (1 - keep) * state[1]
        scores = (keys @ self.query(h).unsqueeze(2)).squeeze(2).masked_fill(~mask, float("-inf"))
        context = (scores.softmax(1).unsqueeze(2) * keys).sum(1)
        return torch.tanh(self.out(torch.cat([h, context], 1))), (h, c)

    def sequence(self, rgb: torch.Tensor, prev_action: torch.Tensor, instruction: torch.Tensor, dialog: torch.Tensor,
                 valid: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None):
        """Features (B, T, hidden) of sequences: rgb (B, T, H, W, 3), prev_action and valid (B, T), instruction
        (B, L) and dialog (B, T, D) (each step's dialog so far). The state stays as it is at invalid steps."""
        b, t = prev_action.shape[:2]
        frames = self.frames(rgb.reshape(b * t, *rgb.shape[2:])).reshape(b, t, -1)
        state = self.initial_state(b) if state is None else state
        if dialog.dim() == 2:
            dialog = dialog.unsqueeze(1).expand(b, t, dialog.shape[-1])
        same = bool((dialog == dialog[:, :1]).all())  # the dialog did not change (no question): encode it once
        if same:
            keys, mask = self.tokens(instruction, dialog[:, 0])
        else:
            keys, mask = self.tokens(instruction.repeat_interleave(t, 0), dialog.reshape(b * t, -1))
            keys, mask = keys.reshape(b, t, *keys.shape[1:]), mask.reshape(b, t, -1)
        out = []
        for i in range(t):
            k, m = (keys, mask) if same else (keys[:, i], mask[:, i])
            feature, state = self.step(frames[:, i], prev_action[:, i], k, m, state, valid[:, i])
            out.append(feature)
        return torch.stack(out, 1), state

    def window(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """The feature (B, hidden) at the last step of a :class:`History` window, from a zero state."""
        return self.sequence(obs["rgb"], obs["prev_action"], obs["instruction"], obs["dialog"], obs["valid"])[0][:, -1]


class NavPolicy(nn.Module):
    """:class:`NavCore` with an action head (logits over the environment's actions) and a value head."""

    def __init__(self, config: NavPolicyConfig):
        super().__init__()
        self.config = config
        self.core = NavCore(config)
        self.action_head = nn.Linear(config.hidden, config.n_actions)
        self.value_head = nn.Linear(config.hidden, 1)

    def unroll(self, rgb, prev_action, instruction, dialog, valid, state=None):
        """Action logits (B, T, n_actions), values (B, T) and the final state over sequences
        (:meth:`NavCore.sequence`'s inputs)."""
        features, state = self.core.sequence(rgb, prev_action, instruction, dialog, valid, state)
        return self.action_head(features), self.value_head(features).squeeze(-1), state

    def window_logits(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Action logits (B, n_actions) of :class:`History` windows."""
        return self.action_head(self.core.window(obs))


def as_tensors(obs: dict[str, np.ndarray], batch: bool = True) -> dict[str, torch.Tensor]:
    """An observation (or window) of numpy arrays as tensors, with a batch axis of 1 when ``batch``."""
    tensors = {k: torch.as_tensor(np.asarray(v)) for k, v in obs.items()}
    return {k: v[None] for k, v in tensors.items()} if batch else tensors


class History:
    """The last ``window`` steps of an episode, as the feed-forward form reads them: ``rgb`` (K, H, W, 3),
    ``prev_action`` and ``valid`` (K,), the latest at the end (earlier slots: zero frames, :attr:`pad` ids,
    invalid), and the current ``instruction`` and ``dialog``."""

    def __init__(self, window: int, n_actions: int):
        self.window, self.start, self.pad = window, n_actions, n_actions + 1

    def reset(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        k = self.window
        self.rgb = np.zeros((k, *obs["rgb"].shape), dtype=np.uint8)
        self.prev = np.full(k, self.pad, dtype=np.int64)
        self.valid = np.zeros(k, dtype=np.float32)
        return self._push(self.start, obs)

    def push(self, action: int, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return self._push(int(action), obs)

    def _push(self, action: int, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        self.rgb = np.roll(self.rgb, -1, 0)
        self.rgb[-1] = obs["rgb"]
        self.prev = np.roll(self.prev, -1)
        self.prev[-1] = action
        self.valid = np.roll(self.valid, -1)
        self.valid[-1] = 1.0
        return {"rgb": self.rgb.copy(), "prev_action": self.prev.copy(), "valid": self.valid.copy(),
                "instruction": np.asarray(obs["instruction"]).copy(), "dialog": np.asarray(obs["dialog"]).copy()}
