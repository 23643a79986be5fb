"""Colour swap augmentation (MOCA Sec. 1 and 4.2, Table 2: "a simple color swapping").

The exact transform is not public: the code release trains on each trajectory plus two colour-
swapped copies whose ResNet features were precomputed (``feat_conv_colorSwap{1,2}.pt``), without the
script that made them. This is the interpretation: one permutation of the RGB channels, drawn
uniformly from the five that are not the identity (the original frames are the un-swapped copy),
applied to every frame of a trajectory. MOCA caches ResNet features, so the swap is applied to the
raw frames before feature extraction, and the swapped copies' features are cached alongside.
"""

from __future__ import annotations

import itertools

import numpy as np

#: The RGB channel permutations other than the identity.
SWAPS = tuple(p for p in itertools.permutations(range(3)) if p != (0, 1, 2))


def colour_swap(frames, rng: np.random.Generator):
    """``frames`` (T, H, W, 3), numpy or torch, with one drawn channel permutation applied to all."""
    return frames[..., list(SWAPS[rng.integers(len(SWAPS))])]
