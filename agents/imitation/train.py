"""Training MOCA and the Seq2Seq baseline by imitation of the expert, on cached features, resumably.

:func:`train_policy` trains a :class:`~agents.moca.model.Moca` or :class:`~agents.seq2seq.model.Seq2Seq`
on every (trial, annotation) of the ``train`` split, teacher-forced, with Adam and a step decay of the
learning rate per epoch, minimising eq. 1 (:func:`~agents.moca.model.imitation_loss`). Its visual
input is the frozen mask generator's backbone, whose features are cached first (resuming,
:func:`~agents.moca.features.cache_features`) in ``<maskgen run>/features/``, shared by every
policy trained on that mask generator.

:func:`cache_policy_features` (``moca-sim features``) runs that step alone.

A run folder holds ``log.csv`` (one row per step: ``step, epoch, lr, loss`` and each loss term,
``seconds`` of training summed over resumed runs; an epoch's last row also has ``valid_loss`` and
``valid_action_accuracy``, teacher-forced on ``valid_split``; the same scalars for TensorBoard in
``tensorboard/``, :class:`agents.runs.TrainingLog`), ``checkpoint.pt`` (at the end of every
epoch and when ``max_steps`` stops a run, atomically) and ``metrics.json``. The checkpoint is
self-contained: the policy, its vocabulary, its config and the mask generator it was trained on
(whose backbone it needs at inference and whose detections MOCA's masks come from). The shuffle
of epoch e is a pure function of (seed, e) and the dropout of step s of (seed, s), so a resumed run
continues exactly where it stopped.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from agents import runs
from agents.imitation.ablations import ABLATIONS
from agents.imitation.batches import FeatureTrajectories, make_batch
from agents.maskgen.train import read_checkpoint as read_maskgen
from agents.moca.features import cache_features
from agents.moca.model import IGNORE, Moca, MocaConfig, valid_steps
from agents.seq2seq.model import Seq2Seq, Seq2SeqConfig
from moca_sim.data.datasets import ACTION_VOCAB, CLASS_VOCAB, build_language_vocab
from moca_sim.data.splits import check_split
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.language.vocab import Vocab

#: The policies this trains; also their checkpoints' ``kind``.
MODELS = ("moca", "seq2seq")
#: Colour-swapped copies cached per trial, as MOCA's release (``feat_conv_colorSwap{1,2}.pt``).
SWAPS = 2
LOG_COLUMNS = ("step", "epoch", "lr", "loss", "action", "class_", "mask", "subgoal", "progress", "seconds",
               "valid_loss", "valid_action_accuracy")
#: The columns TensorBoard shows under ``losses/`` (the total, eq. 1's terms and the validation loss); the
#: rest go under ``charts/``.
LOSS_COLUMNS = ("loss", "action", "class_", "mask", "subgoal", "progress", "valid_loss")
#: Random streams: the epoch's shuffle and the step's dropout (as torch's global seed, which dropout draws from).
_SHUFFLE, _DROPOUT = 0, 1


@dataclass(frozen=True)
class PolicyConfig:
    """A policy's training settings; the defaults are the MOCA release's (:data:`PAPER`).

    Sizes (``hidden`` per encoder direction, ``word_dim``, ``attn_dim``, ``num_filters``, ``frame_dim``
    for Seq2Seq's visual encoder, ``mask_size`` of the mask decoders) and the ablation switches
    (``dynamic_filters``, ``decoupled``, ``object_centric``, ``colour_swap``; MOCA only) pick the model.
    The learning rate ``lr`` is multiplied by ``lr_decay`` every ``decay_every`` epochs; ``max_steps``
    (None: no cap) caps optimiser steps over resumed runs; ``valid_split`` (None: none) is the split
    whose teacher-forced loss is logged each epoch.
    """

    hidden: int = 512
    word_dim: int = 100
    attn_dim: int = 128
    num_filters: int = 3
    frame_dim: int = 2500
    mask_size: int = 56
    dropout: float = 0.3
    dynamic_filters: bool = True
    decoupled: bool = True
    object_centric: bool = True
    colour_swap: bool = True
    batch_size: int = 4
    lr: float = 1e-4
    lr_decay: float = 0.1
    decay_every: int = 10
    epochs: int = 50
    max_steps: int | None = None
    seed: int = 123
    valid_split: str | None = "valid_seen"


#: The MOCA release's settings (Adam 1e-4 ×0.1 every 10 epochs, batch 4, 50 epochs, seed 123); meant for a GPU.
PAPER = PolicyConfig()
#: Sized for a 2-core CPU: a quarter-size network at a higher learning rate, trained for about 20 minutes.
CPU = PolicyConfig(hidden=128, word_dim=64, attn_dim=64, frame_dim=512, mask_size=32, batch_size=8, lr=1e-3,
                   decay_every=8, epochs=10)
CONFIGS = {"cpu": CPU, "paper": PAPER}


def with_ablation(config: PolicyConfig, ablation: str | None) -> PolicyConfig:
    """``config`` with one of :data:`ABLATIONS` switched off (None: unchanged)."""
    if ablation is None:
        return config
    if ablation not in ABLATIONS:
        raise UnknownNameError("ablation", ablation, tuple(ABLATIONS))
    return replace(config, **ABLATIONS[ablation])


def build_model(kind: str, config: PolicyConfig, vocab_size: int, visual: tuple[int, int],
                n_classes: int | None = None) -> torch.nn.Module:
    """A fresh ``kind`` network for features of ``visual`` = (channels, size); MOCA's class decoder over the first
    ``n_classes`` of ``CLASS_VOCAB`` (None: all of it; a checkpoint's own count, :func:`checkpoint_classes`)."""
    common = dict(vocab_size=vocab_size, n_actions=len(ACTION_VOCAB), word_dim=config.word_dim, hidden=config.hidden,
                  visual_channels=visual[0], visual_size=visual[1], dropout=config.dropout, mask_size=config.mask_size)
    if kind == "moca":
        n_classes = len(CLASS_VOCAB) if n_classes is None else n_classes
        return Moca(MocaConfig(n_classes=n_classes, num_filters=config.num_filters, attn_dim=config.attn_dim,
                               dynamic_filters=config.dynamic_filters, decoupled=config.decoupled,
                               object_centric=config.object_centric, **common))
    if kind == "seq2seq":
        return Seq2Seq(Seq2SeqConfig(frame_dim=config.frame_dim, **common))
    raise UnknownNameError("model", kind, MODELS)


def needs_masks(model: torch.nn.Module) -> bool:
    """Whether ``model`` predicts masks itself (a mask decoder) rather than a class."""
    return hasattr(model, "mask_head")


@dataclass
class Policy:
    """A trained policy as a checkpoint holds it: the network (eval mode), its vocabulary, its kind,
    its training config and the mask generator checkpoint dict it was trained on."""

    kind: str
    model: torch.nn.Module
    vocab: Vocab
    config: PolicyConfig
    maskgen: dict


def checkpoint_classes(ckpt: dict) -> int | None:
    """How many classes of ``CLASS_VOCAB`` a policy checkpoint's class decoder predicts: as it records them, else
    as its weights have them (a checkpoint trained before the vocabulary grew predicts its first classes, which
    kept their indices); None for a model without one."""
    if "n_classes" in ckpt:
        return int(ckpt["n_classes"])
    head = ckpt["model"].get("class_head.2.weight")
    return None if head is None else int(head.shape[0])


def load_policy(path: str | Path, kinds: tuple[str, ...] = MODELS) -> Policy:
    """The policy of a checkpoint written by :func:`train_policy`; another kind of file is an error naming both."""
    ckpt = runs.read_checkpoint(path, kinds)
    config = PolicyConfig(**ckpt["config"])
    model = build_model(ckpt["kind"], config, len(ckpt["vocab"]), tuple(ckpt["visual"]), checkpoint_classes(ckpt))
    model.load_state_dict(ckpt["model"])
    return Policy(ckpt["kind"], model.eval(), Vocab(ckpt["vocab"]), config, ckpt["maskgen"])


def features_dir(maskgen: str | Path) -> Path:
    """Where the features of the mask generator ``maskgen`` (a checkpoint file) are cached."""
    return Path(maskgen).resolve().parent / "features"


def cache_policy_features(data_root: str | Path, maskgen: str | Path, splits: tuple[str, ...] = ("train", "valid_seen"),
                          seed: int = PAPER.seed, progress: bool = True) -> Path:
    """Cache ``maskgen``'s backbone features of ``splits`` (those ``data_root`` has; resuming) with
    :data:`SWAPS` colour-swapped copies, in :func:`features_dir`; that folder."""
    read_maskgen(maskgen)  # a wrong file fails here, naming what it is
    out = features_dir(maskgen)
    for split in splits:
        if split == "train" or (Path(data_root) / split).is_dir():
            cache_features(data_root, split, Path(maskgen).resolve(), out, swaps=SWAPS, seed=seed, progress=progress)
    return out


def same_maskgen(a: dict, b: dict) -> bool:
    """Whether two mask generator checkpoints are the same training run's same state (its step, time and last
    loss), wherever each lies and in whichever precision: a float16 reference of a run counts as that run."""
    return all(a.get(k) == b.get(k) for k in ("step", "seconds", "loss"))


@torch.no_grad()
def _validate(model: torch.nn.Module, loader: DataLoader) -> dict:
    """Teacher-forced mean total loss per batch and action accuracy at the real steps."""
    was_training = model.training
    model.eval()
    total, batches, right, steps = 0.0, 0, 0, 0
    for batch in loader:
        outputs = model(batch, batch["interact"])
        total += model.loss(outputs, batch)["total"].item()
        batches += 1
        valid = valid_steps(batch["lengths"], batch["actions"].shape[1]) & (batch["actions"] != IGNORE)
        right += int((outputs["action_logits"].argmax(-1) == batch["actions"])[valid].sum())
        steps += int(valid.sum())
    model.train(was_training)
    return {"valid_loss": total / max(batches, 1), "valid_action_accuracy": right / max(steps, 1)}


def train_policy(kind: str, data_root: str | Path, maskgen: str | Path, out_dir: str | Path, config: PolicyConfig = CPU,
                 resume: bool = True, progress: bool = True) -> dict:
    """Train a ``kind`` policy (:data:`MODELS`) into ``out_dir``; its final step, epoch, losses and validation.

    ``maskgen`` is a mask-generator checkpoint (``moca-sim train maskgen``'s). With ``resume`` a
    checkpoint in ``out_dir`` is continued: its model and mask generator must be the ones asked for
    (``epochs`` and ``max_steps`` may grow to train further); without it training starts afresh.
    """
    from tqdm import tqdm

    if kind not in MODELS:
        raise UnknownNameError("model", kind, MODELS)
    if kind == "seq2seq" and not (config.dynamic_filters and config.decoupled and config.object_centric):
        raise InvalidValueError("the ablation switches are MOCA's; Seq2Seq has none of those parts to remove")
    if config.valid_split is not None:
        check_split(config.valid_split)
    data_root, out = Path(data_root), Path(out_dir)
    maskgen_ckpt = read_maskgen(maskgen)
    validating = config.valid_split is not None and (data_root / config.valid_split).is_dir()
    features = cache_policy_features(data_root, maskgen, ("train", config.valid_split) if validating else ("train",),
                                     config.seed, progress)

    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / runs.CHECKPOINT
    resuming = resume and ckpt_path.exists()
    previous = runs.read_checkpoint(ckpt_path, kind) if resuming else None
    vocab = Vocab(previous["vocab"]) if previous else build_language_vocab(data_root, "train")
    torch.manual_seed(config.seed)
    dataset = FeatureTrajectories(data_root, "train", features, vocab, masks=True, colour_swap=config.colour_swap,
                                  seed=config.seed)
    visual = tuple(dataset[0]["features"].shape[1:3])
    model = build_model(kind, config, len(vocab), visual, checkpoint_classes(previous) if previous else None)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
    state = {"epoch": 0, "batch": 0, "step": 0, "seconds": 0.0, "loss": None}
    if previous:
        for field in (f.name for f in fields(PolicyConfig)):
            if field not in ("epochs", "max_steps", "valid_split") and previous["config"][field] != getattr(
                config, field
            ):
                raise InvalidValueError(f"{ckpt_path} was trained with {field}={previous['config'][field]!r}, not "
                                        f"{getattr(config, field)!r}; use the same settings or another --out")
        if not same_maskgen(previous["maskgen"], maskgen_ckpt):
            raise InvalidValueError(
                f"{ckpt_path} was trained on the features of another mask generator than {maskgen} (one at step "
                f"{previous['maskgen'].get('step')}, not {maskgen_ckpt.get('step')}); use that one or another --out"
            )
        model.load_state_dict(previous["model"])
        if previous.get("optimizer") is not None:  # a reference checkpoint has none: Adam starts afresh
            optimizer.load_state_dict(previous["optimizer"])
        state = {k: previous[k] for k in state}
    masks = config.mask_size if needs_masks(model) else None

    def collate(items: list[dict]) -> dict:
        return make_batch(items, masks)

    def lr_at(epoch: int) -> float:
        return config.lr * config.lr_decay ** (epoch // config.decay_every)

    def save() -> None:
        runs.save_atomic({"kind": kind, "model": model.state_dict(), "optimizer": optimizer.state_dict(), **state,
                          "config": asdict(config), "vocab": vocab.words, "visual": list(visual),
                          **({"n_classes": model.config.n_classes} if kind == "moca" else {}),
                          "features": str(features), "maskgen": maskgen_ckpt | {"optimizer": None}}, ckpt_path)

    valid_loader = None
    if validating:
        valid = FeatureTrajectories(data_root, config.valid_split, features, vocab, masks=True, colour_swap=False,
                                    seed=config.seed)
        valid_loader = DataLoader(valid, config.batch_size, collate_fn=collate)
    per_epoch = math.ceil(len(dataset) / config.batch_size)
    total = config.epochs * per_epoch if config.max_steps is None else min(config.max_steps, config.epochs * per_epoch)
    model.train()
    last_valid: dict = {}
    with (
        runs.TrainingLog(out, LOG_COLUMNS, state["step"] if resuming else None, LOSS_COLUMNS) as log,
        tqdm(total=total, initial=min(state["step"], total), disable=not progress, desc=kind, unit="step") as bar,
    ):
        while state["epoch"] < config.epochs and state["step"] < total:
            for group in optimizer.param_groups:
                group["lr"] = lr_at(state["epoch"])
            dataset.set_epoch(state["epoch"])
            order = torch.randperm(len(dataset), generator=runs.seeded_generator(config.seed, _SHUFFLE, state["epoch"]))
            todo = order[state["batch"] * config.batch_size:].tolist()
            t0 = time.perf_counter()
            for batch in DataLoader(dataset, config.batch_size, sampler=todo, collate_fn=collate):
                torch.manual_seed(runs.seeded_generator(config.seed, _DROPOUT, state["step"]).initial_seed())
                terms = model.loss(model(batch, batch["interact"]), batch)
                optimizer.zero_grad(set_to_none=True)
                terms["total"].backward()
                optimizer.step()
                state["step"] += 1
                state["batch"] += 1
                state["seconds"] += time.perf_counter() - t0
                state["loss"] = terms["total"].item()
                row = {"step": state["step"], "epoch": state["epoch"], "lr": f"{lr_at(state['epoch']):.3g}",
                       "loss": f"{state['loss']:.6f}", "seconds": f"{state['seconds']:.3f}"}
                row |= {k: f"{v.item():.6f}" for k, v in terms.items() if k != "total"}
                epoch_ends = state["batch"] >= per_epoch
                if epoch_ends and valid_loader is not None:
                    last_valid = _validate(model, valid_loader)
                    row |= {k: f"{v:.6f}" for k, v in last_valid.items()}
                log.write(row)
                bar.update(1)
                bar.set_postfix(loss=f"{state['loss']:.3f}", epoch=state["epoch"])
                t0 = time.perf_counter()
                if state["step"] >= total:
                    break
            if state["batch"] >= per_epoch:
                state["epoch"] += 1
                state["batch"] = 0
            save()
    metrics = {"kind": kind, "step": state["step"], "epoch": state["epoch"], "loss": state["loss"],
               "train_seconds": round(state["seconds"], 1), "train_items": len(dataset), "vocab": len(vocab),
               "parameters": sum(p.numel() for p in model.parameters())}
    if valid_loader is not None:
        metrics |= last_valid or _validate(model, valid_loader)
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
