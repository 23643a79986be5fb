"""What a SCoA checkpoint has learned, part by part: whether its answer and question scores know what the oracle
would confirm (WaTA), whether its gate can tell uncertain steps from sure ones (WeTA), and whether its policy
acts on the answers at all.

1. **WaTA**, on ``--episodes`` teacher-walked episodes with a question at every step and the oracle answering:
   how often the top candidate of the answer score ``α^A`` and of the question score ``α^Q`` is one the oracle
   confirms, against the share of all candidates it confirms (what a random pick would get), and the best
   questions most often asked.
2. **The agent's own walk**, the same episodes walked greedily with SCoA's own gate and self-answers, as it is
   evaluated: WeTA's ask probability (5th, 50th, 95th percentiles) and its AUC against the label it is trained on
   (the most uncertain ``ask_share`` of each episode's steps, or eq. 2's ``ε``, as the checkpoint's config says),
   WaTA's confirmed shares on these steps (the teacher's walk stays on the shortest path, the agent's does not,
   and the questions the oracle confirms differ), and the self-answer's AUC: how well its probability of yes for
   the best question tells the steps where the oracle would say yes from the others. 0.5 is a gate, or a
   self-answer, that cannot tell one step from another.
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
from agents.scoa.policy import yes_probability  # noqa: E402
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


def confirmed_shares(steps: list[dict]) -> dict:
    """WaTA on ``steps`` (the learning terms of :func:`~agents.scoa.episode.run_episode`): the share whose top
    candidate by ``α^A`` and by ``α^Q`` the oracle confirms, the share of all candidates it confirms (what a random
    pick gets), and the self-answer's AUC: its probability of yes for the best question (``Nα/(Nα+1)``) against
    whether the oracle confirms that question."""
    scored = [s for s in steps if "alpha_a" in s]
    if not scored:
        return {"steps": 0}
    top_a, top_q = top_confirmed(scored)
    base = float(np.mean([float((s["confirmed"][0] & s["valid"][0]).sum() / s["valid"][0].sum()) for s in scored]))
    yes, said = [], []
    for s in scored:
        alpha_q, i = s["alpha_q"][0].detach(), int(s["alpha_q"][0].argmax())
        yes.append(yes_probability(float(alpha_q[i]), int(s["valid"][0].sum())))
        said.append(bool(s["confirmed"][0, i]))
    return {"steps": len(scored), "answer_top_confirmed": top_a, "question_top_confirmed": top_q,
            "confirmed_share": base, "self_answer_auc": auc(np.array(yes), np.array(said))}


def wata(env, policy, views, episodes: int) -> dict:
    """Part 1 (see the module doc): the top candidates' confirmed shares and the most asked questions."""
    mode = EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True, actions="teacher", learn=True)
    steps: list[dict] = []
    asked: collections.Counter = collections.Counter()
    for k in range(episodes):
        result = run_episode(env, policy, views, _SEED, k, mode, runs.seeded_generator(_SEED, 0, k))
        steps += result.steps
        asked.update(t.question for s, t in zip(result.steps, result.trace) if "alpha_a" in s)
    return confirmed_shares(steps) | {"questions": asked.most_common(3)}


def own_walk(env, policy, views, episodes: int, config) -> dict:
    """Part 2 (see the module doc): the gate's ask probabilities and their AUC against its training label, and
    WaTA's shares on the agent's own steps."""
    mode = EpisodeMode(gate=Gate("learned", seed=_SEED), answers="self", oracle=True, learn=True)
    probabilities, labels, steps = [], [], []
    for k in range(episodes):
        result = run_episode(env, policy, views, _SEED, k, mode, runs.seeded_generator(_SEED, 1, k))
        entropies = torch.cat([s["entropy"] for s in result.steps])
        label = (pseudo_label(entropies, config.epsilon) if config.ask_share is None
                 else relative_label(entropies, config.ask_share))
        labels.append(label.numpy() == ASK)
        probabilities.append([t.gate_probability for t in result.trace])
        steps += result.steps
    p, y = np.concatenate(probabilities), np.concatenate(labels)
    return {"steps": len(p), "ask_probability": np.quantile(p, [0.05, 0.5, 0.95]).tolist(), "auc": auc(p, y),
            "wata": confirmed_shares(steps)}


def answer_effect(env, policy, views, episodes: int) -> dict:
    """Part 3 (see the module doc): mean goal progress (m) by how the questions are answered."""
    modes = {"no question": EpisodeMode(gate=Gate("never")),
             "self-answered question every step": EpisodeMode(gate=Gate("always")),
             "oracle-answered question every step": EpisodeMode(gate=Gate("always"), answers="oracle", oracle=True)}
    return {name: float(np.mean([evaluate_episode(env, policy, views, _SEED, k, mode).metrics["goal_progress"]
                                 for k in range(episodes)])) for name, mode in modes.items()}


def _wata_line(w: dict, walk: str) -> str:
    nan = float("nan")
    return (f"WaTA ({w['steps']} {walk} steps): the top candidate is one the oracle confirms at "
            f"{w.get('answer_top_confirmed', nan):.2f} (answer score) and {w.get('question_top_confirmed', nan):.2f} "
            f"(question score) of the steps; {w.get('confirmed_share', nan):.2f} of the candidates are confirmed; "
            f"the self-answer's AUC against the oracle's answer {w.get('self_answer_auc', nan):.3f}")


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
        print(_wata_line(w, "teacher-walked"))
        for question, n in w.get("questions", []):
            print(f"  best question {n}x: {question}")
        g = own_walk(env, policy, views, args.episodes, config_from_dict(ckpt["config"]))
        q05, q50, q95 = g["ask_probability"]
        print(f"WeTA ({g['steps']} greedy steps): ask probability {q05:.2f} / {q50:.2f} / {q95:.2f} "
              f"(5th / 50th / 95th percentile), AUC against its label {g['auc']:.3f}")
        print(_wata_line(g["wata"], "greedy"))
        for name, gp in answer_effect(env, policy, views, args.episodes).items():
            print(f"goal progress, {name}: {gp:+.2f} m")
    finally:
        env.close()


if __name__ == "__main__":
    main()
