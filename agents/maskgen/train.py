"""Training the mask generator from scratch on simulator frames with ground-truth instances, resumably.

:func:`train_maskgen` trains a :class:`~agents.maskgen.model.MaskGenerator` on the ``train`` split's
frames: those of its expert trials (:class:`~moca_sim.data.datasets.FrameDataset`, every
``trial_frame_every``-th), and those rendered near objects of every class
(:class:`~moca_sim.data.perception.PerceptionFrames`, ``moca-sim perception-frames``), as
``sources`` says. Adam, its learning rate constant or on a cosine from ``lr`` to 0 over the run
(``lr_schedule``), minimises

    loss = Σ w·CE(class logits, semantic map) / Σ w + boundary_weight · BCE(boundary logit, boundary map),

the cross-entropy *size-weighted* (``w``, :func:`~agents.maskgen.targets.pixel_weights`: a small
object's pixels count more, so that it is not lost among the floor and the cabinets) and the BCE
with ``pos_weight = boundary_pos_weight`` because boundary pixels are rare. Both are computed at
the network's own output resolution, stride 2 of ``image_size``, with targets made there
(:func:`~agents.maskgen.targets.make_targets`, which keeps every small object's cell) when the
frame size is a multiple of it, else at the frame's size. Frames are flipped left-right at random
(``flip``).

Everything lives in ``out_dir``: ``log.csv`` (one row per step: ``step, epoch, lr, loss,
class_loss, boundary_loss, seconds``, the last being training time summed over resumed runs) and
the same scalars for TensorBoard in ``tensorboard/`` (:class:`agents.runs.TrainingLog`),
``checkpoint.pt`` (written every ``save_every`` steps, at the end of every epoch and when
``max_steps`` stops a run, to a temporary file then renamed, so it is never half-written) and
``metrics.json`` (the final :func:`~agents.maskgen.metrics.evaluate_masks`). The shuffle of epoch
e is a pure function of (seed, e) and the flips of step s of (seed, s), so a run resumed from its
checkpoint continues exactly where it stopped, mid-epoch included.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch.utils.data import ConcatDataset, DataLoader, Dataset, Subset

from agents import runs
from agents.maskgen.metrics import evaluate_masks
from agents.maskgen.model import MaskGenerator
from agents.maskgen.targets import make_targets
from moca_sim.data.datasets import FrameDataset
from moca_sim.data.perception import PerceptionFrames
from moca_sim.errors import InvalidValueError, UnknownNameError

#: The ``kind`` tag of a mask-generator checkpoint.
KIND = "maskgen"
LOG_COLUMNS = ("step", "epoch", "lr", "loss", "class_loss", "boundary_loss", "seconds")
#: Where training frames come from: the expert trials' frames, and frames rendered near objects.
SOURCES = ("trials", "perception")
LR_SCHEDULES = ("constant", "cosine")
#: Random streams of :func:`agents.runs.seeded_generator`: the epoch's shuffle and the step's flips.
_SHUFFLE, _FLIP = 0, 1


@dataclass(frozen=True)
class MaskgenConfig:
    """Training settings; the defaults are :data:`PAPER`'s.

    ``image_size`` and ``width`` are the model's (:class:`MaskGenerator` ``input_size`` and ``width``);
    ``max_steps`` (None: no cap) caps the optimiser steps, counted over resumed runs too (the cosine
    schedule spans ``epochs`` whatever the cap, so a capped run resumed goes on as one run);
    ``save_every`` steps a checkpoint is written; ``num_workers`` are the DataLoader's;
    ``boundary_weight`` and ``boundary_pos_weight`` weigh the boundary loss and its positive pixels;
    ``sources`` (:data:`SOURCES`) and ``trial_frame_every`` choose the training frames; ``eval_splits``
    (those the dataset has are evaluated, each under its name in ``metrics.json``) and
    ``eval_max_frames`` (per split) choose the final evaluation's frames.
    """

    image_size: int = 224
    width: float = 1.0
    batch_size: int = 16
    lr: float = 1e-3
    lr_schedule: str = "cosine"
    epochs: int = 20
    max_steps: int | None = None
    save_every: int = 500
    seed: int = 123
    num_workers: int = 0
    boundary_weight: float = 1.0
    boundary_pos_weight: float = 5.0
    flip: bool = True
    sources: tuple[str, ...] = ("trials", "perception")
    trial_frame_every: int = 1
    eval_splits: tuple[str, ...] = ("valid_seen", "valid_unseen")
    eval_max_frames: int | None = 500

    def __post_init__(self) -> None:
        if self.lr_schedule not in LR_SCHEDULES:
            raise UnknownNameError("learning-rate schedule", self.lr_schedule, LR_SCHEDULES)
        for source in self.sources:
            if source not in SOURCES:
                raise UnknownNameError("frame source", source, SOURCES)
        if not self.sources:
            raise InvalidValueError(f"sources must name at least one of {', '.join(SOURCES)}")
        if self.trial_frame_every < 1:
            raise InvalidValueError(f"trial_frame_every must be at least 1, got {self.trial_frame_every}")


#: MOCA-like: the exact ResNet-18 at MOCA's 224×224 encoder input, MOCA's seed 123. MOCA's Mask R-CNN was
#: pretrained and its training settings are not in our reference, so batch, learning rate (higher than
#: MOCA's policy's 1e-4, since this trains from scratch) and epochs are our choice; meant for a GPU.
PAPER = MaskgenConfig()
#: Half-width ResNet-18 at 128×128 on every 4th frame of the trials and on the perception frames; epochs
#: sized for a dataset of about 2,000 trials (16,000 perception frames): hours on 2 cores.
CPU = MaskgenConfig(image_size=128, width=0.5, batch_size=8, epochs=3, trial_frame_every=4, eval_max_frames=500)


def training_frames(root: str | Path, config: MaskgenConfig) -> Dataset:
    """The ``train`` split's frames from ``config.sources``, in a fixed order."""
    parts = []
    if "trials" in config.sources:
        trials = FrameDataset(root, "train")
        parts.append(Subset(trials, range(0, len(trials), config.trial_frame_every)))
    if "perception" in config.sources:
        parts.append(PerceptionFrames(root, "train"))
    return ConcatDataset(parts)


class _TargetFrames(Dataset):
    """Frames with their targets at ``stride``: (frame uint8 [3, H, W], semantic long, boundary bool, weight float)."""

    def __init__(self, frames: Dataset, stride: int):
        self.frames, self.stride = frames, stride

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, ...]:
        item = self.frames[i]
        targets = make_targets(item, self.stride)
        return item["frame"], targets["semantic"], targets["boundary"], targets["weight"]


def target_stride(model: MaskGenerator, frame_size: tuple[int, int]) -> int:
    """The stride at which targets match ``model.logits`` for frames of ``frame_size``; 0 if none does
    (then the loss is taken on logits upsampled to the frame)."""
    out = model.input_size // 2
    h, w = frame_size
    return h // out if h == w and h % out == 0 else 0


def loss_terms(model: MaskGenerator, frames, semantic, boundary, weight, stride: int, pos_weight: torch.Tensor):
    """The size-weighted class loss and the boundary loss of one batch (see the module docstring)."""
    if stride:
        logits = model.logits(frames)
        class_logits, boundary_logits = logits[:, :-1], logits[:, -1:]
    else:
        class_logits, boundary_logits = model(frames)
    ce = F.cross_entropy(class_logits, semantic, reduction="none")
    class_loss = (ce * weight).sum() / weight.sum()
    boundary_loss = F.binary_cross_entropy_with_logits(boundary_logits[:, 0], boundary.float(), pos_weight=pos_weight)
    return class_loss, boundary_loss


def read_checkpoint(path: str | Path) -> dict:
    """A mask-generator checkpoint (on the CPU); a file of another kind is an error naming both kinds."""
    return runs.read_checkpoint(path, KIND)


def load_maskgen(path: str | Path) -> MaskGenerator:
    """The trained :class:`MaskGenerator` of a checkpoint, in eval mode."""
    return maskgen_from_checkpoint(read_checkpoint(path))


def maskgen_from_checkpoint(ckpt: dict) -> MaskGenerator:
    """The trained :class:`MaskGenerator` of a checkpoint dict already read (as a policy checkpoint embeds one),
    in eval mode."""
    model = MaskGenerator(ckpt["n_classes"], ckpt["config"]["width"], ckpt["config"]["image_size"])
    model.load_state_dict(ckpt["model"])
    return model.eval()


def _flip(tensors: list[torch.Tensor], generator: torch.Generator) -> list[torch.Tensor]:
    """Mirror a random half of the batch left-right (frames and targets alike)."""
    chosen = torch.rand(len(tensors[0]), generator=generator) < 0.5
    return [torch.where(chosen.view(-1, *[1] * (t.ndim - 1)), t.flip(-1), t) for t in tensors]


def train_maskgen(data_root: str | Path, out_dir: str | Path, config: MaskgenConfig = CPU, resume: bool = True,
                  progress: bool = True) -> dict:
    """Train a mask generator into ``out_dir``; its final step, epochs done, last loss and evaluation.

    With ``resume`` a checkpoint in ``out_dir`` is continued (its ``width`` and ``image_size`` must be
    ``config``'s; the other settings may change, ``max_steps`` and ``epochs`` to train further); without
    it training starts afresh and overwrites ``out_dir``'s files.
    """
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(config.seed)
    ckpt_path = out / runs.CHECKPOINT
    resuming = resume and ckpt_path.exists()
    ckpt = read_checkpoint(ckpt_path) if resuming else None
    # a run resumed goes on with its own class count (one begun before CLASS_VOCAB grew keeps its classes)
    model = MaskGenerator(*((ckpt["n_classes"],) if resuming else ()), width=config.width, input_size=config.image_size)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
    state = {"epoch": 0, "batch": 0, "step": 0, "seconds": 0.0, "loss": None}
    if resuming:
        for field in ("width", "image_size"):
            if ckpt["config"][field] != getattr(config, field):
                raise InvalidValueError(f"{ckpt_path} was trained with {field}={ckpt['config'][field]}, not "
                                        f"{getattr(config, field)}; use that or another out_dir")
        model.load_state_dict(ckpt["model"])
        if ckpt.get("optimizer") is not None:  # a reference checkpoint has none: Adam starts afresh
            optimizer.load_state_dict(ckpt["optimizer"])
        state = {k: ckpt[k] for k in state}

    def save() -> None:
        runs.save_atomic({"kind": KIND, "model": model.state_dict(), "optimizer": optimizer.state_dict(), **state,
                      "n_classes": model.n_classes, "config": asdict(config)}, ckpt_path)

    frames = training_frames(data_root, config)
    stride = target_stride(model, tuple(frames[0]["frame"].shape[-2:]))
    dataset = _TargetFrames(frames, stride or 1)
    per_epoch = math.ceil(len(dataset) / config.batch_size)
    total = config.epochs * per_epoch if config.max_steps is None else min(config.max_steps, config.epochs * per_epoch)
    pos_weight = torch.tensor(config.boundary_pos_weight)

    def lr_at(step: int) -> float:
        if config.lr_schedule == "constant":
            return config.lr
        span = config.epochs * per_epoch  # the planned run: a max_steps cap stops it, it does not reshape it
        return 0.5 * config.lr * (1 + math.cos(math.pi * min(step, span) / span))
    model.train()
    with (
        runs.TrainingLog(out, LOG_COLUMNS, state["step"] if resuming else None) as log,
        tqdm(total=total, initial=min(state["step"], total), disable=not progress, desc="maskgen", unit="step") as bar,
    ):
        while state["epoch"] < config.epochs and state["step"] < total:
            order = torch.randperm(len(dataset), generator=runs.seeded_generator(config.seed, _SHUFFLE, state["epoch"]))
            todo = order[state["batch"] * config.batch_size:].tolist()
            t0 = time.perf_counter()
            for batch in DataLoader(dataset, config.batch_size, sampler=todo, num_workers=config.num_workers):
                if config.flip:
                    batch = _flip(batch, runs.seeded_generator(config.seed, _FLIP, state["step"]))
                for group in optimizer.param_groups:
                    group["lr"] = lr_at(state["step"])
                class_loss, boundary_loss = loss_terms(model, *batch, stride, pos_weight)
                loss = class_loss + config.boundary_weight * boundary_loss
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                state["step"] += 1
                state["batch"] += 1
                state["seconds"] += time.perf_counter() - t0  # this step's loading and computing
                t0 = time.perf_counter()
                state["loss"] = loss.item()
                log.write({"step": state["step"], "epoch": state["epoch"], "lr": f"{lr_at(state['step'] - 1):.3g}",
                           "loss": f"{state['loss']:.6f}", "class_loss": f"{class_loss.item():.6f}",
                           "boundary_loss": f"{boundary_loss.item():.6f}", "seconds": f"{state['seconds']:.3f}"})
                bar.update(1)
                bar.set_postfix(loss=f"{state['loss']:.4f}", epoch=state["epoch"])
                if state["step"] >= total:
                    break
                if state["step"] % config.save_every == 0:
                    save()
            if state["batch"] >= per_epoch:
                state["epoch"] += 1
                state["batch"] = 0
            save()
    metrics = {"step": state["step"], "epoch": state["epoch"], "loss": state["loss"],
               "train_seconds": round(state["seconds"], 1)}
    for split in config.eval_splits:
        if (Path(data_root) / split).is_dir():
            metrics[split] = evaluate_masks(model, data_root, split, config.eval_max_frames)
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
