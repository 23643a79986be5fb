"""Frames for training perception, rendered from the simulator near objects of every class.

An expert trial's frames show what its task needs, mostly while walking: the small objects a
policy must pick up fill a few of them, at a few pixels each. A mask generator learns them from
frames that show them, so :func:`generate_perception_frames` renders, for each trial of a split,
``per_trial`` frames of that trial's scene with their ground-truth instance segmentation:

1. the scene is put in the state the trial reaches after the first k of its expert actions
   (k drawn uniformly from 0 to the trial's length), so that open fridges, sliced bread and objects
   in hand are seen too;
2. for each frame, a class is drawn *uniformly among the classes in the scene* (not among its
   objects, so four cabinets do not outweigh one apple), then one instance of it, then a grid cell
   within :data:`NEAR` metres of that instance, facing it, at the camera horizon nearest to looking
   at its centre or one step above or below; a draw that leaves the instance out of sight is drawn
   again (up to :data:`TRIES` times, then the frame is taken as it is).

Every draw comes from ``numpy.random.default_rng([seed, trial index])``, so a trial always gives
the same frames. Frames are written in shards of :data:`SHARD_TRIALS` trials (by trial index),
``<data>/perception/<split>/shard_<k>.npz`` with ``rgb`` uint8 [N, H, W, 3], ``instances`` int16
[N, H, W] (−1 for nothing, else an index into that frame's row of ``classes``), ``classes`` int16
[N, K] (:data:`~moca_sim.data.datasets.CLASS_VOCAB` indices, padded with 0) and ``trials`` (the
trial folders it was made from). A shard is written to a temporary file and renamed, so an
interrupted run resumes at the first shard missing; a shard whose trials are no longer the split's
(the dataset grew) is made again. :class:`PerceptionFrames` reads them back, item by item, in the
form :class:`~moca_sim.data.datasets.FrameDataset` gives.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from moca_sim.data.alfred_format import read_traj
from moca_sim.data.datasets import class_index, trial_dirs
from moca_sim.data.splits import SPLITS, TEST_SPLITS
from moca_sim.errors import InvalidValueError
from moca_sim.jobs import run_jobs

#: Trials per shard file.
SHARD_TRIALS = 32
#: How far (metres, to the nearest point of its box) the camera stands from the instance it looks at.
NEAR = 2.0
#: Draws of a pose per frame before one that hides the instance is kept anyway.
TRIES = 4
#: Where a dataset keeps these frames.
FOLDER = "perception"


def _trial_index(trial: Path) -> int:
    """The index k of a ``trial_<split>_<k>`` folder."""
    return int(trial.name.rsplit("_", 1)[1])


def _facing(sim, cell: tuple[int, int], point: np.ndarray, rng: np.random.Generator):
    """A pose at ``cell`` facing ``point``, its horizon the one nearest to looking at it, or one step off."""
    from moca_sim.sim.agent import HORIZON_MAX, HORIZON_MIN, HORIZON_STEP, AgentPose

    x, y = cell[0] * sim.grid.step, cell[1] * sim.grid.step
    rotation = int(round(np.degrees(np.arctan2(point[0] - x, point[1] - y)) / 90) * 90) % 360
    pitch = np.degrees(np.arctan2(sim.config.eye_height - point[2], np.hypot(point[0] - x, point[1] - y)))
    horizon = round(pitch / HORIZON_STEP) * HORIZON_STEP + HORIZON_STEP * int(rng.integers(-1, 2))
    return AgentPose(cell, rotation, int(np.clip(horizon, HORIZON_MIN, HORIZON_MAX)))


def render_trial_frames(sim, trial: Path, per_trial: int, seed: int) -> tuple[list, list, list]:
    """The ``per_trial`` frames of one trial (see the module docstring): RGB frames, instance maps
    (indices into the scene's objects) and the scene's CLASS_VOCAB indices."""
    from moca_sim.data.trajectory import load_episode

    traj = read_traj(trial / "traj_data.json")
    episode, start = load_episode(traj)
    rng = np.random.default_rng([seed, _trial_index(trial)])
    sim.reset(episode.spec, pose=start)
    actions = traj.expert().low_actions
    height, width = sim.config.height, sim.config.width
    for low in actions[: int(rng.integers(0, len(actions) + 1))]:
        sim.step(low.action, mask=low.mask((height, width)))
    classes = np.array([class_index(oid) for oid in sim.built.object_ids])
    present = np.unique(classes[classes > 0])
    lo, hi = sim.instance_boxes()
    points = sim.grid.points
    rgbs, segs = [], []
    for _ in range(per_trial):
        for attempt in range(TRIES):
            k = int(rng.choice(np.flatnonzero(classes == rng.choice(present))))
            gap = np.maximum(0.0, np.maximum(lo[k, :2] - points, points - hi[k, :2]))
            near = np.flatnonzero(np.hypot(gap[:, 0], gap[:, 1]) <= NEAR)
            if len(near) == 0:
                continue
            cell = sim.grid.cells[int(rng.choice(near))]
            sim.teleport(_facing(sim, cell, (lo[k] + hi[k]) / 2, rng))
            seg = sim.instance_segmentation()
            if (seg == k).any() or attempt == TRIES - 1:
                break
        rgbs.append(sim.rgb().copy())
        segs.append(np.asarray(seg).copy())
    return rgbs, segs, classes


def _shard_path(out: Path, shard: int) -> Path:
    return out / f"shard_{shard:05d}.npz"


def _make_shard(job: tuple) -> int:
    """Render and write one shard; the number of frames written."""
    from moca_sim.data.generate import _simulator
    from moca_sim.sim.simulator import SimConfig

    out, shard, trials, per_trial, seed, size = job
    rgb, instances, classes = [], [], []
    sim = _simulator(SimConfig(width=size[1], height=size[0]))
    for trial in trials:
        rgbs, segs, scene_classes = render_trial_frames(sim, Path(trial), per_trial, seed)
        for frame, seg in zip(rgbs, segs, strict=True):
            ids = np.unique(seg[seg >= 0])  # this frame's instances, renumbered 0..K-1
            lookup = np.full(len(scene_classes) + 1, -1, dtype=np.int16)
            lookup[ids + 1] = np.arange(len(ids))
            rgb.append(frame)
            instances.append(lookup[seg + 1])
            classes.append(scene_classes[ids])
    width = max((len(c) for c in classes), default=0)
    padded = np.zeros((len(classes), width), dtype=np.int16)
    for row, c in zip(padded, classes, strict=True):
        row[: len(c)] = c
    tmp = out / f".shard_{shard:05d}.{os.getpid()}.npz"
    np.savez_compressed(tmp, rgb=np.stack(rgb), instances=np.stack(instances), classes=padded,
                        trials=np.array([str(Path(t).name) for t in trials]))
    tmp.replace(_shard_path(out, shard))
    return len(rgb)


def generate_perception_frames(data_root: str | Path, split: str, per_trial: int = 8, workers: int = 1,
                               seed: int = 0, progress: bool = True) -> Path:
    """Render ``per_trial`` frames for every trial of ``split`` (resuming; see the module docstring); the folder."""
    from tqdm import tqdm

    from moca_sim.data.generate import _close_simulators

    if per_trial < 1:
        raise InvalidValueError(f"per_trial must be at least 1, got {per_trial}")
    if split in TEST_SPLITS:
        raise InvalidValueError(f"split {split!r} is a test split, whose trials carry no expert actions to replay; "
                                f"choose one of {', '.join(s for s in SPLITS if s not in TEST_SPLITS)}")
    root = Path(data_root)
    trials = trial_dirs(root, split)
    out = root / FOLDER / split
    out.mkdir(parents=True, exist_ok=True)
    size = read_traj(trials[0] / "traj_data.json").frame_size if trials else (0, 0)
    by_shard: dict[int, list[str]] = {}
    for trial in trials:
        by_shard.setdefault(_trial_index(trial) // SHARD_TRIALS, []).append(str(trial))
    todo = [(out, k, t, per_trial, seed, size) for k, t in sorted(by_shard.items()) if not _shard_done(out, k, t)]
    with tqdm(total=len(by_shard), initial=len(by_shard) - len(todo), disable=not progress, desc=f"frames {split}",
              unit="shard") as bar:
        for _ in run_jobs(_make_shard, todo, workers):
            bar.update(1)
    if workers == 1:
        _close_simulators()
    return out


def _shard_done(out: Path, shard: int, trials: list[str]) -> bool:
    path = _shard_path(out, shard)
    if not path.exists():
        return False
    with np.load(path) as f:
        return list(f["trials"]) == [Path(t).name for t in trials]


class PerceptionFrames(Dataset):
    """The perception frames of a split (:func:`generate_perception_frames`), one item per frame, as
    :class:`~moca_sim.data.datasets.FrameDataset` gives them: ``frame`` uint8 [3, H, W], ``instances``
    int32 [H, W] (−1 for nothing), ``classes`` long [K] and ``path`` (the shard and the frame's row).

    Every shard is read into memory when the dataset is made (5 bytes a pixel: 1.3 GB for 16,000
    frames at 128×128), since training draws frames from all of them in random order.
    """

    def __init__(self, data_root: str | Path, split: str):
        folder = Path(data_root) / FOLDER / split
        self.shards = sorted(folder.glob("shard_*.npz"))
        if not self.shards:
            raise InvalidValueError(f"{folder} has no perception frames; make them with "
                                    f"`moca-sim perception-frames --data {data_root} --split {split}`")
        self.rows: list[tuple[int, int]] = []
        self.data: list[dict] = []
        for s, path in enumerate(self.shards):
            with np.load(path) as f:
                self.data.append({k: f[k] for k in ("rgb", "instances", "classes")})
            self.rows += [(s, row) for row in range(len(self.data[-1]["classes"]))]

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> dict:
        s, row = self.rows[i]
        shard = self.data[s]
        return {
            "frame": torch.from_numpy(shard["rgb"][row]).permute(2, 0, 1).contiguous(),
            "instances": torch.from_numpy(shard["instances"][row].astype(np.int32)),
            "classes": torch.from_numpy(shard["classes"][row].astype(np.int64)),
            "path": f"{self.shards[s]}:{row}",
        }
