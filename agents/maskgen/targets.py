"""Training targets of the mask generator, built from a :class:`~moca_sim.data.datasets.FrameDataset` item.

- ``semantic`` long [H, W]: the :data:`~moca_sim.data.datasets.CLASS_VOCAB` index of the object seen at
  each pixel (``classes[instances]``), 0 (``<<none>>``) where nothing is (``instances == -1``).
- ``boundary`` bool [H, W]: the pixels of an object whose 4-neighbour (up, down, left or right) is a
  *different instance of the same class*. Both sides of such an edge are marked, so the line is two pixels
  wide. Edges against nothing or against another class are *not* boundaries: the class map already
  separates those, and cutting them too would break thin objects (a sink's rim around its basin) into
  pieces; the boundary map only has to cut apart touching instances of one class (cabinets side by side).
- ``weight`` float [H, W]: how much each pixel counts in the class loss. An object's pixels weigh
  ``clip(sqrt(REF_AREA · H·W / area), 1, MAX_WEIGHT)``, ``area`` being its instance's pixels in the
  frame; nothing weighs 1. Unweighted, a cabinet of 2,000 pixels outweighs a 10-pixel key 200 to 1;
  weighted, by 200 / 10 = 20 to 1 at most, so small objects are not lost in the loss.

At a ``stride`` > 1 (the mask generator's output is at stride 2) the targets are made at the coarser
resolution: each ``stride`` × ``stride`` block of the instance map takes the *smallest* instance
(in the frame) among its pixels, so an object of two pixels still has its cell; ``weight`` keeps
the areas measured in the full frame.
"""

from __future__ import annotations

import torch

from moca_sim.errors import InvalidValueError

#: The area (a fraction of the frame: 1,000 pixels of a 128×128 frame) above which an object's pixels weigh 1.
REF_AREA = 0.06
#: The most a pixel of a small object weighs.
MAX_WEIGHT = 10.0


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


def downsample_instances(instances: torch.Tensor, stride: int) -> torch.Tensor:
    """The instance map [H, W] at ``stride``: each block's smallest instance (−1 only where a block has none)."""
    if stride == 1:
        return instances
    h, w = instances.shape
    if h % stride or w % stride:
        raise InvalidValueError(f"an instance map of {h}×{w} cannot be cut into {stride}×{stride} blocks")
    ids = instances.long() + 1  # 0: nothing
    area = torch.bincount(ids.flatten())
    key = torch.where(ids > 0, area[ids], area.new_tensor(h * w + 1))  # nothing comes last
    blocks = lambda t: t.view(h // stride, stride, w // stride, stride).permute(0, 2, 1, 3).reshape(  # noqa: E731
        h // stride, w // stride, stride * stride)
    pick = blocks(key).argmin(-1, keepdim=True)
    return (blocks(ids).gather(-1, pick)[..., 0] - 1).to(instances.dtype)


def pixel_weights(instances: torch.Tensor, stride: int = 1) -> torch.Tensor:
    """Each pixel's weight in the class loss (see the module docstring), at ``stride``."""
    ids = instances.long() + 1
    area = torch.bincount(ids.flatten()).float()
    weight = (REF_AREA * instances.numel() / area.clamp(min=1)).sqrt().clamp(1.0, MAX_WEIGHT)
    weight[0] = 1.0  # nothing
    return weight[downsample_instances(instances, stride).long() + 1]


def make_targets(item: dict, stride: int = 1) -> dict[str, torch.Tensor]:
    """``{"semantic": long, "boundary": bool, "weight": float}``, each [H/stride, W/stride], for a FrameDataset item."""
    instances = downsample_instances(item["instances"], stride)
    semantic = semantic_map(instances, item["classes"])
    return {"semantic": semantic, "boundary": boundary_map(instances, semantic),
            "weight": pixel_weights(item["instances"], stride)}
