"""Frames rendered again from a dataset's trajectories, as ALFRED re-renders its images from ``traj_data.json``.

A trial's ``traj_data.json`` holds everything its frames come from: the SceneSpec (checked against its
hash), the start pose and every action with its mask. :func:`render_trial` replays it and writes
``raw_images/`` (and, on request, ``depth_images/`` and ``instance_masks/``) exactly as ``moca-sim
generate`` wrote them: the same simulator, the same frame at the same step, so the files are byte for
byte the generated ones. A dataset kept as its trajectories alone (about 6 KB a trial compressed,
against 400 KB with frames) is therefore the whole dataset: :func:`render_dataset` (``moca-sim
render``) brings its frames back in about a third of the time generating it took, since the expert's
planning and the scene generation are not done again.

Frames come at the size the trajectory was recorded at: its masks are that size's.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from moca_sim.data.splits import SPLITS, TEST_SPLITS
from moca_sim.errors import InvalidValueError
from moca_sim.jobs import run_jobs

#: The folder a trial's frames are written into before they move into place.
PARTIAL = "frames.partial"


def frame_folders(depth: bool, instances: bool) -> tuple[str, ...]:
    """The frame folders a trial has with these options."""
    return ("raw_images",) + (("depth_images",) if depth else ()) + (("instance_masks",) if instances else ())


def has_frames(folder: Path, depth: bool = False, instances: bool = False) -> bool:
    """Whether trial ``folder`` holds one frame per entry of its ``images`` in every folder asked for."""
    images = json.loads((folder / "traj_data.json").read_text())["images"]
    return all((folder / name).is_dir() and len(list((folder / name).iterdir())) == len(images)
               for name in frame_folders(depth, instances))


def render_trial(folder: str | Path, depth: bool = False, instances: bool = False) -> int:
    """Replay the trial in ``folder`` from its ``traj_data.json`` and write its frames; how many frames.

    Raises :class:`~moca_sim.data.trajectory.ReplayError` if a step fails or the goal is not reached."""
    from moca_sim.data.generate import _simulator
    from moca_sim.data.trajectory import ReplayError, Trial, _write_frames, load_episode, read_traj, replay_config
    from moca_sim.tasks.goals import goal_conditions

    folder = Path(folder)
    traj = read_traj(folder / "traj_data.json")
    episode, start = load_episode(traj)
    sim = _simulator(replay_config(traj))
    rgb, depths, segs = [], [], []

    def grab(event) -> None:
        rgb.append(event.rgb.copy())
        if depth:
            depths.append(sim.depth().copy())
        if instances:
            segs.append(sim.instance_segmentation().copy())

    event = sim.reset(episode.spec, pose=start)
    for k, step in enumerate(traj.expert().low_actions):
        grab(event)
        event = sim.step(step.action, mask=step.mask(traj.frame_size))
        if not event.last_action_success:
            raise ReplayError(f"{folder}: step {k} {step.action} failed: {event.error_message}")
    grab(event)
    if not goal_conditions(episode.task, sim.metadata()).goal_satisfied:
        raise ReplayError(f"{folder}: the replay does not reach the goal")
    raw = json.loads((folder / "traj_data.json").read_text())
    if len(raw["images"]) != len(rgb):
        raise ReplayError(f"{folder}: {len(rgb)} frames replayed, but traj_data.json lists {len(raw['images'])}")
    partial = folder / PARTIAL
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir()
    _write_frames(partial, Trial(raw, rgb, depths, segs))
    for name in frame_folders(depth, instances):  # each folder moves into place whole
        shutil.rmtree(folder / name, ignore_errors=True)
        (partial / name).rename(folder / name)
    shutil.rmtree(partial)
    return len(rgb)


def trial_folders(root: str | Path, splits: tuple[str, ...] = ()) -> list[Path]:
    """The saved trials of a generated dataset (its ``progress.jsonl``), of ``splits`` (default: every split
    but the test splits, whose trials have no frames), in the order they were generated."""
    from moca_sim.data.generate import latest_progress

    root = Path(root)
    if not (root / "progress.jsonl").is_file():
        raise InvalidValueError(f"{root} is not a generated dataset (it has no progress.jsonl)")
    for split in splits:
        if split not in SPLITS or split in TEST_SPLITS:
            raise InvalidValueError(f"unknown split {split!r} to render; choose from "
                                    f"{', '.join(s for s in SPLITS if s not in TEST_SPLITS)}")
    wanted = splits or tuple(s for s in SPLITS if s not in TEST_SPLITS)
    records = sorted(latest_progress(root).values(), key=lambda r: (SPLITS.index(r["split"]), r["index"]))
    return [root / r["path"] for r in records if r["status"] == "saved" and r["split"] in wanted]


def _render_job(args: tuple) -> dict:
    folder, depth, instances = args
    try:
        return {"trial": folder, "frames": render_trial(folder, depth, instances)}
    except Exception as e:  # a trial that fails is reported, the others go on
        return {"trial": folder, "error": f"{type(e).__name__}: {e}"}


def render_dataset(root: str | Path, splits: tuple[str, ...] = (), workers: int = 1, depth: bool = False,
                   instances: bool = False, progress: bool = True) -> dict:
    """Render the frames of every trial of ``root`` that lacks them (with ``depth`` and ``instances`` as asked);
    how many trials were rendered, were already complete, and failed (with their errors). Run again after an
    interruption, it renders only what is still missing."""
    from tqdm import tqdm

    from moca_sim.data.generate import _close_simulators

    folders = trial_folders(root, splits)
    todo = [(str(f), depth, instances) for f in folders if not has_frames(f, depth, instances)]
    failed = {}
    with tqdm(total=len(todo), disable=not progress, desc="render", unit="trial") as bar:
        try:
            for record in run_jobs(_render_job, todo, workers):
                if "error" in record:
                    failed[record["trial"]] = record["error"]
                    bar.write(f"{record['trial']}: {record['error']}")
                bar.update(1)
        finally:
            _close_simulators()
    return {"rendered": len(todo) - len(failed), "complete": len(folders) - len(todo), "failed": failed}
