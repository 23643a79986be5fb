"""Frames for perception, rendered near objects of every class: layout, determinism, resume, errors, CLI."""

import shutil

import numpy as np
import pytest

from moca_sim.cli import main as cli
from moca_sim.data.datasets import CLASS_VOCAB, FrameDataset
from moca_sim.data.generate import GenerationOptions, generate_dataset
from moca_sim.data.perception import PerceptionFrames, generate_perception_frames
from moca_sim.errors import InvalidValueError


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("perception_data")
    generate_dataset(root, {"train": 3}, options=GenerationOptions(width=64, height=64, instance_masks=True),
                     progress=False)
    return root


def _arrays(root):
    frames = PerceptionFrames(root, "train")
    return [np.concatenate([frames[i][k].numpy().ravel() for i in range(len(frames))])
            for k in ("frame", "instances", "classes")]


def test_frames_show_the_scene_with_its_ground_truth(data):
    generate_perception_frames(data, "train", per_trial=6, progress=False)
    frames = PerceptionFrames(data, "train")
    assert len(frames) == 18
    item = frames[0]
    assert item["frame"].shape == (3, 64, 64) and str(item["frame"].dtype) == "torch.uint8"
    assert item["instances"].shape == (64, 64) and int(item["instances"].min()) >= -1
    assert int(item["instances"].max()) < len(item["classes"])  # every instance has its class
    seen = [frames[i] for i in range(len(frames))]
    assert all(int(s["instances"].max()) >= 0 for s in seen)  # something is always in view
    assert all(0 < int(c) < len(CLASS_VOCAB) for s in seen for c in s["classes"][: int(s["instances"].max()) + 1])
    # they look at objects: more classes per frame than the expert's frames show on average
    trial_frames = FrameDataset(data, "train")
    per_frame = np.mean([len(np.unique(s["instances"][s["instances"] >= 0])) for s in seen])
    per_trial_frame = np.mean([len(np.unique(t["instances"][t["instances"] >= 0]))
                               for t in (trial_frames[i] for i in range(0, len(trial_frames), 5))])
    assert per_frame > 0.8 * per_trial_frame


def test_the_same_trials_give_the_same_frames_and_a_lost_shard_is_made_again(data, tmp_path):
    generate_perception_frames(data, "train", per_trial=6, progress=False)
    copy = tmp_path / "copy"
    shutil.copytree(data, copy, ignore=shutil.ignore_patterns("perception"))
    generate_perception_frames(copy, "train", per_trial=6, progress=False)
    first = _arrays(data)
    assert all(np.array_equal(a, b) for a, b in zip(first, _arrays(copy), strict=True))
    (shard,) = (copy / "perception" / "train").glob("shard_*.npz")
    shard.unlink()
    generate_perception_frames(copy, "train", per_trial=6, progress=False)
    assert all(np.array_equal(a, b) for a, b in zip(first, _arrays(copy), strict=True))


def test_bad_requests_name_what_is_valid(data, tmp_path):
    with pytest.raises(InvalidValueError, match="per_trial must be at least 1, got 0"):
        generate_perception_frames(data, "train", per_trial=0, progress=False)
    with pytest.raises(InvalidValueError, match="tests_seen.*test split.*train, valid_seen, valid_unseen"):
        generate_perception_frames(data, "tests_seen", progress=False)
    with pytest.raises(InvalidValueError, match="no perception frames.*moca-sim perception-frames"):
        PerceptionFrames(tmp_path, "train")


def test_cli_makes_and_counts_them(data, capsys):
    assert cli(["perception-frames", "--data", str(data), "--per-trial", "6", "--quiet"]) == 0
    assert "train: 18 frames in" in capsys.readouterr().out
