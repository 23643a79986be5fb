"""Instance association in time (MOCA Sec. 3.2.2, eq. 5).

The VPM predicts a target class c_t; the instance segmenter gives masks, confidences and classes.
Among the instances of c_t, MOCA picks

    î = argmax_i s_i            if c_t ≠ c_{t-1}   ('confidence based')
    î = argmin_i ‖d_i − d*_{t-1}‖ if c_t = c_{t-1}   ('association based')

with d_i a mask's centre and d*_{t-1} the centre of the mask chosen last. As in the code release,
the state is that of the last interaction that produced a mask: navigation steps and steps with no
instance of c_t (which give an empty mask) leave it as it was; a new episode starts from ``None``.
Centres are the mean (row, column) of a mask's pixels; masks without pixels are not candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AssociationState:
    """The class and mask centre (row, column) chosen at the last interaction."""

    class_id: int
    centre: tuple[float, float]


def _numpy(x) -> np.ndarray:
    """A numpy view of an array or a (possibly GPU, grad-tracking) torch tensor."""
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x)


def _centre(mask: np.ndarray) -> np.ndarray:
    return np.argwhere(mask).mean(axis=0)


def _candidates(masks: np.ndarray, classes: np.ndarray, target_class: int) -> np.ndarray:
    """Indices of the non-empty instances of ``target_class``."""
    return np.flatnonzero((classes == target_class) & masks.reshape(len(masks), -1).any(axis=1))


def choose_instance(
    masks, scores, classes, target_class: int, previous: AssociationState | None
) -> tuple[np.ndarray | None, AssociationState | None]:
    """The interaction mask for ``target_class`` by eq. 5, and the state for the next interaction.

    ``masks`` (N, H, W) (read as mask ≠ 0), ``scores`` (N,) and ``classes`` (N,) are the
    segmenter's instances (numpy arrays or torch tensors). Returns a (H, W) bool mask, or ``None``
    with ``previous`` unchanged when no instance of the class is detected.
    """
    masks = _numpy(masks).astype(bool)
    scores, classes = _numpy(scores), _numpy(classes)
    candidates = _candidates(masks, classes, target_class)
    if len(candidates) == 0:
        return None, previous
    if previous is None or previous.class_id != target_class:
        best = candidates[np.argmax(scores[candidates])]
    else:
        distances = [np.linalg.norm(_centre(masks[i]) - previous.centre) for i in candidates]
        best = candidates[int(np.argmin(distances))]
    row, col = _centre(masks[best])
    return masks[best], AssociationState(int(target_class), (float(row), float(col)))


def random_instance(masks, classes, target_class: int, rng: np.random.Generator) -> np.ndarray | None:
    """A uniformly drawn instance of ``target_class`` (Table 3's "w/o I.A.T." ablation), or ``None``."""
    masks = _numpy(masks).astype(bool)
    candidates = _candidates(masks, _numpy(classes), target_class)
    if len(candidates) == 0:
        return None
    return masks[rng.choice(candidates)]
