"""The reference agents' sub-commands of ``moca-sim``, registered in ``pyproject.toml`` as a user's would be:
the trainers ``moca-sim train maskgen|moca|seq2seq`` (entry-point group ``moca_sim.trainers``) and
``moca-sim features`` (group ``moca_sim.commands``).

``moca-sim`` reads this module whenever it builds its parser, so it imports nothing heavy: each
command imports its trainer (torch) when it runs.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from agents.imitation.ablations import ABLATIONS
from moca_sim.errors import MocaSimError
from moca_sim.plugins import Command

_RUN_FILES = ("log.csv (one row per step), checkpoint.pt (every epoch, written atomically) and metrics.json; a run "
              "started again continues from the checkpoint.")


def _run_arguments(p: argparse.ArgumentParser) -> None:
    """The options every reference trainer takes."""
    p.add_argument("--data", required=True, help="dataset folder written by moca-sim generate")
    p.add_argument("--out", required=True, help="output folder (created, or resumed from if it holds a checkpoint)")
    p.add_argument("--config", default="cpu", choices=["cpu", "paper"],
                   help="cpu: sized for a 2-core machine (default); paper: full-size architecture and schedule")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many optimisation steps in all")
    p.add_argument("--restart", action="store_true", help="start afresh instead of resuming a checkpoint in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _policy_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the policies' trainers (moca, seq2seq)."""
    _run_arguments(p)
    p.add_argument("--maskgen", help="the mask generator's checkpoint.pt (its backbone is the visual encoder)")
    p.add_argument("--ablation", choices=list(ABLATIONS), help="moca: train without this component (MOCA's Table 2)")


def _report(metrics: dict, out: str) -> int:
    """Print a finished training run's metrics and where its files are; the exit status."""
    print(json.dumps(metrics, indent=1))
    print(f"checkpoint, log.csv and metrics.json in {Path(out).resolve()}")
    return 0


def _maskgen_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the mask generator's trainer."""
    _run_arguments(p)
    p.add_argument("--sources", nargs="+", choices=["trials", "perception"],
                   help="the training frames: the trials' (every 4th with --config cpu) and those of moca-sim "
                   "perception-frames (default both)")
    p.add_argument("--epochs", type=int, help="epochs over the training frames (default: the config's)")


def _train_maskgen(args: argparse.Namespace) -> int:
    from agents.maskgen.train import CPU, PAPER, train_maskgen

    config = {"cpu": CPU, "paper": PAPER}[args.config]
    if args.max_steps is not None:
        config = replace(config, max_steps=args.max_steps)
    if args.sources:
        config = replace(config, sources=tuple(args.sources))
    if args.epochs is not None:
        config = replace(config, epochs=args.epochs)
    metrics = train_maskgen(args.data, args.out, config, resume=not args.restart, progress=not args.quiet)
    return _report(metrics, args.out)


def _train_policy(args: argparse.Namespace) -> int:
    from agents.imitation.train import CONFIGS, train_policy, with_ablation

    if args.maskgen is None:
        raise MocaSimError(f"{args.model} trains on a mask generator's features: give --maskgen CHECKPOINT "
                           "(moca-sim train maskgen's checkpoint.pt)")
    if args.ablation and args.model != "moca":
        raise MocaSimError(f"--ablation is MOCA's; {args.model} has none")
    config = with_ablation(CONFIGS[args.config], args.ablation)
    if args.max_steps is not None:
        config = replace(config, max_steps=args.max_steps)
    metrics = train_policy(args.model, args.data, args.maskgen, args.out, config, resume=not args.restart,
                           progress=not args.quiet)
    return _report(metrics, args.out)


def _policy_description(name: str) -> str:
    """The ``moca-sim train`` description of a policy's trainer."""
    return (f"Train {name} on the train split of --data into --out: {_RUN_FILES} The policy learns by imitation of "
            "the expert on the features of --maskgen's frozen backbone (cached first, resumably, beside that "
            "checkpoint), with the teacher-forced valid_seen loss each epoch.")


MASKGEN = Command(
    help="the instance-mask generator, from a dataset generated with --instance-masks",
    description="Train the instance-mask generator (a ResNet-18 trained from scratch on the dataset's instance masks, "
                "which must have been generated with --instance-masks, and on the frames of moca-sim "
                "perception-frames) on the train split of --data into --out: "
                f"{_RUN_FILES} It is evaluated on valid_seen and valid_unseen, by class and by mask size.",
    add_arguments=_maskgen_arguments,
    run=_train_maskgen,
)

MOCA = Command(
    help="MOCA's policy, on a trained mask generator's features (--ablation: one of its ablations)",
    description=_policy_description("MOCA's policy") + " --ablation trains one of MOCA's ablations.",
    add_arguments=_policy_arguments,
    run=_train_policy,
)

SEQ2SEQ = Command(
    help="the Seq2Seq+PM baseline, on a trained mask generator's features",
    description=_policy_description("the Seq2Seq+PM baseline"),
    add_arguments=_policy_arguments,
    run=_train_policy,
)


def _feature_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``moca-sim features``."""
    p.add_argument("--data", required=True, help="dataset folder written by moca-sim generate")
    p.add_argument("--maskgen", required=True, help="the mask generator's checkpoint.pt (moca-sim train maskgen)")
    p.add_argument("--splits", nargs="+", default=["train", "valid_seen"],
                   choices=["train", "valid_seen", "valid_unseen"],
                   help="splits to cache (default train valid_seen; absent validation splits are skipped)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _cache_features(args: argparse.Namespace) -> int:
    from agents.imitation.train import cache_policy_features

    print(f"features in {cache_policy_features(args.data, args.maskgen, tuple(args.splits), progress=not args.quiet)}")
    return 0


FEATURES = Command(
    help="cache a mask generator's backbone features of a dataset for training policies",
    description="Pass every frame of --splits of --data through the frozen backbone of the mask generator --maskgen, "
                "with two colour-swapped copies per trial, and cache them in features/ beside that checkpoint, where "
                "moca-sim train moca|seq2seq reads them (it runs this step itself when needed). An interrupted run "
                "resumes.",
    add_arguments=_feature_arguments,
    run=_cache_features,
)
