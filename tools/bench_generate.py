"""Dataset-generation benchmark: the expert's discard rate, replay from file, and throughput.

  generate   ``generate_dataset`` of ``--tasks`` train trials (the seven task types in turn, each
             in its room types in turn, as the generator draws them) with ``--workers`` processes at ``--size`` pixels:
             trials per minute, frames per second, mean demonstration length, and the expert's
             discard rate: of every task the sampler declared valid, the share that did not end
             in a saved demonstration (the expert found no plan, or its demonstration did not
             replay), with the reasons counted
  replay     every saved trial replayed from its ``traj_data.json`` alone in a fresh process
             (``moca-sim replay``): how many reach their goal
  baseline   frames/s of bare ``Simulator.step`` navigation in the same scenes and at the same size,
             measured in the same run; the ratio says what the expert, its verification replay,
             the language and the files cost on top of rendering the frames

    python tools/bench_generate.py --tasks 20
    python tools/bench_generate.py --tasks 300 --workers 2 --out out/bench_generate
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from tqdm import tqdm

from moca_sim.data.generate import GenerationOptions, generate_dataset, read_progress
from moca_sim.data.splits import episode_seeds
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.episode import sample_episode


def replay_in_fresh_process(trial: str) -> tuple[str, bool, str]:
    result = subprocess.run([sys.executable, "-m", "moca_sim.cli", "replay", "--trial", trial], capture_output=True, text=True)
    return trial, result.returncode == 0, (result.stdout + result.stderr).strip().splitlines()[-1:]


def bare_navigation_fps(size: int, scenes: int, steps: int = 60) -> float:
    """Frames per second of plain navigation steps in the first ``scenes`` train floor plans."""
    rng = np.random.default_rng(0)
    frames, seconds = 0, 0.0
    for index in range(scenes):
        _, room, scene_seed, trial_seed, style = episode_seeds("train", index)
        episode = sample_episode(room, scene_seed, trial_seed, style)
        with Simulator(SimConfig(width=size, height=size)) as sim:
            sim.reset(episode.spec, seed=episode.start_seed)
            t0 = time.perf_counter()
            for _ in range(steps):
                sim.step(str(rng.choice(["MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown"])))
            seconds += time.perf_counter() - t0
            frames += steps
    return frames / seconds


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", type=int, default=20, help="train trials to generate (default 20)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--size", type=int, default=300, help="frame size (default 300, ALFRED's)")
    p.add_argument("--out", default=None, help="dataset folder to keep (default: a temporary one); resumes if it exists")
    args = p.parse_args()

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_generate_"))
    t0 = time.perf_counter()
    summary = generate_dataset(out, {"train": args.tasks}, args.workers, GenerationOptions(args.size, args.size))
    wall = time.perf_counter() - t0
    run = summary["this_run"]
    print(f"\ngenerate: {summary['saved']} of {args.tasks} trials saved in {wall:.0f} s with {args.workers} worker(s): "
          f"{60 * run['trials'] / max(wall, 1e-9):.1f} trials/min, {run['frames_per_second']} frames/s, "
          f"mean {summary['mean_low_actions']} low-level actions")
    tried, discarded = summary["expert_tasks_tried"], summary["expert_discarded"]
    print(f"expert: {tried} sampled tasks, {discarded} discarded ({100 * summary['expert_discard_rate']:.1f} %), "
          f"{tried - discarded} saved ({100 * (tried - discarded) / max(tried, 1):.1f} %)")
    reasons = Counter(_reason_kind(r) for r in summary["discard_reasons"])
    for reason, n in reasons.most_common():
        print(f"  {n:4d}  {reason}")
    per_type = Counter()
    for record in read_progress(out):
        for d in record["discarded"]:
            per_type[d["task"]["task_type"]] += 1
    if per_type:
        print("  discards per task type: " + ", ".join(f"{t} {n}" for t, n in per_type.most_common()))

    saved = [str(out / r["path"]) for r in read_progress(out) if r["status"] == "saved"]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(tqdm(pool.map(replay_in_fresh_process, saved), total=len(saved), desc="replay", unit="trial"))
    failed = [(t, msg) for t, ok, msg in results if not ok]
    print(f"replay from file, fresh process each: {len(saved) - len(failed)} of {len(saved)} reach their goal")
    for trial, msg in failed:
        print(f"  FAILED {trial}: {msg}")

    fps = bare_navigation_fps(args.size, scenes=4)
    per_worker = run["frames_per_second"] / max(args.workers, 1)
    print(f"baseline: bare navigation {fps:.1f} frames/s in one process; generation {per_worker:.2f} frames/s per worker "
          f"= {fps / max(per_worker, 1e-9):.1f}x the cost of rendering the frames alone")
    (out / "bench_generate.json").write_text(json.dumps({"summary": summary, "replay_failed": failed, "bare_fps": fps}, indent=1))
    return 0


def _reason_kind(reason: str) -> str:
    """A discard reason without its instance ids and poses, so that reasons can be counted."""
    words = [w for w in reason.split() if "|" not in w and not w.startswith(("AgentPose", "cell=", "rotation=", "horizon="))]
    return " ".join(w for w in words if not w.rstrip(":").isdigit())[:90]


if __name__ == "__main__":
    sys.exit(main())
