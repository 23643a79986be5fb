"""Dataset-generation benchmark: the expert's discard rate, replay from file, and throughput.

  generate   ``generate_dataset`` of ``--tasks`` train trials (the seven task types in turn, each
             in its room types in turn, as the generator draws them) at ``--size`` pixels, once for
             each of ``--workers`` (default 1 and 2 processes, fresh folders): demonstrations per
             minute, CPU-seconds per demonstration (the workers' and the driver's), frames per
             second, mean demonstration length, whether the runs wrote the same files, and the
             expert's discard rate: of every task the sampler declared valid, the share that did
             not end in a saved demonstration (the expert found no plan, or its demonstration did
             not replay), with the reasons counted; against the targets (with 2 workers ≥ 40
             demonstrations a minute, ≤ 3 CPU-seconds each, a save rate ≥ 99.5 %)
  replay     every saved trial replayed from its ``traj_data.json`` alone in a fresh process
             (``moca-sim replay``): how many reach their goal
  baseline   frames/s of bare ``Simulator.step`` navigation in the same scenes and at the same size,
             measured in the same run; the ratio says what the expert, its verification replay,
             the language and the files cost on top of rendering the frames
  ray        with ``--backend local ray``, each worker count runs on both backends in the same run
             (ray: the cluster at ``--address``, or a local one of this machine's cores): demos/min
             on each, the overhead Ray adds per trial, the round trip of an empty job through one
             actor, and the throughput each added node would give from the cost of a trial
             (docs/cluster.md)

    python tools/bench_generate.py --tasks 20
    python tools/bench_generate.py --tasks 100 --workers 2 --out out/bench_generate
    python tools/bench_generate.py --tasks 20 --workers 2 --backend local ray
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import filecmp
import json
import os
import resource
import shutil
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
from moca_sim.jobs import BACKENDS, connect_ray, run_jobs
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.episode import sample_episode


def replay_in_fresh_process(trial: str) -> tuple[str, bool, str]:
    result = subprocess.run(
        [sys.executable, "-m", "moca_sim.cli", "replay", "--trial", trial], capture_output=True, text=True
    )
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
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to run with (default 1 2)")
    p.add_argument("--size", type=int, default=300, help="frame size (default 300, ALFRED's)")
    p.add_argument(
        "--out", default=None, help="folder to keep the datasets in, one per worker count (default: a temporary one)"
    )
    p.add_argument("--backend", nargs="+", choices=BACKENDS, default=["local"],
                   help="backends to run each worker count on (default local; local ray compares them)")
    p.add_argument("--address", default=None, help="with ray: the cluster (default: a local one of this machine)")
    p.add_argument("--ray-niceness", type=int, default=0,
                   help="with ray and no --address: the niceness of the local cluster's workers (default 0, as the "
                   "local workers'; Ray's own default, 15, makes them yield to any other work on the machine)")
    args = p.parse_args()
    if any(w < 1 for w in args.workers):
        p.error(f"--workers must be positive counts, got {args.workers}")

    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_generate_"))
    if "ray" in args.backend:
        t0 = time.perf_counter()
        os.environ.setdefault("RAY_worker_niceness", str(args.ray_niceness))  # read by a cluster started here
        ray = connect_ray(args.address)  # before the clock starts: a cluster is started once, not per run
        print(f"ray: connected in {time.perf_counter() - t0:.1f} s to a cluster of "
              f"{ray.cluster_resources().get('CPU', 0):g} CPUs on {len(ray.nodes())} node(s)")
    runs = {}
    for workers in args.workers:
        for backend in args.backend:
            out = root / f"{backend}_workers_{workers}"
            shutil.rmtree(out, ignore_errors=True)  # a fresh run: resumed trials would not be timed
            cpu0, t0 = _cpu_seconds(), time.perf_counter()
            summary = generate_dataset(out, {"train": args.tasks}, workers, GenerationOptions(args.size, args.size),
                                       backend=backend, address=args.address)
            wall, cpu = time.perf_counter() - t0, _cpu_seconds() - cpu0
            runs[backend, workers] = (out, summary, wall, cpu)
            saved = max(summary["saved"], 1)
            cost = (f"{cpu / saved:.2f} CPU-s per demo" if backend == "local" else
                    f"{_trial_seconds(out) / saved:.2f} worker-s per demo")  # Ray's workers are not our children
            print(f"\ngenerate: {summary['saved']} of {args.tasks} trials saved in {wall:.0f} s with {workers} "
                  f"{backend} worker(s): {60 * summary['saved'] / max(wall, 1e-9):.1f} demos/min, {cost}, "
                  f"{summary['this_run']['frames_per_second']} frames/s, "
                  f"mean {summary['mean_low_actions']} low-level actions")
    first_key = next(iter(runs))
    first = runs[first_key][0]
    for key in list(runs)[1:]:
        same = _same_trials(first, runs[key][0])
        print(f"files: {first_key[1]} {first_key[0]} and {key[1]} {key[0]} worker(s) wrote "
              f"{'the same' if same else 'DIFFERENT'} trials")
    ray_report = _ray_report(runs, args) if "ray" in args.backend else None
    workers = max(args.workers)
    out, summary, wall, cpu = runs[args.backend[0], workers]
    run = summary["this_run"]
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
    with ProcessPoolExecutor(workers) as pool:
        results = list(tqdm(pool.map(replay_in_fresh_process, saved), total=len(saved), desc="replay", unit="trial"))
    failed = [(t, msg) for t, ok, msg in results if not ok]
    print(f"replay from file, fresh process each: {len(saved) - len(failed)} of {len(saved)} reach their goal")
    for trial, msg in failed:
        print(f"  FAILED {trial}: {msg}")

    fps = bare_navigation_fps(args.size, scenes=4)
    per_worker = run["frames_per_second"] / workers
    print(
        f"baseline: bare navigation {fps:.1f} frames/s in one process; generation {per_worker:.2f} frames/s per worker "
        f"= {fps / max(per_worker, 1e-9):.1f}x the cost of rendering the frames alone"
    )
    rate, cpu_each = 60 * summary["saved"] / max(wall, 1e-9), cpu / max(summary["saved"], 1)
    save_rate = (tried - discarded) / max(tried, 1)
    for what, ok in ((f"{rate:.1f} demos/min with {workers} workers >= 40", rate >= 40),
                     (f"{cpu_each:.2f} CPU-s per demo <= 3", cpu_each <= 3),
                     (f"save rate {100 * save_rate:.1f} % >= 99.5 %", save_rate >= 0.995),
                     (f"{len(saved) - len(failed)} of {len(saved)} replay", not failed)):
        print(f"target: {what}: {'PASS' if ok else 'MISS'}")
    (root / "bench_generate.json").write_text(
        json.dumps({"summary": summary, "replay_failed": failed, "bare_fps": fps, "demos_per_min": rate,
                    "cpu_seconds_per_demo": cpu_each, "ray": ray_report}, indent=1)
    )
    return 0


def _noop(job: int) -> int:
    return job


def _ray_report(runs: dict, args) -> dict:
    """Ray against the local backend at each worker count, its round trip per job, and the projection per node."""
    import ray

    report = {}
    for workers in args.workers:
        if ("local", workers) not in runs:
            continue
        (_, local, local_wall, _), (_, remote, ray_wall, _) = runs["local", workers], runs["ray", workers]
        rates = [60 * s["saved"] / max(w, 1e-9) for s, w in ((local, local_wall), (remote, ray_wall))]
        per_task = (ray_wall - local_wall) / max(args.tasks, 1) * workers  # on each worker, per trial
        report[workers] = {"local_demos_per_min": round(rates[0], 1), "ray_demos_per_min": round(rates[1], 1),
                           "ray_overhead_s_per_trial": round(per_task, 3)}
        print(f"ray: {workers} worker(s): {rates[1]:.1f} demos/min on Ray, {rates[0]:.1f} locally "
              f"({100 * (rates[1] / max(rates[0], 1e-9) - 1):+.1f} %): {per_task:+.2f} s per trial and worker "
              "(worker start-up included)")
    n = 200
    times = []
    for _ in run_jobs(_noop, list(range(n)), 1, backend="ray", address=args.address):
        times.append(time.perf_counter())
    round_trip = (times[-1] - times[0]) / (n - 1)
    # a trial's cost: the CPU-seconds of a local run where there is one (what a core of an idle node spends),
    # else the Ray workers' own time on it (wall time, so more than that where the cores are shared)
    local = [(s["saved"], cpu) for (backend, _), (_, s, _, cpu) in runs.items() if backend == "local" and s["saved"]]
    if local:
        trial_s, what = min(cpu / saved for saved, cpu in local), "CPU-s (local run)"
    else:
        out = runs["ray", max(args.workers)][0]
        trial_s = _trial_seconds(out) / max(len([r for r in read_progress(out) if r["status"] == "saved"]), 1)
        what = "worker-s (Ray run, wall time)"
    cpus = int(ray.cluster_resources().get("CPU", 1) / max(len(ray.nodes()), 1))
    per_node = 60 * cpus / (trial_s + round_trip)
    print(f"ray: an empty job's round trip through one actor {1000 * round_trip:.1f} ms; a trial costs {trial_s:.2f} "
          f"{what}, so each added node of {cpus} cores would give about {per_node:.0f} demos/min at "
          f"{args.size}x{args.size} (one worker per core; at {1000 * round_trip:.1f} ms a job, a driver handling one "
          f"job at a time would keep up with {1 / max(round_trip, 1e-9):.0f} jobs/s, "
          f"{60 / max(round_trip, 1e-9) / per_node:.0f} such nodes)")
    report.update(round_trip_s=round(round_trip, 4), seconds_per_trial=round(trial_s, 2), cores_per_node=cpus,
                  demos_per_min_per_node=round(per_node, 1))
    return report


def _trial_seconds(out: Path) -> float:
    """The workers' time on the saved trials of a run, from their progress records."""
    return sum(r.get("seconds", 0.0) for r in read_progress(out) if r["status"] == "saved")


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the generation workers), in seconds."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _same_trials(a: Path, b: Path) -> bool:
    """Whether two generated datasets hold byte-identical trial files (traj_data.json and frames)."""
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file() and "train" in p.parts)
    other = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file() and "train" in p.parts)
    return files == other and all(filecmp.cmp(a / f, b / f, shallow=False) for f in files)


def _reason_kind(reason: str) -> str:
    """A discard reason without its instance ids and poses, so that reasons can be counted."""
    words = [
        w for w in reason.split() if "|" not in w and not w.startswith(("AgentPose", "cell=", "rotation=", "horizon="))
    ]
    return " ".join(w for w in words if not w.rstrip(":").isdigit())[:90]


if __name__ == "__main__":
    sys.exit(main())
