"""The evaluation runner: an agent on every trial of a split, in parallel, resumably, with a summary.

``evaluate`` writes into its output folder:

- ``eval.json``: what was evaluated (agent, data, split, seed, mode); a rerun with other settings
  into the same folder is refused rather than mixed in;
- ``episodes.jsonl`` (or ``subgoals.jsonl`` with ``subgoals=True``): one record per finished
  episode, appended as it finishes, so an interrupted run resumes without redoing any;
- ``summary.json`` and ``results.md``: ALFRED's metrics overall and per task type (subgoal mode:
  per subgoal type, and the navigation metrics of the GotoLocation segments).

Everything an episode does follows from the agent's seed and the trial, so a deterministic agent
gives the same records, and the same summary, however often the run is interrupted.
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from moca_sim.data.datasets import trial_dirs
from moca_sim.errors import InvalidValueError
from moca_sim.eval.metrics import (
    EpisodeScore,
    SubgoalScore,
    navigation_metrics,
    summarize,
    summarize_navigation,
    summarize_subgoals,
)
from moca_sim.jobs import append_jsonl, keep_settings, open_log, read_jsonl, run_jobs, worker_count

#: A GotoLocation segment succeeds in the navigation metrics within this geodesic distance (m) of
#: the expert's end cell: about an arm's reach plus a grid step, in rooms 4–7 m across (R2R's 3 m
#: would count most of a room as arrived).
NAV_RADIUS = 1.0


@dataclass(frozen=True)
class EvalSettings:
    """What an evaluation run is: which agent on which split of which dataset, and how."""

    agent: str
    data: str
    split: str
    seed: int = 0
    annotation: int = 0
    checkpoint: str | None = None
    subgoals: bool = False
    max_steps: int = 1000
    max_fails: int = 10


_worker: dict = {}


def _init_worker(settings: EvalSettings, workers: int = 1) -> None:
    """Load the agent in this process. With several workers each gets one thread for its numerics
    (unless the user set ``OMP_NUM_THREADS``): a learned agent's small per-step models run several
    times slower when the workers' threads outnumber the cores."""
    import os

    from moca_sim.eval.agent import load_agent

    if workers > 1:
        os.environ.setdefault("OMP_NUM_THREADS", "1")
    if not Path(settings.data).is_dir():
        import socket

        raise InvalidValueError(f"the dataset {settings.data} is not there on the worker's machine "
                                f"({socket.gethostname()}): with Ray on several machines, --data must be a folder "
                                "that every node shares, at the same path (docs/cluster.md)")

    _close_worker()
    agent = load_agent(settings.agent, settings.seed, settings.data, settings.checkpoint)
    _worker.update(settings=settings, agent=agent, sims={})


def _close_worker() -> None:
    """Close this process's simulators (their GL contexts) and forget its agent."""
    for sim in _worker.get("sims", {}).values():
        sim.close()
    _worker.clear()


def _simulator(trial):
    """This worker's simulator for the trial's frame size and interaction mode (made once, reset per episode)."""
    from moca_sim.data.trajectory import replay_config
    from moca_sim.sim.simulator import Simulator

    config = replay_config(trial.answers)
    sims = _worker["sims"]
    if config not in sims:
        sims[config] = Simulator(config)
    return sims[config]


def _job(job: tuple[str, int | None]) -> dict:
    """Evaluate one trial (or one subgoal of it) in this worker; the record, or an error record."""
    from moca_sim.eval.episode import load_trial, run_episode, run_subgoal

    rel, k = job
    s: EvalSettings = _worker["settings"]
    data = Path(s.data)
    try:
        trial = load_trial(data, data / rel, s.split)
        sim = _simulator(trial)
        if k is None:
            return run_episode(sim, _worker["agent"], trial, s.annotation, s.max_steps, s.max_fails)
        record = run_subgoal(sim, _worker["agent"], trial, k, s.annotation, s.max_steps, s.max_fails)
        if record["subgoal"] == "GotoLocation":
            record["navigation"] = navigation_metrics([tuple(c) for c in record["path"]], tuple(record["goal_cell"]),
                                                      sim.grid, NAV_RADIUS)
        return record
    except Exception as e:  # logged and retried on the next run; the run goes on
        return {"trial": rel, "subgoal_index": k, "error": f"{type(e).__name__}: {e}",
                "traceback": traceback.format_exc()}


def _lost(job: tuple[str, int | None], reason: str) -> dict:
    """The error record of an episode whose worker died every time it was given it (retried on the next run)."""
    rel, k = job
    return {"trial": rel, "subgoal_index": k, "error": f"WorkerLost: {reason}"}


def _key(record: dict) -> tuple:
    return record["trial"], record.get("subgoal_index")


def _jobs(settings: EvalSettings, trials: list[str]) -> list[tuple[str, int | None]]:
    if not settings.subgoals:
        return [(rel, None) for rel in trials]
    from moca_sim.eval.episode import load_trial

    data = Path(settings.data)
    return [(rel, k) for rel in trials for k in range(len(load_trial(data, data / rel, settings.split).subgoals))]


def evaluate(settings: EvalSettings, out: str | Path, workers: int | None = 1, max_episodes: int | None = None,
             progress: bool = True, backend: str = "local", address: str | None = None) -> dict:
    """Run (or resume) an evaluation into ``out``; its summary.

    ``backend="ray"`` runs the episodes on the Ray cluster at ``address`` (:func:`moca_sim.jobs.run_jobs`;
    ``workers`` None: one per CPU of it), whose records are the local workers' (the data folder must be
    at the same path on every node)."""
    from tqdm import tqdm

    from moca_sim.eval.agent import load_agent

    workers = worker_count(workers, backend, address)
    if max_episodes is not None and max_episodes < 1:
        raise InvalidValueError(f"--max-episodes must be at least 1, got {max_episodes}")
    data = Path(settings.data)
    trials = [str(p.relative_to(data)) for p in trial_dirs(data, settings.split)][:max_episodes]
    if not trials:
        raise InvalidValueError(f"split {settings.split} of {data} has no trials")
    # a bad agent fails here, before any work
    load_agent(settings.agent, settings.seed, settings.data, settings.checkpoint)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keep_settings(out / "eval.json", asdict(settings), "evaluated with")
    log_path = out / ("subgoals.jsonl" if settings.subgoals else "episodes.jsonl")
    jobs = _jobs(settings, trials)
    done = {_key(r) for r in read_jsonl(log_path) if "error" not in r}
    todo = [j for j in jobs if j not in done]
    t0 = time.perf_counter()
    errors = 0
    with open_log(log_path) as log, tqdm(total=len(jobs), initial=len(jobs) - len(todo), disable=not progress,
                                         desc="subgoals" if settings.subgoals else "episodes", unit="ep") as bar:
        # the workers get the data folder's absolute path (a Ray worker's working folder is not this one's)
        worker_settings = replace(settings, data=str(data.resolve()))
        for record in run_jobs(_job, todo, workers, _init_worker, (worker_settings, min(workers, len(todo))),
                               backend, address, _lost):
            append_jsonl(log, record)
            bar.update(1)
            if "error" in record:
                errors += 1
                bar.write(f"{record['trial']}: {record['error']}")
    _close_worker()  # the simulators of a run in this process (workers=1); a pool's went with it
    seconds = time.perf_counter() - t0
    wanted = set(jobs)
    records = {_key(r): r for r in read_jsonl(log_path) if "error" not in r and _key(r) in wanted}
    summary = summarize_records(settings, [records[j] for j in jobs if j in records])
    summary["missing"] = len(jobs) - len(records)
    summary["trials"] = len(trials)
    summary["this_run"] = {"episodes": len(todo), "errors": errors, "seconds": round(seconds, 1), "workers": workers,
                           "backend": backend,
                           "episodes_per_minute": round(60 * len(todo) / seconds, 2) if seconds > 0 and todo else 0.0}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True))
    (out / "results.md").write_text(results_table(summary))
    return summary


def summarize_records(settings: EvalSettings, records: list[dict]) -> dict:
    """The summary of a run's records (episodes, or subgoals in subgoal mode)."""
    head = {"agent": settings.agent, "checkpoint": settings.checkpoint, "split": settings.split, "data": settings.data,
            "mode": "subgoals" if settings.subgoals else "tasks"}
    if not records:
        return {**head, "episodes": 0}
    if settings.subgoals:
        nav = [r["navigation"] for r in records if "navigation" in r]
        return {**head, "episodes": len(records),
                "subgoals": summarize_subgoals([SubgoalScore(r["subgoal"], r["success"], r["expert_length"], r["steps"])
                                                for r in records]),
                "navigation": {"radius_m": NAV_RADIUS, **summarize_navigation(nav)} if nav else None}
    return {**head, **summarize([EpisodeScore.from_record(r) for r in records]),
            "failures_per_episode": round(sum(r["failures"] for r in records) / len(records), 2),
            "mean_steps": round(sum(r["steps"] for r in records) / len(records), 1)}


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def results_table(summary: dict) -> str:
    """A markdown table of a summary (percentages)."""
    title = f"# {summary['agent']} on {summary['split']}\n\n"
    if summary.get("episodes", 0) == 0:
        return title + "No finished episodes.\n"
    if summary["mode"] == "subgoals":
        lines = ["| subgoal | episodes | SR | PLW SR |", "|---|---:|---:|---:|"]
        lines += [f"| {name} | {s['episodes']} | {_pct(s['success_rate'])} | {_pct(s['plw_success_rate'])} |"
                  for name, s in summary["subgoals"].items()]
        nav = summary.get("navigation")
        if nav:
            lines += ["", f"Navigation (GotoLocation segments, success within {nav['radius_m']} m geodesic):", "",
                      "| segments | NE (m) | SR | OSR | SPL | goal progress (m) |", "|---:|---:|---:|---:|---:|---:|",
                      f"| {nav['episodes']} | {nav['navigation_error']:.2f} | {_pct(nav['success'])} | "
                      f"{_pct(nav['oracle_success'])} | {_pct(nav['spl'])} | {nav['goal_progress']:.2f} |"]
        return title + "\n".join(lines) + "\n"
    lines = ["| task type | episodes | SR | GC | PLW SR | PLW GC |", "|---|---:|---:|---:|---:|---:|"]
    rows = [("all", summary), *summary["per_task_type"].items()]
    lines += [f"| {name} | {s['episodes']} | {_pct(s['success_rate'])} | {_pct(s['goal_condition_rate'])} | "
              f"{_pct(s['plw_success_rate'])} | {_pct(s['plw_goal_condition_rate'])} |" for name, s in rows]
    return title + "\n".join(lines) + "\n"


def episode_record(run: str | Path, episode: str) -> dict:
    """One episode record of an evaluation folder: by its index in the split's order, or by task_id."""
    records = sorted((r for r in read_jsonl(Path(run) / "episodes.jsonl") if "error" not in r),
                     key=lambda r: r["trial"])
    if not records:
        raise InvalidValueError(f"{run} has no finished episodes (episodes.jsonl)")
    if episode.isdigit():
        if int(episode) >= len(records):
            raise InvalidValueError(f"episode {episode} is out of range: {run} has {len(records)} episodes "
                                    f"(0..{len(records) - 1})")
        return records[int(episode)]
    found = [r for r in records if r["task_id"] == episode]
    if not found:
        raise InvalidValueError(f"no episode with task_id {episode!r} in {run}; "
                                f"task_ids there: {', '.join(r['task_id'] for r in records[:5])}...")
    return found[0]
