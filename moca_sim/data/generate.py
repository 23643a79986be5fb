"""Dataset generation: expert demonstrations with language, rendered into ALFRED's layout, resumably.

Every trial is a pure function of (split, index) and the dataset's :class:`GenerationOptions`
(:func:`splits.episode_seeds`), so any one can be regenerated alone and two runs give the same
files. A trial is: sample an episode, let the expert solve it, replay it from its actions and
masks in a fresh simulator while rendering
(:func:`trajectory.record_trial`), annotate it, write it. A task the expert cannot solve, or a
demonstration that does not replay, is discarded and counted, and the index draws its next
task; nothing unverified is saved.

Progress lives in ``<out>/progress.jsonl``, one line per finished index (saved, or failed with
its error), appended only after the trial folder has been renamed into place; an index's last
line is its state. A run that is interrupted (a crash, Ctrl-C) and started again skips what is
saved there, tries the failed indices again, and yields the same dataset as an uninterrupted run.

That machinery, :func:`run_generation`, is shared: the navigation family's datasets
(:mod:`moca_sim.data.navigation`) plug their own episode generator, summary and index into it
(:class:`DatasetKind`).
"""

from __future__ import annotations

import json
import shutil
import socket
import time
import traceback
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from moca_sim.data.splits import SCENE_SEEDS, SPLITS, TEST_SPLITS, check_scene_seeds, check_split, episode_seeds
from moca_sim.errors import InvalidValueError, check_choice
from moca_sim.jobs import append_jsonl, keep_settings, make_folder, open_log, read_jsonl, run_jobs, worker_count
from moca_sim.tasks.episode import Difficulty

#: How many tasks one index may draw before it is recorded as failed.
MAX_DRAWS = 6


@dataclass(frozen=True)
class GenerationOptions:
    """What every trial of a dataset is drawn and rendered with (fixed for the dataset's lifetime):
    the frames, the scene seeds each split draws its floor plans from (:data:`splits.SCENE_SEEDS`,
    :func:`splits.parse_scene_seeds`), the scenes' difficulty, and how the recorded demonstration's
    interactions are executed: ``"abstract"`` (ALFRED's rule) or ``"arm"`` (the expert plans in
    abstract mode, its actions and masks are executed by the robot arm while the frames are
    recorded, and the trial is kept only if the arm reaches the goal)."""

    width: int = 300
    height: int = 300
    depth: bool = False
    instance_masks: bool = False
    scene_seeds: dict[str, tuple[int, int]] = field(default_factory=lambda: dict(SCENE_SEEDS), hash=False)
    difficulty: Difficulty = Difficulty()
    interaction_mode: str = "abstract"

    def __post_init__(self) -> None:
        from moca_sim.sim.simulator import INTERACTION_MODES

        check_choice("interaction mode", self.interaction_mode, INTERACTION_MODES)


def trial_id(split: str, index: int) -> str:
    return f"trial_{split}_{index:06d}"


def generate_trial(out: Path, split: str, index: int, options: GenerationOptions) -> dict:
    """Generate, verify and write trial ``index`` of ``split`` under ``out``; its progress record."""
    from moca_sim.data.trajectory import ReplayError, record_trial, task_folder, write_trial
    from moca_sim.expert.planner import PlanningError, solve
    from moca_sim.language.annotate import annotate
    from moca_sim.sim.simulator import SimConfig
    from moca_sim.tasks.episode import sample_episode

    t0 = time.perf_counter()
    task_type, room_type, scene_seed, trial_seed, style = episode_seeds(split, index, options.scene_seeds)
    config = SimConfig(width=options.width, height=options.height)  # the expert plans in abstract mode
    recording = replace(config, interaction_mode=options.interaction_mode)
    discarded = []
    for draw in range(MAX_DRAWS):
        episode = sample_episode(room_type, scene_seed, trial_seed * MAX_DRAWS + draw, style, task_type,
                                 options.difficulty)
        try:
            sim = _simulator(config)
            sim.reset(episode.spec, seed=episode.start_seed)
            demo = solve(sim, episode.task)
            annotations = annotate(episode.task, episode.spec, demo, seed=trial_seed)
            meta = {"split": split, "index": index, "draw": draw}
            if options.interaction_mode != "abstract":  # an abstract trial's file is as it always was
                meta["interaction_mode"] = options.interaction_mode
            trial = record_trial(episode, demo, annotations, trial_id(split, index), meta,
                                 depth=options.depth, instances=options.instance_masks, sim=_simulator(recording))
        except (PlanningError, ReplayError) as e:
            discarded.append({"task": asdict(episode.task), "reason": str(e)})
            continue
        rel = Path(split) / task_folder(episode.task, episode.spec.scene_id) / trial_id(split, index)
        if split in TEST_SPLITS:  # agents see the scene and the language; the answers are kept apart
            rel = Path(split) / trial_id(split, index)
            write_trial(trial, out / "answers" / split / trial_id(split, index), frames=False)
        write_trial(trial, out / rel, agent_view=split in TEST_SPLITS)
        return {"split": split, "index": index, "status": "saved", "path": str(rel),
                "task_type": episode.task.task_type,
                "room_type": room_type, "steps": len(demo.steps), "frames": len(trial.rgb), "discarded": discarded,
                "seconds": round(time.perf_counter() - t0, 2)}
    return {"split": split, "index": index, "status": "failed", "error": f"no task solved in {MAX_DRAWS} draws",
            "discarded": discarded, "seconds": round(time.perf_counter() - t0, 2)}


#: This process's simulator for each config: made once, reset for every trial (its GL contexts are kept).
_SIMULATORS: dict = {}


def _simulator(config):
    """The process's simulator for ``config``."""
    from moca_sim.sim.simulator import Simulator

    if config not in _SIMULATORS:
        _SIMULATORS[config] = Simulator(config)
    return _SIMULATORS[config]


def _close_simulators() -> None:
    """Close this process's simulators (a run in the calling process must not keep GL contexts)."""
    for sim in _SIMULATORS.values():
        sim.close()
    _SIMULATORS.clear()


def _job(args: tuple) -> dict:
    """Run one index's generator (``generate(out, split, index, options)``) in this worker: its progress record."""
    generate, out, split, index, options = args
    try:
        return generate(Path(out), split, index, options)
    except Exception as e:  # an episode that errors is logged and skipped, the run goes on
        return {"split": split, "index": index, "status": "error", "error": f"{type(e).__name__}: {e}",
                "traceback": traceback.format_exc(), "discarded": []}


def _lost(args: tuple, reason: str) -> dict:
    """The record of an index whose worker died every time it was given it (it is tried again on the next run)."""
    _, out, split, index, options = args
    return {"split": split, "index": index, "status": "error", "error": f"WorkerLost: {reason}", "discarded": []}


def _check_output(out: str) -> None:
    """A worker's check that it sees the dataset folder (on a cluster, a folder every node shares)."""
    if not Path(out).is_dir():
        raise InvalidValueError(f"the dataset folder {out} is not there on the worker's machine "
                                f"({socket.gethostname()}): with Ray on several machines, --out must be a folder "
                                "that every node shares, at the same path (docs/cluster.md)")


def read_progress(out: Path) -> list[dict]:
    """Every record of a finished index, in the order written (a torn last line from a crash is ignored)."""
    return read_jsonl(Path(out) / "progress.jsonl")


def latest_progress(out: Path) -> dict[tuple[str, int], dict]:
    """Each finished index's last record, by (split, index): its state, after any retries."""
    return {(r["split"], r["index"]): r for r in read_progress(out)}


def generate_dataset(out: str | Path, counts: dict[str, int], workers: int | None = 1,
                     options: GenerationOptions | None = None, progress: bool = True, backend: str = "local",
                     address: str | None = None) -> dict:
    """Generate ``counts[split]`` trials of each split into ``out``; the summary. A folder that holds
    some already is resumed: its saved trials are kept, its failed ones tried again.

    ``backend="ray"`` runs the trials on the Ray cluster at ``address`` (:func:`moca_sim.jobs.run_jobs`;
    ``workers`` None: one per CPU of it), which writes the same files as the local workers."""
    options = options or GenerationOptions()
    check_scene_seeds(options.scene_seeds)
    kind = DatasetKind("alfred", generate_trial, asdict(options), asdict(GenerationOptions()), summarize,
                       _write_splits, "trials")
    return run_generation(out, counts, workers, options, kind, progress, backend, address)


@dataclass(frozen=True)
class DatasetKind:
    """What one task family's datasets plug into :func:`run_generation`, the machinery they share.

    ``generate(out, split, index, options)`` makes index ``index`` of ``split`` under ``out`` and
    returns its progress record (``status`` ``saved`` or ``failed``; a saved one has ``task_type``,
    ``steps`` and ``frames``); ``settings`` and ``defaults`` go to ``generation.json``
    (:func:`moca_sim.jobs.keep_settings`); ``summarize(out, counts)`` and ``write_index(out, counts)``
    run at the end of every run; ``unit`` names an index in the progress bar."""

    family: str
    generate: Callable[[Path, str, int, object], dict]
    settings: dict
    defaults: dict
    summarize: Callable[[Path, dict], dict]
    write_index: Callable[[Path, dict], None]
    unit: str = "trials"


def dataset_family(out: str | Path) -> str | None:
    """The task family a dataset folder was generated for (its ``generation.json``'s ``task_family``;
    ``alfred`` where it has none, as every folder made before other families), None without one."""
    path = Path(out) / "generation.json"
    if not path.is_file():
        return None
    try:
        recorded = json.loads(path.read_text(errors="replace"))
    except json.JSONDecodeError:
        return None  # keep_settings names the problem
    return str(recorded.get("task_family", "alfred")) if isinstance(recorded, dict) else None


def run_generation(out: str | Path, counts: dict[str, int], workers: int | None, options, kind: DatasetKind,
                   progress: bool = True, backend: str = "local", address: str | None = None) -> dict:
    """Generate (or resume) a dataset of ``kind`` into ``out``: every index of ``counts`` not saved yet,
    in ``workers`` workers of ``backend``, each recorded in ``progress.jsonl`` as it finishes; then the
    summary (``summary.json``, with this run's figures) and the split index. The shared machinery of
    every task family's datasets (:func:`generate_dataset`;
    :func:`moca_sim.data.navigation.generate_navigation_dataset`)."""
    from tqdm import tqdm

    for split, n in counts.items():
        check_split(split)
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise InvalidValueError(f"the number of {split} {kind.unit} must be a non-negative integer, got {n!r}")
    workers = worker_count(workers, backend, address)
    out = make_folder(out)
    recorded = dataset_family(out)
    if recorded is not None and recorded != kind.family:
        raise InvalidValueError(f"{out} is a dataset of the {recorded} task family (its generation.json): "
                                f"give --task-family {recorded} to resume it, or a new --out folder")
    keep_settings(out / "generation.json", kind.settings, "generated with", kind.defaults)
    for partial in sorted(out.glob("**/*.partial")):  # folders (and files) half-written when a run was killed
        shutil.rmtree(partial) if partial.is_dir() else partial.unlink()
    before = latest_progress(out)
    todo = [(s, i) for s in SPLITS for i in range(counts.get(s, 0)) if before.get((s, i), {}).get("status") != "saved"]
    jobs = [(kind.generate, str(out.resolve()), s, i, options) for s, i in todo]
    retried = sum((s, i) in before for s, i in todo)
    t0 = time.perf_counter()
    frames = 0
    with open_log(out / "progress.jsonl") as log, \
            tqdm(total=len(jobs), disable=not progress, desc=kind.unit, unit=kind.unit.rstrip("s")) as bar:
        try:
            for record in run_jobs(_job, jobs, workers, _check_output, (str(out.resolve()),), backend, address,
                                   _lost):
                append_jsonl(log, record)
                frames += record.get("frames", 0)
                bar.update(1)
                if record["status"] != "saved":
                    bar.write(f"{record['split']} {record['index']}: {record['status']}: {record.get('error')}")
        finally:
            _close_simulators()
    seconds = time.perf_counter() - t0
    summary = kind.summarize(out, counts)
    summary["this_run"] = {kind.unit: len(jobs), "retried": retried, "seconds": round(seconds, 1), "workers": workers,
                           "backend": backend,
                           "frames_per_second": round(frames / seconds, 2) if seconds > 0 and frames else 0.0}
    (out / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True))
    kind.write_index(out, counts)
    return summary


def summarize(out: str | Path, counts: dict[str, int] | None = None) -> dict:
    """Counts per split and task type, mean demonstration length and the expert's discard rate."""
    records = [r for r in latest_progress(out).values() if counts is None or r["index"] < counts.get(r["split"], 0)]
    records.sort(key=lambda r: (SPLITS.index(r["split"]), r["index"]))  # not the order they finished in
    saved = [r for r in records if r["status"] == "saved"]
    per_split: dict = defaultdict(Counter)
    for r in saved:
        per_split[r["split"]][r["task_type"]] += 1
    discards = sum(len(r["discarded"]) for r in records)
    tried = len(saved) + discards
    return {
        "saved": len(saved),
        "failed": [f"{r['split']} {r['index']}: {r.get('error')}" for r in records if r["status"] != "saved"],
        "per_split": {s: dict(sorted(c.items())) for s, c in sorted(per_split.items())},
        "mean_low_actions": round(sum(r["steps"] for r in saved) / len(saved), 1) if saved else 0.0,
        "expert_tasks_tried": tried,
        "expert_discarded": discards,
        "expert_discard_rate": round(discards / tried, 4) if tried else 0.0,
        "discard_reasons": [d["reason"] for r in records for d in r["discarded"]],
    }


def _write_splits(out: Path, counts: dict[str, int]) -> None:
    """ALFRED's splits file: each split's trials, one entry per annotation (``repeat_idx``)."""
    by_split: dict = defaultdict(list)
    for r in sorted(latest_progress(out).values(), key=lambda r: (r["split"], r["index"])):
        if r["status"] == "saved" and r["index"] < counts.get(r["split"], 0):
            by_split[r["split"]] += [{"task": r["path"].split("/", 1)[1], "repeat_idx": k} for k in range(3)]
    (out / "splits.json").write_text(json.dumps(dict(sorted(by_split.items())), indent=1))


def format_summary(summary: dict) -> str:
    """A readable table of a summary."""
    lines = [f"{'split':<14}{'trials':>7}  task types"]
    for split, types in summary["per_split"].items():
        lines.append(f"{split:<14}{sum(types.values()):>7}  " + ", ".join(f"{t} {n}" for t, n in types.items()))
    lines.append(f"saved {summary['saved']}, mean {summary['mean_low_actions']} low-level actions; expert discarded "
                 f"{summary['expert_discarded']} of {summary['expert_tasks_tried']} tasks "
                 f"({100 * summary['expert_discard_rate']:.1f} %)")
    run = summary.get("this_run")
    if run:
        retried = f" ({run['retried']} of them tried again after failing before)" if run.get("retried") else ""
        backend = " on Ray" if run.get("backend") == "ray" else ""
        lines.append(f"this run: {run['trials']} trials{retried} in {run['seconds']} s with {run['workers']} "
                     f"worker(s){backend}, {run['frames_per_second']} frames/s")
    lines += [f"failed: {f}" for f in summary["failed"]]
    return "\n".join(lines)
