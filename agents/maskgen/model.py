"""The mask generator: a ResNet-18 semantic segmenter with an instance-boundary head, split into instances.

MOCA takes its instance masks from a pre-trained Mask R-CNN. Neither pretrained weights nor torchvision
(whose detection ops Mask R-CNN needs) are available here, and a Mask R-CNN trained from scratch is too
heavy for a CPU, so this is a lighter stand-in that gives the same output (instance masks with a class and
a confidence) and trains from scratch on simulator frames:

1. the frame (uint8 RGB) is scaled to [0, 1], normalised with the ImageNet per-channel constants
   :data:`MEAN` / :data:`STD` and resized to ``input_size`` × ``input_size``;
2. a :class:`~agents.maskgen.resnet.ResNet18` gives the stem C1 (stride 2) and stages C2..C5; an
   FPN-style decoder (1×1 lateral convs, nearest-neighbour top-down sum, a 3×3 conv) merges C2..C5 at
   stride 4, where two heads predict per-pixel class logits over ``CLASS_VOCAB`` (0 = ``<<none>>``,
   background) and an instance-boundary logit (see :mod:`agents.maskgen.targets`);
3. a U-Net-style refinement path carries the stride-4 features up to the input's own resolution, joined by
   skip connections from the stem (stride 2) and from a 3×3 conv on the image itself (stride 1), and adds
   a per-pixel correction to both heads' (bilinearly upsampled) logits. The stride-4 heads alone cannot
   draw an object of a few pixels (a 3×3-pixel mug is under one cell); the fine path can. Both outputs
   are resized to the frame's size if it differs from ``input_size``;
4. :func:`decode_detections` takes the per-pixel argmax class, removes the predicted boundary pixels, splits
   each class into 4-connected components, gives each removed boundary pixel back to the nearest
   component of its class within :data:`REGROW_PIXELS`, drops components under ``min_pixels`` and scores
   each by the mean softmax probability of its class over its pixels.

The trained backbone is also the policies' frozen visual encoder: :meth:`MaskGenerator.encode`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage
from torch import nn

from agents.maskgen.resnet import STAGES, STEM, ResNet18
from moca_sim.data.datasets import CLASS_VOCAB
from moca_sim.errors import InvalidValueError

#: Per-channel RGB mean and standard deviation of ImageNet (torchvision's constants), applied to frames in [0, 1].
MEAN = (0.485, 0.456, 0.406)
STD = (0.229, 0.224, 0.225)
#: Default smallest instance kept, in pixels of the frame: a 128×128 frame shows a small object a few
#: metres away in under ten pixels, and ALFRED's rule can act on any mask that covers some of it.
MIN_PIXELS = 4
#: How far (pixels) a removed boundary pixel may be from a component of its class to be given back to it.
REGROW_PIXELS = 3


@dataclass(frozen=True)
class Detection:
    """One predicted instance: its mask at the frame's size, its CLASS_VOCAB index and name, and a score in (0, 1]."""

    mask: np.ndarray
    class_id: int
    class_name: str
    score: float


def _conv_relu(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(in_channels, out_channels, 3, padding=1, bias=False), nn.BatchNorm2d(out_channels),
                         nn.ReLU(inplace=True))


class MaskGenerator(nn.Module):
    """ResNet-18 backbone + FPN-style decoder at stride 4 + class and boundary heads, refined at stride 2 and 1
    by a U-Net-style skip path (see the module docstring).

    ``width`` scales the backbone's and the decoder's channels (1.0: the exact ResNet-18, a 128-channel
    decoder, a 32-channel fine path); ``input_size`` is the square size every frame is resized to.
    """

    def __init__(self, n_classes: int = len(CLASS_VOCAB), width: float = 1.0, input_size: int = 224):
        super().__init__()
        if not 2 <= n_classes <= len(CLASS_VOCAB):
            raise InvalidValueError(
                f"n_classes must be in [2, {len(CLASS_VOCAB)}] (CLASS_VOCAB's size), got {n_classes}"
            )
        if input_size < 32 or input_size % 32:
            raise InvalidValueError(f"input_size must be a positive multiple of 32, got {input_size}")
        self.n_classes, self.width, self.input_size = n_classes, width, input_size
        self.backbone = ResNet18(3, width)
        decoder = max(16, round(128 * width))
        self.lateral = nn.ModuleDict({s: nn.Conv2d(c, decoder, 1) for s, c in self.backbone.channels.items()})
        self.smooth = _conv_relu(decoder, decoder)
        self.class_head = nn.Sequential(_conv_relu(decoder, decoder), nn.Conv2d(decoder, n_classes, 1))
        self.boundary_head = nn.Sequential(_conv_relu(decoder, decoder), nn.Conv2d(decoder, 1, 1))
        fine = max(8, decoder // 4)
        self.fine_reduce = nn.Conv2d(decoder, fine, 1)  # stride-4 features, narrowed for the fine path
        self.stem_lateral = nn.Conv2d(self.backbone.channels["C2"], fine, 1)  # the stem has C2's width
        self.refine2 = _conv_relu(2 * fine, fine)  # stride 2: upsampled features + the stem
        self.fine_head = nn.Conv2d(fine, n_classes + 1, 1)  # corrections to the class and boundary logits
        nn.init.zeros_(self.fine_head.weight)  # start as the stride-4 heads alone
        nn.init.zeros_(self.fine_head.bias)
        self.register_buffer("mean", torch.tensor(MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(STD).view(1, 3, 1, 1), persistent=False)

    def _normalise(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 (or float in [0, 255]) [B, 3, H, W] → normalised float [B, 3, input_size, input_size]."""
        x = (frames.to(self.mean.device, torch.float32) / 255 - self.mean) / self.std
        if x.shape[-2:] != (self.input_size, self.input_size):
            x = F.interpolate(x, size=(self.input_size, self.input_size), mode="bilinear", align_corners=False)
        return x

    def encode(self, frames: torch.Tensor) -> torch.Tensor:
        """The backbone's last stage [B, 512·width, input_size/32, input_size/32] (512×7×7 by default) of uint8 frames.

        As a frozen encoder, use an eval-mode model (:func:`~agents.maskgen.train.load_maskgen` gives one) under
        ``torch.no_grad()``, so batch norm keeps its trained statistics.
        """
        return self.backbone.encode(self._normalise(frames))

    def forward(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Class logits [B, n_classes, H, W] and boundary logits [B, 1, H, W] at the frames' own size H×W."""
        logits = F.interpolate(self.logits(frames), size=frames.shape[-2:], mode="bilinear", align_corners=False)
        return logits[:, :-1], logits[:, -1:]

    def logits(self, frames: torch.Tensor) -> torch.Tensor:
        """Class and boundary logits together, [B, n_classes + 1, input_size/2, input_size/2]: the network's own
        output, at stride 2 (training samples it at points rather than upsampling all of it, see
        :mod:`agents.maskgen.loss`)."""
        return self._decode(self.backbone.forward_features(self._normalise(frames)))

    def _decode(self, features: dict[str, torch.Tensor]) -> torch.Tensor:
        """:meth:`logits` from the backbone's stage outputs."""
        x = self.lateral[STAGES[-1]](features[STAGES[-1]])
        for stage in reversed(STAGES[:-1]):
            lateral = self.lateral[stage](features[stage])
            x = lateral + F.interpolate(x, size=lateral.shape[-2:], mode="nearest")
        x = self.smooth(x)
        coarse = torch.cat([self.class_head(x), self.boundary_head(x)], 1)  # stride 4
        stem = self.stem_lateral(features[STEM])
        fine = self.refine2(torch.cat([F.interpolate(self.fine_reduce(x), size=stem.shape[-2:], mode="bilinear",
                                                     align_corners=False), stem], 1))
        return F.interpolate(coarse, size=fine.shape[-2:], mode="bilinear", align_corners=False) + self.fine_head(fine)

    def predict(self, frames, min_pixels: int = MIN_PIXELS, boundary_threshold: float = 0.5) -> list[list[Detection]]:
        """The detections of each frame, best score first; ``frames`` uint8 [B, 3, H, W] or one [H, W, 3]
        (numpy or torch)."""
        return [d for d, _ in self.predict_with_probs(frames, min_pixels, boundary_threshold)]

    def predict_with_probs(self, frames, min_pixels: int = MIN_PIXELS,
                           boundary_threshold: float = 0.5) -> list[tuple[list[Detection], np.ndarray]]:
        """Each frame's detections (as :meth:`predict`) and its class probabilities [C, H, W] (float32),
        from one forward pass: what :func:`peak_region` needs when a class has no detection."""
        frames = _as_batch(frames)
        with evaluating(self):
            class_logits, boundary_logits = self(frames)
        return [
            (decode_detections(c, b, min_pixels, boundary_threshold), c.float().softmax(0).cpu().numpy())
            for c, b in zip(class_logits, boundary_logits, strict=True)
        ]

    def predict_with_features(self, frames, min_pixels: int = MIN_PIXELS, boundary_threshold: float = 0.5
                              ) -> tuple[list[list[Detection]], torch.Tensor]:
        """Each frame's detections (as :meth:`predict`) and the backbone's last stage (as :meth:`encode`), from
        one pass of the backbone: a frozen encoder that detects as well (SCoA's view features)."""
        frames = _as_batch(frames)
        with evaluating(self):
            features = self.backbone.forward_features(self._normalise(frames))
            logits = F.interpolate(self._decode(features), size=frames.shape[-2:], mode="bilinear",
                                   align_corners=False)
        detections = [decode_detections(c, b, min_pixels, boundary_threshold)
                      for c, b in zip(logits[:, :-1], logits[:, -1:], strict=True)]
        return detections, features[STAGES[-1]]


def _as_batch(frames) -> torch.Tensor:
    """Frames as a [B, 3, H, W] tensor: given so, or one [H, W, 3] frame (numpy or torch)."""
    frames = torch.as_tensor(frames)
    if frames.ndim == 3 and frames.shape[-1] == 3:
        frames = frames.permute(2, 0, 1)[None]
    if frames.ndim != 4 or frames.shape[1] != 3:
        raise InvalidValueError(f"frames must be [B, 3, H, W] or [H, W, 3], got shape {tuple(frames.shape)}")
    return frames


@contextmanager
def evaluating(model: nn.Module) -> Iterator[None]:
    """Run ``model`` in eval mode without gradients, then restore its train/eval mode."""
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            yield
    finally:
        model.train(was_training)


def decode_detections(class_logits: torch.Tensor, boundary_logits: torch.Tensor, min_pixels: int = MIN_PIXELS,
                      boundary_threshold: float = 0.5) -> list[Detection]:
    """The instances of one frame from its class logits [C, H, W] and boundary logits [1, H, W], best score first."""
    probs = class_logits.detach().float().softmax(0).cpu().numpy()
    classes = probs.argmax(0)
    boundary = torch.sigmoid(boundary_logits.detach().float()[0]).cpu().numpy() > boundary_threshold
    out = []
    for c in np.unique(classes):
        if c == 0:
            continue
        region = classes == c
        labels, n = ndimage.label(region & ~boundary)
        if n == 0:
            continue
        if (region & boundary).any():  # boundary pixels of this class join its nearest component, if close
            distance, (rows, cols) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
            labels = np.where(region & (distance <= REGROW_PIXELS), labels[rows, cols], 0)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        for k in np.flatnonzero(sizes[1:] >= min_pixels) + 1:
            mask = labels == k
            out.append(Detection(mask, int(c), CLASS_VOCAB[c], float(probs[c][mask].mean())))
    return sorted(out, key=lambda d: -d.score)


def peak_region(class_probs: np.ndarray, relative: float = 0.5) -> np.ndarray | None:
    """The connected region around the most probable pixel of one class's probability map [H, W],
    where the probability is at least ``relative`` of that peak; None if the map is all zero.

    The fallback mask for a class the generator found no instance of: a small object whose pixels
    never win the per-pixel argmax (the counter or the floor around it is likelier) still raises
    its own class's probability where it lies.
    """
    if not 0.0 < relative <= 1.0:
        raise InvalidValueError(f"relative must be in (0, 1], got {relative!r}")
    peak = np.unravel_index(int(np.argmax(class_probs)), class_probs.shape)
    if class_probs[peak] <= 0:
        return None
    labels, _ = ndimage.label(class_probs >= relative * class_probs[peak])
    return labels == labels[peak]
