"""MOCA's object-centric interaction mask (Sec. 3.2): the mask generator's instance of a target class.

Given the class an interaction targets, the mask generator's detections of that class in the frame
are associated in time by eq. 5 (:func:`~agents.moca.association.choose_instance`), or one is drawn
at random (the "w/o instance association" ablation). With no detection of the class, the region
around the peak of its probability (:func:`~agents.maskgen.model.peak_region`) stands in: it finds
small objects the per-pixel argmax misses. Trained MOCA (its predicted class) and the expert's
actions with learned masks (the expert's target class) both choose masks here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from agents.maskgen.model import MaskGenerator, peak_region
from agents.moca.association import AssociationState, choose_instance, random_instance

#: How a class's instance is chosen among its detections.
ASSOCIATIONS = ("time", "random")


@dataclass(frozen=True)
class ClassMask:
    """The chosen mask ((H, W) bool; all False when nothing was found), the association state for the
    next interaction, and how the mask was found (``""``, ``", not detected: its peak region"`` or
    ``", not detected"``), for an action's note."""

    mask: np.ndarray
    associated: AssociationState | None
    how: str


def class_mask(maskgen: MaskGenerator, pixels: torch.Tensor, target: int, associated: AssociationState | None,
               association: str = "time", rng: np.random.Generator | None = None) -> ClassMask:
    """The mask of class ``target`` (an index of ``CLASS_VOCAB``) in the frame ``pixels`` ((1, 3, H, W)
    uint8), chosen by ``association`` (:data:`ASSOCIATIONS`; ``"random"`` draws with ``rng``) given the
    state ``associated`` of the last interaction."""
    ((detections, class_probs),) = maskgen.predict_with_probs(pixels)
    mask = None
    if detections:
        masks = np.stack([d.mask for d in detections])
        classes = np.array([d.class_id for d in detections])
        if association == "time":
            mask, associated = choose_instance(masks, np.array([d.score for d in detections]), classes, target,
                                               associated)
        else:
            mask = random_instance(masks, classes, target, rng)
    if mask is not None:
        return ClassMask(mask, associated, "")
    mask = peak_region(class_probs[target])
    if mask is None:
        return ClassMask(np.zeros(pixels.shape[-2:], bool), associated, ", not detected")
    return ClassMask(mask, associated, ", not detected: its peak region")
