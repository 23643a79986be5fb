"""Training targets of the mask generator, built from a :class:`~moca_sim.data.datasets.FrameDataset` item.

- ``semantic`` long [H, W]: the :data:`~moca_sim.data.datasets.CLASS_VOCAB` index of the object seen at
  each pixel (``classes[instances]``), 0 (``<<none>>``) where nothing is (``instances == -1``).
- ``boundary`` bool [H, W]: the pixels of an object whose 4-neighbour (up, down, left or right) is a
  *different instance of the same class*. Both sides of such an edge are marked, so the line is two pixels
  wide. Edges against nothing or against another class are *not* boundaries: the class map already
  separates those, and cutting them too would break thin objects (a sink's rim around its basin) into
  pieces; the boundary map only has to cut apart touching instances of one class (cabinets side by side).
"""

from __future__ import annotations

import torch


def semantic_map(instances: torch.Tensor, classes: torch.Tensor) -> torch.Tensor:
    """The class index of each pixel: ``classes[instances]``, 0 where ``instances`` is −1."""
    table = torch.cat([classes.new_zeros(1), classes.long()])  # index 0 stands for −1 (nothing)
    return table[instances.long() + 1]


def boundary_map(instances: torch.Tensor, semantic: torch.Tensor) -> torch.Tensor:
    """Pixels of an object with a 4-neighbour that is another instance of its class (both sides of each edge)."""
    out = torch.zeros(instances.shape, dtype=torch.bool, device=instances.device)
    for dim in (0, 1):
        n = instances.shape[dim] - 1
        first, second = (slice(None),) * dim + (slice(0, n),), (slice(None),) * dim + (slice(1, None),)
        edge = (instances[first] != instances[second]) & (semantic[first] == semantic[second]) & (semantic[first] > 0)
        out[first] |= edge
        out[second] |= edge
    return out


def make_targets(item: dict) -> dict[str, torch.Tensor]:
    """``{"semantic": long [H, W], "boundary": bool [H, W]}`` for a FrameDataset item."""
    semantic = semantic_map(item["instances"], item["classes"])
    return {"semantic": semantic, "boundary": boundary_map(item["instances"], semantic)}
