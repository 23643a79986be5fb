"""The speaker: a sequence-to-sequence model from a trajectory (frames and actions) to a route instruction.

Seed 002's instruction synthesizer, and the speaker of speaker-follower / counterfactual VLN, sized for a CPU:
an encoder LSTM reads each step's frame (a small CNN trained here from scratch, as the navigation policy's)
with the action taken from it (an embedding); a decoder LSTM writes the instruction word by word, its hidden
state attending over the encoder's states (dot-product attention), ``tanh(W [h; context])`` to the logits over
the vocabulary (:func:`moca_sim.envs.vdn.navigation_vocab`). ``<<stop>>`` begins and ends every instruction.
Trained by the words' cross-entropy (seed 002's eq. 5); :meth:`Speaker.log_likelihood` scores a given
instruction for a trajectory (the explaining controller), :meth:`Speaker.generate` writes one greedily.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from moca_sim.errors import InvalidValueError
from moca_sim.language.vocab import STOP


@dataclass(frozen=True)
class SpeakerConfig:
    """Sizes: the environment's action count and vocabulary, word embedding, hidden (both LSTMs and the
    attention), CNN ``channels``, frame feature and action embedding sizes, and the longest instruction written."""

    n_actions: int = 13
    vocab_size: int = 512
    word_dim: int = 32
    hidden: int = 64
    channels: tuple[int, int, int] = (16, 32, 32)
    frame_dim: int = 64
    action_dim: int = 16
    max_words: int = 96

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        for name, value in asdict(self).items():
            if name != "channels" and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise InvalidValueError(f"speaker {name} must be an integer >= 1, got {value!r}")

    def to_dict(self) -> dict:
        return asdict(self) | {"channels": list(self.channels)}


class Speaker(nn.Module):
    """Trajectory encoder and instruction decoder (see the module doc)."""

    def __init__(self, config: SpeakerConfig, stop_id: int):
        super().__init__()
        self.config, self.stop_id = config, int(stop_id)
        c1, c2, c3 = config.channels
        self.cnn = nn.Sequential(
            nn.Conv2d(3, c1, 5, stride=2, padding=2), nn.ReLU(),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(c2, c3, 3, stride=2, padding=1), nn.ReLU(),
            nn.AdaptiveAvgPool2d(4), nn.Flatten(), nn.Linear(c3 * 16, config.frame_dim), nn.ReLU(),
        )
        self.action = nn.Embedding(config.n_actions, config.action_dim)
        self.encoder = nn.LSTM(config.frame_dim + config.action_dim, config.hidden, batch_first=True)
        self.embed = nn.Embedding(config.vocab_size, config.word_dim, padding_idx=0)
        self.decoder = nn.LSTMCell(config.word_dim + config.hidden, config.hidden)
        self.query = nn.Linear(config.hidden, config.hidden, bias=False)
        self.out = nn.Linear(2 * config.hidden, config.hidden)
        self.logits = nn.Linear(config.hidden, config.vocab_size)

    def encode(self, rgb: torch.Tensor, actions: torch.Tensor, valid: torch.Tensor):
        """Encoder states (B, T, hidden), their mask, and the decoder's first state (the last valid step's)."""
        b, t = actions.shape
        frames = self.cnn(rgb.reshape(b * t, *rgb.shape[2:]).float().permute(0, 3, 1, 2) / 255.0).reshape(b, t, -1)
        states, _ = self.encoder(torch.cat([frames, self.action(actions.long())], -1))
        mask = valid.bool()
        last = valid.sum(1).long().clamp_min(1) - 1
        h = states[torch.arange(b), last]
        return states, mask, (h, torch.zeros_like(h))

    def _step(self, word, context, state, states, mask):
        h, c = self.decoder(torch.cat([self.embed(word), context], -1), state)
        scores = (states @ self.query(h).unsqueeze(2)).squeeze(2).masked_fill(~mask, float("-inf"))
        context = (scores.softmax(1).unsqueeze(2) * states).sum(1)
        return self.logits(torch.tanh(self.out(torch.cat([h, context], -1)))), context, (h, c)

    def forward(self, rgb, actions, valid, words: torch.Tensor) -> torch.Tensor:
        """Teacher-forced logits (B, L + 1, vocab) predicting ``words`` (B, L, 0-padded) then ``<<stop>>``."""
        states, mask, state = self.encode(rgb, actions, valid)
        b, length = words.shape
        inputs = torch.cat([torch.full((b, 1), self.stop_id, dtype=torch.long), words.long()], 1)
        context = states.new_zeros(b, self.config.hidden)
        out = []
        for i in range(length + 1):
            logits, context, state = self._step(inputs[:, i], context, state, states, mask)
            out.append(logits)
        return torch.stack(out, 1)

    def targets(self, words: torch.Tensor) -> torch.Tensor:
        """The decoder's targets: ``words`` with ``<<stop>>`` after each one's last word, 0 (ignored) after it."""
        b, length = words.shape
        out = torch.cat([words.long(), torch.zeros(b, 1, dtype=torch.long)], 1)
        out[torch.arange(b), (words != 0).sum(1)] = self.stop_id
        return out

    def loss(self, rgb, actions, valid, words) -> torch.Tensor:
        """The mean cross-entropy per word (``<<stop>>`` included) of the reference instructions."""
        logits = self(rgb, actions, valid, words)
        return nn.functional.cross_entropy(logits.flatten(0, 1), self.targets(words).flatten(), ignore_index=0)

    def log_likelihood(self, rgb, actions, valid, words) -> torch.Tensor:
        """log p(words | trajectory) (B,): the sum over each instruction's words and its ``<<stop>>``."""
        logp = torch.log_softmax(self(rgb, actions, valid, words), -1)
        targets = self.targets(words)
        taken = logp.gather(-1, targets.unsqueeze(-1)).squeeze(-1)
        return (taken * (targets != 0)).sum(1)

    @torch.no_grad()
    def generate(self, rgb, actions, valid, max_words: int | None = None) -> list[list[int]]:
        """Greedy instructions (word ids, without ``<<stop>>``) for a batch of trajectories."""
        states, mask, state = self.encode(rgb, actions, valid)
        b = actions.shape[0]
        word = torch.full((b,), self.stop_id, dtype=torch.long)
        context = states.new_zeros(b, self.config.hidden)
        out: list[list[int]] = [[] for _ in range(b)]
        done = torch.zeros(b, dtype=torch.bool)
        for _ in range(max_words or self.config.max_words):
            logits, context, state = self._step(word, context, state, states, mask)
            logits[:, 0] = float("-inf")  # never <<pad>>
            word = logits.argmax(-1)
            for i in range(b):
                if not done[i] and int(word[i]) != self.stop_id:
                    out[i].append(int(word[i]))
            done |= word == self.stop_id
            if bool(done.all()):
                break
        return out


def stop_id(vocab) -> int:
    """The id of ``<<stop>>`` in ``vocab``."""
    return vocab.encode([STOP])[0]
