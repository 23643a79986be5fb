"""MOCA's mask generator, trained from scratch: instance masks for interaction and the frozen visual encoder.

MOCA's visual perception module asks a pretrained Mask R-CNN for the instances of a predicted class, and
its policies see frozen ResNet-18 features (512×7×7 from 224×224 frames). No pretrained weights or
torchvision are available here and Mask R-CNN is too heavy to train from scratch on a CPU, so the mask
generator is a ResNet-18 semantic segmenter with an instance-boundary head whose class map is split into
instances (see :mod:`agents.maskgen.model`); its trained backbone is the policies' encoder
(:meth:`MaskGenerator.encode`).

- ``resnet``: :class:`ResNet18` in plain torch (torchvision's layout and parameter names).
- ``model``: :class:`MaskGenerator`, :class:`Detection` and :func:`decode_detections`.
- ``targets``: the semantic and boundary targets of a FrameDataset item.
- ``train``: :class:`MaskgenConfig` with the :data:`CPU` and :data:`PAPER` presets, :func:`train_maskgen`
  and :func:`load_maskgen`.
- ``metrics``: :func:`evaluate_masks` (semantic mIoU and instance best-IoU, recall and precision at 0.5).
"""

from agents.maskgen.metrics import evaluate_masks
from agents.maskgen.model import Detection, MaskGenerator, decode_detections
from agents.maskgen.resnet import ResNet18
from agents.maskgen.targets import boundary_map, make_targets, semantic_map
from agents.maskgen.train import CPU, PAPER, MaskgenConfig, load_maskgen, read_checkpoint, train_maskgen

__all__ = [
    "CPU",
    "PAPER",
    "Detection",
    "MaskGenerator",
    "MaskgenConfig",
    "ResNet18",
    "boundary_map",
    "decode_detections",
    "evaluate_masks",
    "load_maskgen",
    "make_targets",
    "read_checkpoint",
    "semantic_map",
    "train_maskgen",
]
