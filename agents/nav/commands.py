"""The navigation trainers' sub-commands, registered in ``pyproject.toml`` (group ``moca_sim.trainers``):
``moca-sim train nav-il`` (Seq2Seq imitation of the shortest-path teacher), ``moca-sim train a2c`` (SB3's A2C)
and ``moca-sim train trpo`` (sb3-contrib's TRPO), on MocaSim/VDN-v0. Nothing heavy is imported until one runs.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from moca_sim.plugins import Command

_RUN_FILES = ("log.csv (one row per update) and tensorboard/, checkpoint.pt (written atomically) and metrics.json "
              "(with the greedy policy's validation); a run started again continues from the checkpoint.")
_SPLITS = ("train", "valid_seen", "valid_unseen", "tests_seen", "tests_unseen")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (created, or resumed from if it holds a checkpoint)")
    p.add_argument("--config", default="cpu", choices=["cpu", "paper", "tiny"],
                   help="cpu: sized for a 2-core machine (default); paper: the baselines' sizes and schedule; "
                   "tiny: two kitchen floor plans at 40x40 for a few hundred steps (a smoke test)")
    p.add_argument("--data", help="a navigation dataset folder (moca-sim generate --task-family navigation): train "
                   "on its --split episodes (each in its own scene, in an order fixed by the seed) and validate on "
                   "its valid_seen ones; without it (the default) episodes come from the environment's own sampler")
    p.add_argument("--split", choices=_SPLITS, default=None,
                   help="whose scene seeds the training episodes are drawn from (default train; seen or unseen "
                   "floor plans by the split), or with --data which of the dataset's splits (not a test split); "
                   "validation uses valid_seen")
    p.add_argument("--modality", choices=["both", "vision", "language"], default=None,
                   help="the policy's inputs: frames and tokens (default), frames only, or instruction/dialog only")
    p.add_argument("--max-steps", type=int, default=None,
                   help="stop after this many steps in all (nav-il: optimiser steps; a2c/trpo: environment steps)")
    p.add_argument("--restart", action="store_true", help="start afresh instead of resuming a checkpoint in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _report(metrics: dict, out: str) -> int:
    print(json.dumps(metrics, indent=1))
    print(f"checkpoint, log.csv and metrics.json in {Path(out).resolve()}")
    return 0


def _il_arguments(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument("--forcing", choices=["teacher", "student"], default=None,
                   help="teacher forcing (walk the teacher's actions) or student forcing (sample the policy's); "
                   "default: the config's (cpu: teacher, paper: student)")
    p.add_argument("--instruction-style", choices=["route", "goal", "dialog"], default=None,
                   help="the language the policy reads: R2R-like route (what the speaker writes), REVERIE-like goal "
                   "or CVDN-like dialog start (the default)")
    p.add_argument("--augment", metavar="SPEAKER_CHECKPOINT",
                   help="a speaker checkpoint (moca-sim train speaker): add speaker-labelled paths sampled in the "
                   "training houses to every batch")
    p.add_argument("--augment-episodes", type=int, default=None,
                   help="speaker-labelled episodes per batch with --augment (default: the batch's size)")
    p.add_argument("--counterfactual", choices=["interp", "rerender"], default=None,
                   help="add the counterfactual objective: interp (features interpolated with another training "
                   "scene's by the minimal intervention, seed 003) or rerender (the same house and path restyled)")
    p.add_argument("--cf-weight", type=float, default=None,
                   help="the counterfactual term's weight alpha/(1-alpha) (default 5, the paper's)")
    p.add_argument("--rl-weight", type=float, default=None,
                   help="lambda: add an A2C term on episodes sampled from the policy (IL+RL; with "
                   "--counterfactual, also under the intervention); default 0 (imitation only)")


def _train_il(args: argparse.Namespace) -> int:
    from agents.nav.il import CONFIGS, train_il, with_overrides

    config = with_overrides(CONFIGS[args.config], modality=args.modality, split=args.split, forcing=args.forcing,
                            max_steps=args.max_steps, data=args.data, augment=args.augment,
                            augment_episodes=args.augment_episodes, counterfactual=args.counterfactual,
                            cf_weight=args.cf_weight, rl_weight=args.rl_weight,
                            instruction_style=args.instruction_style)
    return _report(train_il(args.out, config, resume=not args.restart, progress=not args.quiet), args.out)


def _rl_arguments(p: argparse.ArgumentParser) -> None:
    _common(p)
    p.add_argument("--init", help="a nav-il checkpoint.pt to start from (IL pre-training, then RL fine-tuning); it "
                   "must have the same --config sizes and --modality")
    p.add_argument("--workers", type=int, default=None, help="environments stepped in parallel (default: the config's)")
    p.add_argument("--vec", choices=["dummy", "subproc"], default=None,
                   help="the workers in this process (dummy) or one process each (subproc; the cpu default)")


def _train_rl(args: argparse.Namespace) -> int:
    from agents.nav.rl import CONFIGS, train_rl, with_overrides

    algo = args.model
    config = with_overrides(CONFIGS[algo][args.config], modality=args.modality, split=args.split,
                            max_steps=args.max_steps, init=args.init, n_envs=args.workers, vec=args.vec,
                            data=args.data)
    return _report(train_rl(algo, args.out, config, resume=not args.restart, progress=not args.quiet), args.out)


NAV_IL = Command(
    help="navigation: Seq2Seq imitation of the shortest-path teacher on MocaSim/VDN-v0",
    description="Train the navigation policy (small CNN, token encoder, attention, LSTM) by imitation of the "
                "shortest-path teacher, teacher- or student-forced, on episodes of MocaSim/VDN-v0's sampler (or of a "
                "navigation dataset, --data), into "
                f"--out: {_RUN_FILES}",
    add_arguments=_il_arguments,
    run=_train_il,
)

A2C = Command(
    help="navigation: stable-baselines3's A2C on MocaSim/VDN-v0 (--init: from a nav-il checkpoint)",
    description="Train the navigation policy with stable-baselines3's A2C on vectorised MocaSim/VDN-v0 (its reward: "
                "geodesic progress, success bonus, question cost), the policy's encoders and LSTM run over the "
                f"last steps as the features extractor, into --out: {_RUN_FILES}",
    add_arguments=_rl_arguments,
    run=_train_rl,
)

TRPO = Command(
    help="navigation: sb3-contrib's TRPO on MocaSim/VDN-v0 (--init: from a nav-il checkpoint)",
    description="Train the navigation policy with sb3-contrib's TRPO on vectorised MocaSim/VDN-v0, the policy's "
                f"encoders and LSTM run over the last steps as the features extractor, into --out: {_RUN_FILES}",
    add_arguments=_rl_arguments,
    run=_train_rl,
)
