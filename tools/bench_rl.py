"""Environment steps per second of MocaSim/VDN-v0 under the RL library, against the bare simulator, in one run.

Measured, each over ``--steps`` steps after a warm-up:

* ``simulator``: ``Simulator.step`` alone (MoveAhead and turns, one frame rendered each), no environment;
* ``env``: ``VdnEnv.step`` with random moves (the simulator plus rewards, distances, the oracle, tokens);
* for each ``--workers`` N: ``vec-env`` (N wrapped environments stepped by an SB3 VecEnv with random moves:
  what vectorisation costs and gains) and ``a2c`` (SB3's A2C learning with the navigation policy as its
  features extractor: policy forward passes and updates included), in env steps per second over all workers.

On a 2-core machine more than 2 workers cannot speed anything up; the numbers say how much they cost.

    python tools/bench_rl.py                      # 40x40, 1/2/4 workers, 200 steps each
    python tools/bench_rl.py --size 64 --steps 1000 --workers 1 2 --json out/bench_rl.json
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (sets up rendering before anything imports MuJoCo)

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch


def _rate(steps: int, seconds: float) -> float:
    return steps / max(seconds, 1e-9)


def bench_simulator(env_config, steps: int) -> float:
    """Steps/s of the bare simulator in the environment's first scene."""
    env = env_config.make()
    env.reset(seed=0)
    sim = env.unwrapped.sim
    cycle = ("MoveAhead", "RotateLeft", "MoveAhead", "RotateRight", "RotateRight", "MoveAhead", "RotateLeft")
    for a in cycle:
        sim.step(a)
    t = time.perf_counter()
    for i in range(steps):
        sim.step(cycle[i % len(cycle)])
        sim.rgb()
    rate = _rate(steps, time.perf_counter() - t)
    env.close()
    return rate


def bench_env(env_config, steps: int, seed: int = 0) -> float:
    """Steps/s of VdnEnv with random moves (resets included)."""
    env = env_config.make()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(int(rng.integers(5)))
        if terminated or truncated:
            env.reset()
    rate = _rate(steps, time.perf_counter() - t)
    env.close()
    return rate


def bench_library(env_config, sizes, workers: int, steps: int, vec: str, n_steps: int) -> dict:
    """Steps/s of an SB3 VecEnv of ``workers`` environments, random actions, then of A2C learning on it."""
    from stable_baselines3 import A2C

    from agents.nav.policy import NavPolicyConfig
    from agents.nav.sb3 import make_venv, policy_kwargs
    from moca_sim.envs.vdn import navigation_vocab

    venv = make_venv(env_config, sizes.window, workers, vec)
    try:
        venv.seed(0)
        venv.reset()
        n = int(venv.action_space.n)
        rng = np.random.default_rng(0)
        rounds = max(1, steps // workers)
        t = time.perf_counter()
        for _ in range(rounds):
            venv.step(rng.integers(0, 5, workers))  # moves only, as bench_env
        vec_rate = _rate(rounds * workers, time.perf_counter() - t)
        config = NavPolicyConfig(n_actions=n, vocab_size=len(navigation_vocab()), **sizes.__dict__)
        model = A2C("MultiInputPolicy", venv, n_steps=n_steps, policy_kwargs=policy_kwargs(config), seed=0,
                    device="cpu")
        model.learn(n_steps * workers)  # warm-up
        t = time.perf_counter()
        model.learn(max(steps, n_steps * workers), reset_num_timesteps=False)
        done = max(steps, n_steps * workers)
        learn_rate = _rate(done, time.perf_counter() - t)
    finally:
        venv.close()
    return {"workers": workers, "vec_env": vec_rate, "a2c": learn_rate}


def main(argv: list[str] | None = None) -> dict:
    from agents.nav.config import TINY_ENV, PolicySizes

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--size", type=int, default=40, help="frame width and height (default 40)")
    p.add_argument("--steps", type=int, default=200, help="steps per measurement (default 200)")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4], help="worker counts (default 1 2 4)")
    p.add_argument("--vec", choices=["subproc", "dummy"], default="subproc",
                   help="workers as processes (subproc, default) or in this process (dummy)")
    p.add_argument("--n-steps", type=int, default=16, help="A2C steps per worker per update (default 16)")
    p.add_argument("--window", type=int, default=8, help="history window of the policy (default 8)")
    p.add_argument("--all-scenes", action="store_true",
                   help="draw every room type and train floor plan (scene builds included) instead of one kitchen")
    p.add_argument("--json", help="also write the numbers to this file")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    env_config = replace(TINY_ENV, size=args.size, max_steps=60)
    if args.all_scenes:
        env_config = replace(env_config, room_types=None, scene_seeds=None)
    sizes = PolicySizes(window=args.window)
    result = {"size": args.size, "steps": args.steps, "vec": args.vec, "window": args.window,
              "simulator": bench_simulator(env_config, args.steps), "env": bench_env(env_config, args.steps),
              "library": [bench_library(env_config, sizes, w, args.steps, args.vec, args.n_steps)
                          for w in args.workers]}
    print(f"{args.size}x{args.size} frames, {args.steps} steps each, policy window {args.window}, {args.vec} workers")
    print(f"bare simulator       {result['simulator']:8.1f} steps/s")
    print(f"VdnEnv (1 process)   {result['env']:8.1f} steps/s")
    print("workers  vec-env steps/s  A2C learning steps/s  (all workers)")
    for r in result["library"]:
        print(f"{r['workers']:7d}  {r['vec_env']:15.1f}  {r['a2c']:20.1f}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return result


if __name__ == "__main__":
    main()
