"""A trained SCoA checkpoint evaluated on ``MocaSim/VDN-v0``: with any gate of :mod:`agents.scoa.baselines`, with the
oracle's answers or its own, or with the oracle removed.

:func:`evaluate_policy` runs episodes ``0..episodes-1`` of a seed greedily (:func:`agents.scoa.episode.run_episode`)
and summarises them with the evaluation's own :func:`~moca_sim.eval.metrics.summarize_navigation_episodes`
(goal progress, SR, OSR, SPL, questions per episode, the share of questions whose answer the agent left closer
to the goal than it asked), plus the pooled ``asking_rate`` (questions per decision).
"""

from __future__ import annotations

from pathlib import Path

from agents import runs
from agents.nav.env import EnvConfig
from agents.scoa.candidates import DetectorViews, detector_from_state
from agents.scoa.config import config_from_dict
from agents.scoa.episode import EpisodeMode, EpisodeResult, run_episode
from agents.scoa.policy import ScoaPolicy, ScoaPolicyConfig
from moca_sim.eval.metrics import summarize_navigation_episodes

KIND = "scoa"


def load_scoa(path: str | Path):
    """The policy (eval mode), what its detector reads in a frame (:class:`DetectorViews` of the embedded
    detector at the trained ``min_pixels`` and patch grid) and the checkpoint of a ``scoa`` checkpoint; another
    kind of checkpoint is an error naming both."""
    ckpt = runs.read_checkpoint(path, KIND)
    policy = ScoaPolicy(ScoaPolicyConfig(**ckpt["policy"]))
    policy.load_state_dict(ckpt["model"])
    views = DetectorViews(detector_from_state(ckpt["detector"]), ckpt["config"]["detector"]["min_pixels"],
                          tuple(ckpt["policy"]["patches"]))
    return policy.eval(), views, ckpt


def trained_env(ckpt: dict) -> EnvConfig:
    """The environment a checkpoint was trained on."""
    return config_from_dict(ckpt["config"]).env


def summarize(scores: list[dict]) -> dict:
    """:func:`~moca_sim.eval.metrics.summarize_navigation_episodes` of SCoA's episode metrics, with the pooled
    ``asking_rate`` (all questions over all decisions)."""
    summary = summarize_navigation_episodes(scores)
    decisions = sum(int(s["decisions"]) for s in scores)
    summary["asking_rate"] = sum(int(s["questions"]) for s in scores) / decisions if decisions else 0.0
    return summary


def evaluate_episode(env, policy: ScoaPolicy, views: DetectorViews, seed: int, index: int,
                     mode: EpisodeMode) -> EpisodeResult:
    """Episode ``index`` of ``seed`` run greedily in ``mode`` (which must not learn)."""
    was = policy.training
    policy.eval()
    try:
        return run_episode(env, policy, views, seed, index, mode, None)
    finally:
        policy.train(was)


def evaluate_policy(policy: ScoaPolicy, views: DetectorViews, env_config: EnvConfig, episodes: int, seed: int,
                    mode: EpisodeMode) -> tuple[list[dict], dict]:
    """Every episode's metrics and their :func:`summarize` on episodes ``0..episodes-1`` of ``seed``."""
    env = env_config.make()
    try:
        scores = [evaluate_episode(env, policy, views, seed, k, mode).metrics for k in range(episodes)]
    finally:
        env.close()
    return scores, summarize(scores)


def write_trace(env, result: EpisodeResult, path: str | Path) -> Path:
    """The episode the environment just ran, with each step's question, answer and ask probability, as a
    :mod:`moca_sim.viz.nav_trace` file (``moca-sim viz --nav-trace PATH --out video.mp4`` draws it)."""
    from moca_sim.envs.vdn import MOVES
    from moca_sim.viz.nav_trace import write_nav_trace

    base = env.unwrapped
    steps = [{"action": MOVES[s.action], "question": s.question, "answer": s.answer, "self_answer": s.self_answer,
              "yes_probability": s.yes_probability, "gate_probability": s.gate_probability} for s in result.trace]
    return write_nav_trace(path, base.sim.spec, base.episode, (base.width, base.height), base.instruction, steps)
