"""Language attention and language-guided dynamic filters (MOCA Sec. 3.3, eq. 6; Fig. 2).

Each stream (VPM: goal statement, APM: step-by-step instructions) attends over its encoder's
outputs with the previous decoder hidden state, giving the attended language x̂_t; the dynamic
filters turn x̂_t into ``N_DF`` kernels that convolve the ResNet-18 feature map v_t, giving the
attended visual features v̂_t = [v_t * w_1; ...; v_t * w_N_DF]. Dimensions default to the code
release (gistvision/moca): encoder outputs 1,024 (bi-LSTM, hidden 512), visual 512×7×7, 3 filters,
so v̂_t has 3 × 49 = 147 features.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class LanguageAttention(nn.Module):
    """Soft attention over encoder outputs with the previous decoder state as query ("attn", Fig. 2).

    As in the code release (``ScaledDotAttn``): keys ReLU(Linear(enc → attn_dim)) of the encoder
    outputs, query ReLU(Linear(query → attn_dim)) of h_{t-1}, scores divided by √attn_dim, softmax
    over the words, weighted sum of the (unprojected) encoder outputs. The padding mask is an
    addition: the release attends over padded positions too.
    """

    def __init__(self, enc_dim: int = 1024, query_dim: int = 1024, attn_dim: int = 128):
        super().__init__()
        self.key = nn.Linear(enc_dim, attn_dim)
        self.query = nn.Linear(query_dim, attn_dim)

    def keys(self, enc: torch.Tensor) -> torch.Tensor:
        """The keys (B, T, attn_dim) of encoder outputs ``enc`` (B, T, enc_dim): they do not depend on the
        query, so a decoder computes them once per episode and passes them to every step."""
        return F.relu(self.key(enc))

    def forward(
        self, enc: torch.Tensor, query: torch.Tensor, mask: torch.Tensor | None = None,
        keys: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Attended language (B, enc_dim) and attention weights (B, T).

        ``enc`` is (B, T, enc_dim), ``query`` (B, query_dim), ``mask`` (B, T) bool, True at real
        tokens (None: all real); ``keys`` are :meth:`keys` of ``enc`` (None: computed here).
        """
        keys = self.keys(enc) if keys is None else keys
        q = F.relu(self.query(query))
        scores = torch.einsum("btd,bd->bt", keys, q) / math.sqrt(keys.shape[-1])
        if mask is not None:
            scores = scores.masked_fill(~mask, float("-inf"))
        weights = scores.softmax(dim=1)
        return torch.einsum("bt,bte->be", weights, enc), weights


class DynamicFilters(nn.Module):
    """Language-guided dynamic filters, eq. 6: w_i = f_DF_i(x), v̂_i,t = v_t * w_i.

    Each generator f_DF_i is Linear(lang_dim → channels) followed by tanh and L2 normalisation
    (code release), so each filter is a unit 1×1 kernel over the visual channels; its response at
    each spatial position is the dot product with that position's feature vector, divided by
    √channels when ``scaled`` (the release does so). The output is the (B, k, H, W) response
    flattened filter-major to (B, k·H·W); the release flattens position-major, which only matters
    for loading its weights.
    """

    def __init__(self, lang_dim: int = 1024, channels: int = 512, num_filters: int = 3, scaled: bool = True):
        super().__init__()
        self.generators = nn.ModuleList(nn.Linear(lang_dim, channels) for _ in range(num_filters))
        self.scaled = scaled

    def fused(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The k generators as one linear map: weight (k·channels, lang_dim) and bias (k·channels),
        generator i's rows at [i·channels, (i + 1)·channels)."""
        return (torch.cat([g.weight for g in self.generators]), torch.cat([g.bias for g in self.generators]))

    def filters(self, lang: torch.Tensor) -> torch.Tensor:
        """The unit-norm filters (B, k, channels) for attended language ``lang`` (B, lang_dim)."""
        w = torch.tanh(F.linear(lang, *self.fused())).unflatten(-1, (len(self.generators), -1))
        return F.normalize(w, p=2, dim=-1)

    def forward(self, lang: torch.Tensor, visual: torch.Tensor) -> torch.Tensor:
        """Attended visual features (B, k·H·W) from ``lang`` (B, lang_dim) and ``visual`` (B, C, H, W)."""
        response = torch.einsum("bkc,bchw->bkhw", self.filters(lang), visual)
        if self.scaled:
            response = response / math.sqrt(visual.shape[1])
        return response.flatten(1)
