"""ALFRED's run-length encoding of interaction masks (``gen/utils/image_util.py``).

A mask is flattened row-major; each run of true pixels becomes ``[start_index, run_length]``.
"""

from __future__ import annotations

import numpy as np

from moca_sim.errors import InvalidValueError


def encode_mask(mask: np.ndarray) -> list[list[int]]:
    """The ``[[start, length], ...]`` runs of a boolean H×W mask."""
    flat = np.asarray(mask, dtype=bool).ravel()
    padded = np.concatenate(([False], flat, [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    starts, ends = edges[0::2], edges[1::2]
    return [[int(s), int(e - s)] for s, e in zip(starts, ends)]


def decode_mask(runs: list[list[int]], shape: tuple[int, int] = (300, 300)) -> np.ndarray:
    """The boolean mask of ALFRED runs, for a frame of ``shape`` (height, width)."""
    size = shape[0] * shape[1]
    flat = np.zeros(size, dtype=bool)
    for k, run in enumerate(runs):
        if len(run) != 2:
            raise InvalidValueError(f"mask run {k} must be [start, length], got {run!r}")
        start, length = int(run[0]), int(run[1])
        if start < 0 or length < 0 or start + length > size:
            raise InvalidValueError(f"mask run {k} {run!r} does not fit a {shape[0]}x{shape[1]} frame")
        flat[start:start + length] = True
    return flat.reshape(shape)


def mask_bbox(mask: np.ndarray) -> list[int]:
    """ALFRED's ``bbox`` of a mask: [x_min, y_min, x_max, y_max] in pixels."""
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        raise InvalidValueError("an empty mask has no bounding box")
    return [int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())]
