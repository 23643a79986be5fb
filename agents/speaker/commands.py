"""The speaker's sub-command, registered in ``pyproject.toml`` (group ``moca_sim.trainers``): ``moca-sim train
speaker`` (route instructions from trajectories, :mod:`agents.speaker.train`)."""

from __future__ import annotations

import argparse

from moca_sim.plugins import Command


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (created, or resumed from if it holds a checkpoint)")
    p.add_argument("--config", default="cpu", choices=["cpu", "paper", "tiny"],
                   help="cpu: sized for a 2-core machine (default); paper: the speaker-follower's sizes; tiny: a few "
                   "episodes in one kitchen (a smoke test)")
    p.add_argument("--data", help="a navigation dataset folder: learn its --split records' route instructions "
                   "(default: episodes of the environment's own sampler)")
    p.add_argument("--split", default=None, help="whose scenes (or which dataset split) to learn from (default train)")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many optimiser steps in all")
    p.add_argument("--restart", action="store_true", help="start afresh instead of resuming a checkpoint in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from agents.nav.commands import _report
    from agents.speaker.train import CONFIGS, train_speaker

    config = CONFIGS[args.config]
    changes = {k: v for k, v in (("max_steps", args.max_steps), ("data", args.data)) if v is not None}
    if args.split:
        changes["env"] = config.env.with_split(args.split)
    config = replace(config, **changes)
    return _report(train_speaker(args.out, config, resume=not args.restart, progress=not args.quiet), args.out)


SPEAKER = Command(
    help="navigation: the speaker (instruction synthesizer) from trajectories to route instructions",
    description="Train the speaker (CNN and LSTM encoder over a trajectory's frames and actions, attention LSTM "
                "decoder) on MocaSim/VDN-v0's route instructions, and score it with BLEU-4 and CIDEr-D on valid_seen "
                "and valid_unseen, into --out: log.csv, tensorboard/, checkpoint.pt (kind speaker) and metrics.json; a "
                "run started again continues from the checkpoint.",
    add_arguments=_arguments,
    run=_run,
)
