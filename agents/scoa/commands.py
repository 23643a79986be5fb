"""``moca-sim train scoa``: SCoA, the self-motivated asking agent, trained by IL + A2C on MocaSim/VDN-v0, registered
in ``pyproject.toml`` (group ``moca_sim.trainers``). Nothing heavy is imported until it runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from moca_sim.plugins import Command

_SPLITS = ("train", "valid_seen", "valid_unseen", "tests_seen", "tests_unseen")


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (created, or resumed from if it holds a checkpoint)")
    p.add_argument("--config", default="cpu", choices=["cpu", "paper", "tiny"],
                   help="cpu: sized for a 2-core machine (default); paper: nearer the paper's sizes; tiny: one kitchen "
                   "at 40x40 with an untrained detector for a few updates (a smoke test)")
    p.add_argument("--split", choices=_SPLITS, default=None,
                   help="whose scene seeds the training episodes are drawn from (default train)")
    p.add_argument("--detector", default=None,
                   help="the mask generator checkpoint WaTA detects with (moca-sim train maskgen; default: the "
                   "config's, 'reference' for cpu and paper)")
    p.add_argument("--question-penalty", type=float, default=None,
                   help="the joint reward's cost per question, <= 0 (default -1, the paper's)")
    p.add_argument("--train-gate", choices=["learned", "never", "always", "random", "confusion"], default=None,
                   help="the gate the training rollouts ask with (default learned: WeTA)")
    p.add_argument("--forcing", choices=["teacher", "student"], default=None,
                   help="the imitation updates' walks: student (sample the policy's actions; every config's default) "
                   "or teacher (walk the shortest-path teacher's)")
    p.add_argument("--rl-lr", type=float, default=None,
                   help="the RL phase's learning rate (default: the config's, 1e-4 for cpu and paper)")
    p.add_argument("--no-weta-loss", action="store_true", help="train without L_WeTA (the ablation)")
    p.add_argument("--no-wata-loss", action="store_true", help="train without L_WaTA (the ablation)")
    p.add_argument("--max-updates", type=int, default=None, help="stop after this many updates in all")
    p.add_argument("--imitation-only", action="store_true",
                   help="stop where the RL phase would begin (--max-updates the config's il_updates): the run is the "
                   "imitation prefix of the full training")
    p.add_argument("--restart", action="store_true", help="start afresh instead of resuming a checkpoint in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _run(args: argparse.Namespace) -> int:
    from agents.scoa.config import CONFIGS
    from agents.scoa.train import train_scoa, with_overrides
    from moca_sim.errors import InvalidValueError

    config = CONFIGS[args.config]
    if args.imitation_only and args.max_updates is not None:
        raise InvalidValueError(f"--imitation-only stops at the config's il_updates ({config.il_updates}); "
                                f"drop --max-updates {args.max_updates} or --imitation-only")
    max_updates = config.il_updates if args.imitation_only else args.max_updates
    config = with_overrides(config, split=args.split, detector=args.detector,
                            question_penalty=args.question_penalty, train_gate=args.train_gate, forcing=args.forcing,
                            rl_lr=args.rl_lr, max_updates=max_updates,
                            weta_loss=False if args.no_weta_loss else None,
                            wata_loss=False if args.no_wata_loss else None)
    metrics = train_scoa(args.out, config, resume=not args.restart, progress=not args.quiet)
    print(json.dumps(metrics, indent=1))
    print(f"checkpoint, log.csv and metrics.json in {Path(args.out).resolve()}")
    return 0


SCOA = Command(
    help="navigation with dialog: SCoA, which learns whether and what to ask (IL + A2C on MocaSim/VDN-v0)",
    description="Train SCoA (seed 000): WeTA decides whether to ask from the action distribution's entropy, WaTA "
                "scores questions made from the mask generator's detections and distils the oracle's answer scores, "
                "the answer updates the attention-LSTM policy's state; imitation of the shortest-path teacher, then "
                "imitation + A2C with the progress reward and a cost per question, into --out: log.csv and "
                "tensorboard/, checkpoint.pt (written atomically; its detector embedded, or the reference one named "
                "by sha256), best.pt (the best oracle-free validation goal progress so far) and metrics.json; a run "
                "started again continues from the checkpoint.",
    add_arguments=_arguments,
    run=_run,
)
