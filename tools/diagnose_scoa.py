"""What a SCoA checkpoint has learned, part by part: whether its answer and question scores know what the oracle
would confirm (WaTA), whether its gate can tell uncertain steps from sure ones (WeTA), and whether its policy
acts on the answers at all.

1. **WaTA**, on ``--episodes`` teacher-walked episodes with a question at every step and the oracle answering:
   how often the top candidate of the answer score ``α^A`` and of the question score ``α^Q`` is one the oracle
   confirms, against the share of all candidates it confirms (what a random pick would get), and the best
   questions most often asked.
2. **WeTA**, on the same episodes walked greedily with SCoA's own gate and self-answers: the gate's ask
   probability (5th, 50th, 95th percentiles) and its AUC against the label it is trained on (the most uncertain
   ``ask_share`` of each episode's steps, or eq. 2's ``ε``, as the checkpoint's config says): 0.5 is a gate that
   cannot tell one step from another.
3. **The answers' effect**, oracle-free greedy goal progress with no question, with a self-answered question at
   every step, and with the oracle answering every step: equal numbers mean the policy ignores what it is told.

    python tools/diagnose_scoa.py out/results_scoa/runs/scoa/checkpoint.pt --split train --episodes 4
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import collections
import sys
from pathlib import Path

import numpy as np
import torch
from scipy.stats import rankdata

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents import runs  # noqa: E402
from agents.scoa.agent import evaluate_episode, load_scoa, trained_env  # noqa: E402
from agents.scoa.baselines import Gate  # noqa: E402
from agents.scoa.config import config_from_dict  # noqa: E402
from agents.scoa.episode import EpisodeMode, run_episode  # noqa: E402
from agents.scoa.train import top_confirmed  # noqa: E402
from agents.scoa.weta import ASK, pseudo_label, relative_label  # noqa: E402
from moca_sim.data.splits import SPLITS  # noqa: E402

#: The seed of the diagnostic's noise streams (the gate's and the walks').
_SEED = 0


def auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """The area under the ROC curve of ``scores`` for the ``positive`` (bool) items: the chance that a positive
    scores above a negative (ties count half); NaN without both kinds."""
    pos = int(positive.sum())
    if pos == 0 or pos == len(positive):
        return float("nan")
    ranks = rankdata(scores)
    return float((ranks[positive].sum() - pos * (pos + 1) / 2) / (pos * (len(positive) - pos)))


def wata(env, policy, views, episodes: int) -> dict:
    """Part 1 (see the module doc): the top candidates' confirmed shares and the most asked questions."""
    mode = EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True, actions="teacher", learn=True)
    scored: list[dict] = []
    base = 0.0
    asked: collections.Counter = collections.Counter()
    for k in range(episodes):
        result = run_episode(env, policy, views, _SEED, k, mode, runs.seeded_generator(_SEED, 0, k))
        for step, trace in zip(result.steps, result.trace):
            if "alpha_a" not in step:
                continue
            scored.append(step)
            base += float((step["confirmed"][0] & step["valid"][0]).sum() / step["valid"][0].sum())
            asked[trace.question] += 1
    steps = len(scored)
    if not steps:
        return {"steps": 0}
    top_a, top_q = top_confirmed(scored)
    return {"steps": steps, "answer_top_confirmed": top_a, "question_top_confirmed": top_q,
            "confirmed_share": base / steps, "questions": asked.most_common(3)}


def weta(env, policy, views, episodes: int, config) -> dict:
    """Part 2 (see the module doc): the gate's ask probabilities and their AUC against its training label."""
    mode = EpisodeMode(gate=Gate("learned", seed=_SEED), answers="self", oracle=True, learn=True)
    probabilities, labels = [], []
    for k in range(episodes):
        result = run_episode(env, policy, views, _SEED, k, mode, runs.seeded_generator(_SEED, 1, k))
        entropies = torch.cat([s["entropy"] for s in result.steps])
        label = (pseudo_label(entropies, config.epsilon) if config.ask_share is None
                 else relative_label(entropies, config.ask_share))
        labels.append(label.numpy() == ASK)
        probabilities.append([t.gate_probability for t in result.trace])
    p, y = np.concatenate(probabilities), np.concatenate(labels)
    return {"steps": len(p), "ask_probability": np.quantile(p, [0.05, 0.5, 0.95]).tolist(), "auc": auc(p, y)}


def answer_effect(env, policy, views, episodes: int) -> dict:
    """Part 3 (see the module doc): mean goal progress (m) by how the questions are answered."""
    modes = {"no question": EpisodeMode(gate=Gate("never")),
             "self-answered question every step": EpisodeMode(gate=Gate("always")),
             "oracle-answered question every step": EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True)}
    return {name: float(np.mean([evaluate_episode(env, policy, views, _SEED, k, mode).metrics["goal_progress"]
                                 for k in range(episodes)])) for name, mode in modes.items()}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="a moca-sim train scoa checkpoint (checkpoint.pt or best.pt)")
    p.add_argument("--split", default="train", choices=SPLITS, help="whose episodes (default train)")
    p.add_argument("--episodes", type=int, default=4, help="episodes of each part (default 4)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    torch.set_num_threads(args.threads)
    policy, views, ckpt = load_scoa(args.checkpoint)
    env = trained_env(ckpt).with_split(args.split).make()
    try:
        w = wata(env, policy, views, args.episodes)
        print(f"WaTA ({w['steps']} teacher-walked steps): the top candidate is one the oracle confirms at "
              f"{w.get('answer_top_confirmed', float('nan')):.2f} (answer score) and "
              f"{w.get('question_top_confirmed', float('nan')):.2f} (question score) of the steps; "
              f"{w.get('confirmed_share', float('nan')):.2f} of the candidates are confirmed")
        for question, n in w.get("questions", []):
            print(f"  best question {n}x: {question}")
        g = weta(env, policy, views, args.episodes, config_from_dict(ckpt["config"]))
        q05, q50, q95 = g["ask_probability"]
        print(f"WeTA ({g['steps']} greedy steps): ask probability {q05:.2f} / {q50:.2f} / {q95:.2f} "
              f"(5th / 50th / 95th percentile), AUC against its label {g['auc']:.3f}")
        for name, gp in answer_effect(env, policy, views, args.episodes).items():
            print(f"goal progress, {name}: {gp:+.2f} m")
    finally:
        env.close()


if __name__ == "__main__":
    main()
