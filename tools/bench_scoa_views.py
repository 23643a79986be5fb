"""SCoA frame-memory benchmark: seconds per episode step with what the detector reads in a frame remembered by
frame (:class:`agents.scoa.candidates.DetectorViews`, what training and evaluation use) against running the mask
generator on every frame (the baseline, ``capacity=0``, measured in the same run).

Both walk the same episodes (``--episodes`` of ``--split``, seed 0) greedily with self-answers and the learned
gate, as the results table evaluates SCoA: a ``--checkpoint`` of ``moca-sim train scoa``, or an untrained
policy of the ``cpu`` sizes with the reference detector. The walks are checked to be the same (every step's
action, gate probability and question), then the figures are printed: seconds per step of each, their ratio,
and the memory's hit rate. One thread (``--threads``), as the trainings run.

    python tools/bench_scoa_views.py
    python tools/bench_scoa_views.py --checkpoint out/results_scoa/runs/scoa/best.pt --episodes 10
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agents.scoa.agent import evaluate_episode, load_scoa, trained_env  # noqa: E402
from agents.scoa.baselines import Gate  # noqa: E402
from agents.scoa.candidates import DetectorViews, build_detector  # noqa: E402
from agents.scoa.config import CPU  # noqa: E402
from agents.scoa.episode import EpisodeMode  # noqa: E402
from agents.scoa.policy import ScoaPolicy  # noqa: E402
from moca_sim.data.splits import SPLITS  # noqa: E402


def _walks(env, policy, views: DetectorViews, episodes: int) -> tuple[list, float, int]:
    mode = EpisodeMode(gate=Gate("learned", seed=0))
    start = time.perf_counter()
    traces = [evaluate_episode(env, policy, views, 0, k, mode).trace_dicts() for k in range(episodes)]
    return traces, time.perf_counter() - start, sum(len(t) for t in traces)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", default=None, help="a scoa checkpoint (default: an untrained cpu-sized policy)")
    p.add_argument("--split", default="valid_seen", choices=SPLITS, help="whose episodes (default valid_seen)")
    p.add_argument("--episodes", type=int, default=3, help="episodes walked by each (default 3)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    torch.set_num_threads(args.threads)
    if args.checkpoint:
        policy, views, ckpt = load_scoa(args.checkpoint)
        detector, min_pixels, patches, env_config = views.detector, views.min_pixels, views.patches, trained_env(ckpt)
    else:
        detector, min_pixels, env_config = build_detector(CPU.detector), CPU.detector.min_pixels, CPU.env
        patches = CPU.sizes.patches
        torch.manual_seed(CPU.seed)
    env = env_config.with_split(args.split).make()
    try:
        if not args.checkpoint:
            policy = ScoaPolicy(CPU.sizes.for_env(env, DetectorViews(detector).channels)).eval()
        env.reset(seed=0)  # the houses' first build outside the timing
        remembered = DetectorViews(detector, min_pixels, patches)
        base, base_s, steps = _walks(env, policy, DetectorViews(detector, min_pixels, patches, capacity=0),
                                     args.episodes)
        cached, cached_s, _ = _walks(env, policy, remembered, args.episodes)
    finally:
        env.close()
    if base != cached:
        raise SystemExit("the walks differ with the frame memory: it changed what the agent saw")
    looks = remembered.hits + remembered.misses
    print(f"{args.episodes} episodes of {args.split}, {steps} steps, {args.threads} thread(s), "
          f"{'checkpoint ' + args.checkpoint if args.checkpoint else 'untrained cpu policy'}; the walks are identical")
    print(f"every frame detected (baseline): {1000 * base_s / steps:7.1f} ms/step")
    print(f"frames remembered:               {1000 * cached_s / steps:7.1f} ms/step  "
          f"({remembered.hits}/{looks} look-ups remembered, {remembered.hits / looks:.0%})")
    print(f"ratio baseline / remembered:     {base_s / cached_s:7.2f}x")


if __name__ == "__main__":
    main()
