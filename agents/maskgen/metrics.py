"""How good a mask generator's masks are on a split's frames (:func:`evaluate_masks`).

Definitions (``min_pixels`` applies to ground truth and to detections alike):

- ``semantic_miou``: the per-pixel class map (argmax of the class logits) against the ground truth
  (:func:`~agents.maskgen.targets.semantic_map`); for each object class, IoU = intersection / union of
  its pixels summed over all the evaluated frames; the mean over object classes (not ``<<none>>``) whose
  union is non-empty. ``class_iou`` gives each of those classes' IoU by name.
- ``instance_mean_best_iou``: for each ground-truth instance of at least ``min_pixels`` pixels, the best
  IoU among the frame's detections of the same class (0 if none); their mean.
- ``instance_recall50`` / ``instance_precision50``: in each frame, detections and ground-truth instances
  of the same class are matched one-to-one, greedily by decreasing IoU, among pairs with IoU ≥ 0.5;
  recall = matches / ground-truth instances, precision = matches / detections, over all frames.

- ``by_size``: recall and precision at 0.5 by mask size, :data:`SIZES` (a ground-truth instance by
  its own pixels, a detection by its own), with the instances and detections counted in each;
- ``by_class``: the same by class (the ground truth's class; a detection's predicted class).

A ratio with nothing to count (no instance, no detection, no class) is 0; ``n_frames``,
``n_instances`` and ``n_detections`` say how much was counted.
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import islice
from pathlib import Path

import numpy as np
import torch

from agents.maskgen.model import MIN_PIXELS, MaskGenerator, decode_detections, evaluating
from agents.maskgen.targets import semantic_map
from moca_sim.data.datasets import CLASS_VOCAB, FrameDataset

#: Frames segmented at once.
BATCH = 8
#: Mask-size bins (pixels of the frame): name → [low, high).
SIZES = {"small (<100 px)": (0, 100), "medium (100-1000 px)": (100, 1000), "large (>=1000 px)": (1000, 10**9)}


def size_bin(pixels: int) -> str:
    """The :data:`SIZES` bin of a mask of ``pixels`` pixels."""
    return next(name for name, (lo, hi) in SIZES.items() if lo <= pixels < hi)


def _iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every mask of ``a`` [N, P] against every mask of ``b`` [M, P] (bool, flattened)."""
    inter = a.astype(np.float32) @ b.T.astype(np.float32)
    union = a.sum(1)[:, None] + b.sum(1)[None, :] - inter
    return inter / np.maximum(union, 1)


def _greedy_matches(iou: np.ndarray, threshold: float = 0.5) -> tuple[set[int], set[int]]:
    """The rows and columns that greedy one-to-one matching by decreasing IoU pairs, among pairs with
    IoU ≥ ``threshold``."""
    used_rows, used_cols = set(), set()
    pairs = sorted(zip(*np.nonzero(iou >= threshold), strict=True), key=lambda rc: -iou[rc])
    for r, c in pairs:
        if r not in used_rows and c not in used_cols:
            used_rows.add(r)
            used_cols.add(c)
    return used_rows, used_cols


class _Tally:
    """Ground-truth instances and detections counted, and matched, per key (a size bin or a class)."""

    def __init__(self):
        self.counts: dict[str, list[int]] = {}  # key → [instances, matched instances, detections, matched detections]

    def add(self, key: str, slot: int, matched: bool) -> None:
        row = self.counts.setdefault(key, [0, 0, 0, 0])
        row[slot] += 1
        row[slot + 1] += matched

    def table(self, order=None) -> dict[str, dict]:
        keys = order if order is not None else sorted(self.counts)
        return {k: {"recall50": _ratio(c[1], c[0]), "precision50": _ratio(c[3], c[2]), "n_instances": c[0],
                    "n_detections": c[2]} for k in keys for c in [self.counts.get(k, [0, 0, 0, 0])]}


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b else 0.0


def evaluate_masks(model: MaskGenerator, root: str | Path, split: str, max_frames: int | None = None,
                   min_pixels: int = MIN_PIXELS) -> dict:
    """The metrics of the module docstring over ``split``'s trial frames (``max_frames`` of them, evenly
    spaced, if given)."""
    dataset = FrameDataset(root, split)
    n = len(dataset) if max_frames is None else min(max_frames, len(dataset))
    indices = np.unique(np.linspace(0, len(dataset) - 1, n).round().astype(int)) if n else []
    return evaluate_frames(model, (dataset[int(i)] for i in indices), min_pixels)


def evaluate_frames(model: MaskGenerator, items: Iterable[dict], min_pixels: int = MIN_PIXELS) -> dict:
    """The metrics of the module docstring over frames given as FrameDataset items."""
    n_classes = len(CLASS_VOCAB)
    confusion = np.zeros((n_classes, n_classes), dtype=np.int64)  # [true class, predicted class] pixel counts
    best_ious, matches, n_detections, n_frames = [], 0, 0, 0
    sizes, classes = _Tally(), _Tally()
    items = iter(items)
    while batch := list(islice(items, BATCH)):
        n_frames += len(batch)
        with evaluating(model):
            class_logits, boundary_logits = model(torch.stack([item["frame"] for item in batch]))
        for item, logits, boundary in zip(batch, class_logits, boundary_logits, strict=True):
            truth = semantic_map(item["instances"], item["classes"]).numpy()
            predicted = logits.argmax(0).cpu().numpy()
            confusion += np.bincount((truth * n_classes + predicted).ravel(), minlength=n_classes**2).reshape(
                n_classes, -1
            )
            detections = decode_detections(logits, boundary, min_pixels)
            n_detections += len(detections)
            instances = item["instances"].numpy()
            ids, counts = np.unique(instances[instances >= 0], return_counts=True)
            keep = counts >= min_pixels
            ids, counts = ids[keep], counts[keep]
            gt_classes = item["classes"].numpy()[ids]
            for c in np.union1d(gt_classes, [d.class_id for d in detections]).astype(int):
                gt_rows = np.flatnonzero(gt_classes == c)
                dets = [d for d in detections if d.class_id == c]
                gt = np.stack([(instances == ids[r]).ravel() for r in gt_rows]) if len(gt_rows) else None
                iou = (_iou_matrix(gt, np.stack([d.mask.ravel() for d in dets])) if gt is not None and dets
                       else np.zeros((len(gt_rows), len(dets))))
                if len(gt_rows):
                    best_ious += list(iou.max(1)) if dets else [0.0] * len(gt_rows)
                rows, cols = _greedy_matches(iou)
                matches += len(rows)
                for k, r in enumerate(gt_rows):
                    sizes.add(size_bin(int(counts[r])), 0, k in rows)
                    classes.add(CLASS_VOCAB[c], 0, k in rows)
                for k, d in enumerate(dets):
                    sizes.add(size_bin(int(d.mask.sum())), 2, k in cols)
                    classes.add(CLASS_VOCAB[c], 2, k in cols)
    inter = np.diag(confusion)
    union = confusion.sum(0) + confusion.sum(1) - inter
    class_iou = {CLASS_VOCAB[c]: float(inter[c] / union[c]) for c in range(1, n_classes) if union[c]}
    return {
        "semantic_miou": float(np.mean(list(class_iou.values()))) if class_iou else 0.0,
        "instance_mean_best_iou": float(np.mean(best_ious)) if best_ious else 0.0,
        "instance_recall50": _ratio(matches, len(best_ious)),
        "instance_precision50": _ratio(matches, n_detections),
        "class_iou": class_iou,
        "by_size": sizes.table(list(SIZES)),
        "by_class": classes.table(),
        "n_frames": n_frames,
        "n_instances": len(best_ious),
        "n_detections": n_detections,
    }
