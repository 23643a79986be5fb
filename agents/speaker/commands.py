"""The speaker's sub-commands, registered in ``pyproject.toml``: ``moca-sim train speaker`` (group
``moca_sim.trainers``: route instructions from trajectories, :mod:`agents.speaker.train`) and ``moca-sim explain``
(group ``moca_sim.commands``: one episode walked by the explaining controller as a navigation trace,
:func:`agents.speaker.explain.explain_episode`)."""

from __future__ import annotations

import argparse

from moca_sim.errors import InvalidValueError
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


def _explain_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``moca-sim explain``."""
    p.add_argument("--speaker", required=True, help="the speaker's checkpoint.pt (moca-sim train speaker)")
    p.add_argument("--policy", required=True, help="the navigation policy's checkpoint.pt (moca-sim train nav-il, "
                   "a2c or trpo); the episode is drawn from its environment")
    p.add_argument("--split", default="valid_unseen", help="whose scenes (or which --data split) the episode is "
                   "drawn from (default valid_unseen)")
    p.add_argument("--data", help="a navigation dataset folder: explain its --split episode (default: the "
                   "environment's own sampler)")
    p.add_argument("--episode", type=int, default=0, help="the episode's index (default 0)")
    p.add_argument("--seed", type=int, default=0, help="the episode order's seed (default 0)")
    p.add_argument("--speaker-weight", type=float, default=1.0,
                   help="the speaker's score's weight against the policy's (default 1)")
    p.add_argument("--out", required=True, help="the trace file to write (JSON)")


def _explain(args: argparse.Namespace) -> int:
    import json

    from agents.nav.agent import load_policy
    from agents.nav.env import EnvConfig
    from agents.speaker.explain import explain_episode
    from agents.speaker.train import load_speaker

    try:
        speaker, _ = load_speaker(args.speaker)
    except InvalidValueError as e:
        raise InvalidValueError(f"--speaker: {e}") from None
    try:
        policy, ckpt = load_policy(args.policy)
    except InvalidValueError as e:
        raise InvalidValueError(f"--policy: {e}") from None
    env = EnvConfig(**ckpt["config"]["env"]).with_split(args.split).make(args.data)
    try:
        trace, metrics = explain_episode(env, policy, speaker, args.episode, args.out, args.seed, args.speaker_weight)
    finally:
        env.close()
    print(json.dumps(metrics, indent=1))
    print(f"wrote {trace}; draw it with moca-sim viz --nav-trace {trace} --out explain.mp4")
    return 0


EXPLAIN = Command(
    help="navigation: one episode walked by the explaining controller, with the speaker's instructions, as a trace",
    description="Walk episode --episode of --split with seed 002's explaining controller (each candidate action "
                "scored by --policy's log-probability plus the --speaker's per-word log-likelihood of the given "
                "instruction for the path with it) and write a navigation trace to --out: each step's action, the "
                "instruction the speaker writes for the path so far and the chosen action's two scores. moca-sim "
                "viz --nav-trace FILE --out x.mp4 draws it, the speaker's instruction under the given one.",
    add_arguments=_explain_arguments,
    run=_explain,
)
