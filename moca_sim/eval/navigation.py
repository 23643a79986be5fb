"""Rolling out and scoring agents on navigation episodes (:mod:`moca_sim.tasks.navigation`) in the
simulator, with the two baselines every navigation table is read against: the shortest-path agent
(the ceiling: it walks the reference path and stops) and a seeded random walker (the floor).

An agent here answers :meth:`act` with a navigation action name (``MoveAhead``, ``RotateLeft``,
``RotateRight``, ``LookUp``, ``LookDown``), ``OpenObject`` (a house's door in front of it:
:func:`~moca_sim.tasks.navigation.step_navigation`) or ``Stop``, after :meth:`reset` with the episode; it
is stepped in the simulator without frames (the baselines need none), for at most
:data:`MAX_NAV_STEPS` steps. Distances are geodesic on the grid with every door open (a shut door costs
the action that opens it, not a detour). Each walk becomes a :class:`~moca_sim.eval.metrics.NavigationRecord`,
scored by :func:`~moca_sim.eval.metrics.score_navigation_episode` and summarised by
:func:`~moca_sim.eval.metrics.summarize_navigation_episodes`.

:func:`evaluate_navigation_dataset` (``moca-sim eval --task-family navigation``) runs an agent on every
episode of a split of a navigation dataset (:mod:`moca_sim.data.navigation`) as the ALFRED runner does
(:mod:`moca_sim.eval.runner`): ``eval.json`` (what was evaluated; other settings into the same folder are
refused), ``episodes.jsonl`` (one record per finished episode, appended as it finishes, so an interrupted
run resumes without redoing any), ``summary.json`` and ``results.md`` (every navigation metric, overall and
per task type, with the Wilson 95 % interval on success).
"""

from __future__ import annotations

import importlib
import json
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from moca_sim.catalog import ROOM_TYPES
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.eval.metrics import (
    NavigationRecord,
    score_navigation_episode,
    summarize_navigation_episodes,
)
from moca_sim.scene.generate import generate_scene
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.simulator import Event, SimConfig, Simulator
from moca_sim.tasks.navigation import OPEN_DOOR, NavigationEpisode, sample_navigation_episodes, step_navigation

#: The most steps (``Stop`` not counted) an agent gets in a navigation episode.
MAX_NAV_STEPS = 200
NAV_ACTIONS = ("MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown")


class NavigationAgent(Protocol):
    def reset(self, episode: NavigationEpisode) -> None: ...

    def act(self, event: Event) -> str: ...


class ShortestPathAgent:
    """The ceiling: walks the episode's reference path (:attr:`NavigationEpisode.reference_actions`), then stops."""

    def reset(self, episode: NavigationEpisode) -> None:
        self.plan = [*episode.reference_actions, "Stop"]

    def act(self, event: Event) -> str:
        return self.plan.pop(0)


class RandomWalkAgent:
    """The floor: at each step ``Stop`` with ``stop_probability``, else ``MoveAhead``, ``RotateLeft`` or
    ``RotateRight`` uniformly, drawn from ``numpy.random.default_rng((seed, episode.seed))``."""

    def __init__(self, seed: int = 0, stop_probability: float = 0.05):
        if not 0.0 <= stop_probability <= 1.0:
            raise InvalidValueError(f"stop_probability must be in [0, 1], got {stop_probability!r}")
        self.seed, self.stop_probability = seed, stop_probability

    def reset(self, episode: NavigationEpisode) -> None:
        self.rng = np.random.default_rng((self.seed, episode.seed))

    def act(self, event: Event) -> str:
        if self.rng.random() < self.stop_probability:
            return "Stop"
        return NAV_ACTIONS[int(self.rng.integers(3))]


BASELINES = {"shortest_path": ShortestPathAgent, "random": RandomWalkAgent}


def rollout(sim: Simulator, spec: SceneSpec, episode: NavigationEpisode, agent: NavigationAgent,
            max_steps: int = MAX_NAV_STEPS) -> NavigationRecord:
    """Walk ``agent`` through ``episode`` in ``sim`` (reset on ``spec`` unless it is there already; the
    agent is stood at the start) until it says ``Stop`` or has taken ``max_steps`` steps."""
    if spec.scene_id != episode.scene_id or spec.hash() != episode.scene_hash:
        raise InvalidValueError(f"episode {episode.episode_id} is not in scene {spec.scene_id} (or the scene changed)")
    if sim.spec is None or sim.spec.scene_id != spec.scene_id or sim.finished:
        event = sim.reset(spec, episode.start)
    else:
        event = sim.teleport(episode.start)
    agent.reset(episode)
    cells = [sim.pose.cell]
    steps = 0
    with sim.without_frames():
        while steps < max_steps:
            action = agent.act(event)
            if action in ("Stop", "<<stop>>"):
                break
            if action not in NAV_ACTIONS and action != OPEN_DOOR:
                raise InvalidValueError(f"not a navigation action: {action!r}; valid: {', '.join(NAV_ACTIONS)}, "
                                        f"{OPEN_DOOR}, Stop")
            event = step_navigation(sim, action)
            steps += 1
            cells.append(sim.pose.cell)
    return NavigationRecord(episode.episode_id, episode.task_type, tuple(cells), episode.goal_cells, episode.path,
                            episode.success_radius, steps)


def evaluate_navigation(scenes: Iterable[tuple[SceneSpec, Sequence[NavigationEpisode]]], agent: NavigationAgent,
                        sim: Simulator | None = None, max_steps: int = MAX_NAV_STEPS) -> tuple[list[dict], dict]:
    """Roll ``agent`` out on every episode of every scene and score it: the per-episode scores and their
    summary (:func:`~moca_sim.eval.metrics.summarize_navigation_episodes`)."""
    own = sim is None
    sim = Simulator(SimConfig(width=32, height=32)) if own else sim
    scores = []
    try:
        for spec, episodes in scenes:
            for episode in episodes:
                record = rollout(sim, spec, episode, agent, max_steps)
                scores.append(score_navigation_episode(record, sim.open_grid))
    finally:
        if own:
            sim.close()
    return scores, summarize_navigation_episodes(scores)


def navigation_baselines(room_types: Sequence[str] = ROOM_TYPES, scene_seeds: Sequence[int] = (0,),
                         episodes: int = 5, seed: int = 0) -> dict[str, dict]:
    """The baselines' summaries (:data:`BASELINES`: the shortest-path agent, the random walker seeded
    ``seed``) on ``episodes`` navigation episodes (seeds 0..episodes-1) in each generated scene of
    ``room_types`` × ``scene_seeds``."""
    scenes = []
    for room_type in room_types:
        for s in scene_seeds:
            spec = generate_scene(room_type, s)
            scenes.append((spec, sample_navigation_episodes(spec, range(episodes))))
    agents = {"shortest_path": ShortestPathAgent(), "random": RandomWalkAgent(seed)}
    with Simulator(SimConfig(width=32, height=32)) as sim:
        return {name: evaluate_navigation(scenes, agent, sim)[1] for name, agent in agents.items()}


# --- evaluating over a dataset --------------------------------------------------------------
#: The agents ``moca-sim eval --task-family navigation`` knows by name: the ceiling and the floor. Any other
#: is named ``package.module:factory``, called as ``factory(seed=...)``, returning a :class:`NavigationAgent`.
NAVIGATION_AGENTS = ("shortest-path", "random")


def load_navigation_agent(name: str, seed: int = 0) -> NavigationAgent:
    """The navigation agent ``name`` (:data:`NAVIGATION_AGENTS`, or ``package.module:factory``) seeded ``seed``."""
    if name in ("shortest-path", "shortest_path"):
        return ShortestPathAgent()
    if name == "random":
        return RandomWalkAgent(seed)
    if ":" not in name:
        raise UnknownNameError("navigation agent (or give package.module:factory)", name, NAVIGATION_AGENTS)
    module, _, attr = name.partition(":")
    try:
        factory = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise InvalidValueError(f"navigation agent {name!r} cannot be loaded: {e}") from None
    agent = factory(seed=seed)
    if not (callable(getattr(agent, "reset", None)) and callable(getattr(agent, "act", None))):
        raise InvalidValueError(f"{name} made {type(agent).__name__}, which has no reset(episode) and act(event)")
    return agent


@dataclass(frozen=True)
class NavigationEvalSettings:
    """What a navigation evaluation run is: which agent on which split of which dataset, for how many steps."""

    agent: str
    data: str
    split: str
    seed: int = 0
    max_steps: int = MAX_NAV_STEPS
    task_family: str = "navigation"


_worker: dict = {}


def _init_worker(settings: NavigationEvalSettings) -> None:
    from moca_sim.data.navigation import check_navigation_dataset

    check_navigation_dataset(settings.data)
    _close_worker()
    _worker.update(settings=settings, agent=load_navigation_agent(settings.agent, settings.seed),
                   sim=Simulator(SimConfig(width=32, height=32)))


def _close_worker() -> None:
    if "sim" in _worker:
        _worker["sim"].close()
    _worker.clear()


def _episode_job(rel: str) -> dict:
    """Evaluate one episode (its folder relative to the dataset) in this worker: its record, or an error record."""
    from moca_sim.data.navigation import read_navigation_record, record_episode, record_scene
    from moca_sim.data.splits import TEST_SPLITS

    s: NavigationEvalSettings = _worker["settings"]
    data = Path(s.data)
    try:
        record = read_navigation_record(data / "answers" / rel if s.split in TEST_SPLITS else data / rel)
        episode, spec = record_episode(record), record_scene(data, record)
        sim = _worker["sim"]
        walked = rollout(sim, spec, episode, _worker["agent"], s.max_steps)
        score = score_navigation_episode(walked, sim.open_grid)
        return {"episode": rel, "id": record["id"], "scan": record["scan"], **score,
                "cells": [list(c) for c in walked.cells]}
    except Exception as e:  # logged and retried on the next run; the run goes on
        return {"episode": rel, "error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}


def _episode_lost(rel: str, reason: str) -> dict:
    return {"episode": rel, "error": f"WorkerLost: {reason}"}


def evaluate_navigation_dataset(settings: NavigationEvalSettings, out: str | Path, workers: int | None = 1,
                                max_episodes: int | None = None, progress: bool = True, backend: str = "local",
                                address: str | None = None) -> dict:
    """Run (or resume) ``settings.agent`` on every episode of ``settings.split`` of the navigation dataset
    ``settings.data`` (the first ``max_episodes``) into ``out``; the summary (see the module docstring)."""
    from tqdm import tqdm

    from moca_sim.data.navigation import check_navigation_dataset, episode_dirs
    from moca_sim.jobs import append_jsonl, keep_settings, make_folder, open_log, read_jsonl, run_jobs, worker_count

    workers = worker_count(workers, backend, address)
    if max_episodes is not None and max_episodes < 1:
        raise InvalidValueError(f"--max-episodes must be at least 1, got {max_episodes}")
    if isinstance(settings.max_steps, bool) or not isinstance(settings.max_steps, int) or settings.max_steps < 1:
        raise InvalidValueError(f"max_steps must be at least 1, got {settings.max_steps!r}")
    data = check_navigation_dataset(settings.data)
    episodes = [str(p.relative_to(data)) for p in episode_dirs(data, settings.split)][:max_episodes]
    if not episodes:
        raise InvalidValueError(f"split {settings.split} of {data} has no episodes")
    load_navigation_agent(settings.agent, settings.seed)  # a bad agent fails here, before any work
    out = make_folder(out)
    keep_settings(out / "eval.json", asdict(settings), "evaluated with")
    log_path = out / "episodes.jsonl"
    done = {r["episode"] for r in read_jsonl(log_path) if "error" not in r}
    todo = [e for e in episodes if e not in done]
    t0 = time.perf_counter()
    errors = 0
    with open_log(log_path) as log, tqdm(total=len(episodes), initial=len(episodes) - len(todo), disable=not progress,
                                         desc="episodes", unit="ep") as bar:
        try:
            for record in run_jobs(_episode_job, todo, workers, _init_worker,
                                   (replace(settings, data=str(data.resolve())),), backend, address, _episode_lost):
                append_jsonl(log, record)
                bar.update(1)
                if "error" in record:
                    errors += 1
                    bar.write(f"{record['episode']}: {record['error']}")
        finally:
            _close_worker()
    seconds = time.perf_counter() - t0
    records = {r["episode"]: r for r in read_jsonl(log_path) if "error" not in r}
    scores = [records[e] for e in episodes if e in records]
    head = {"task_family": "navigation", "agent": settings.agent, "split": settings.split, "data": settings.data,
            "seed": settings.seed}
    summary = {**head, **summarize_navigation_episodes(scores)} if scores else {**head, "episodes": 0}
    summary["missing"] = len(episodes) - len(scores)
    summary["this_run"] = {"episodes": len(todo), "errors": errors, "seconds": round(seconds, 1), "workers": workers,
                           "backend": backend,
                           "episodes_per_minute": round(60 * len(todo) / seconds, 2) if seconds > 0 and todo else 0.0}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True))
    (out / "results.md").write_text(navigation_results_table(summary))
    return summary


def navigation_results_table(summary: dict) -> str:
    """A markdown table of a navigation evaluation's summary: overall and per task type."""
    title = f"# {summary['agent']} on {summary['split']} (navigation)\n\n"
    if summary.get("episodes", 0) == 0:
        return title + "No finished episodes.\n"
    lines = ["| task type | episodes | SR (95 % CI) | OSR | SPL | NE (m) | goal progress (m) | nDTW | SDTW | steps "
             "| questions | answers closer |", "|---|" + "---:|" * 11]
    for name, s in [("all", summary), *summary["per_task_type"].items()]:
        low, high = s["success_ci"]
        closer = "–" if s["closer_share"] is None else f"{100 * s['closer_share']:.1f}"
        lines.append(f"| {name} | {s['episodes']} | {100 * s['success']:.1f} ({100 * low:.1f}–{100 * high:.1f}) | "
                     f"{100 * s['oracle_success']:.1f} | {100 * s['spl']:.1f} | {s['navigation_error']:.2f} | "
                     f"{s['goal_progress']:.2f} | {s['ndtw']:.3f} | {s['sdtw']:.3f} | {s['steps']:.1f} | "
                     f"{s['questions_per_episode']:.2f} | {closer} |")
    return title + "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:  # pragma: no cover - a printout
    """Print the baselines' navigation metrics: ``python -m moca_sim.eval.navigation [EPISODES]``."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    results = navigation_baselines(episodes=int(args[0]) if args else 5)
    keys = ("episodes", "success", "oracle_success", "spl", "navigation_error", "goal_progress", "ndtw", "sdtw",
            "steps")
    print("| agent | " + " | ".join(keys) + " |")
    print("|---|" + "---:|" * len(keys))
    for name, summary in results.items():
        print(f"| {name} | " + " | ".join(f"{summary[k]:.3g}" for k in keys) + " |")


if __name__ == "__main__":  # pragma: no cover
    main()
