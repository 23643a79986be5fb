"""The PyTorch datasets, on a tiny hand-written dataset and on the real ALFRED example."""

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from moca_sim.catalog.table import HOUSE_CLASSES
from moca_sim.data.datasets import (
    ACTION_VOCAB,
    CLASS_VOCAB,
    FrameDataset,
    TrajectoryDataset,
    build_language_vocab,
    collate,
    trial_dirs,
)
from moca_sim.sim.rle import encode_mask
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.language.vocab import Vocab
from moca_sim.sim.slicing import class_of

EXAMPLE = Path(__file__).resolve().parent / "alfred_traj_data_example.json"
H, W = 16, 16
APPLE, COUNTER = "Apple|+01.00|+00.90|+02.00", "CounterTop|+00.50|+00.95|+01.00"
SLICE = APPLE + "|AppleSliced_1"


def _mask(k: int) -> np.ndarray:
    """A distinct mask per interaction step ``k``."""
    mask = np.zeros((H, W), bool)
    mask[k:k + 4, 2 * k:2 * k + 5] = True
    return mask


def _step(action: str, high_idx: int, object_id: str | None = None, k: int = 0) -> dict:
    api = {"action": action.split("_")[0]} | ({"objectId": object_id} if object_id else {})
    args = {"bbox": [0, 0, 1, 1], "mask": encode_mask(_mask(k)), "point": [0, 0]} if object_id else {}
    return {"api_action": api, "discrete_action": {"action": action, "args": args}, "high_idx": high_idx}


def _write_trial(root: Path, split: str, index: int, steps: list[dict] | None, object_ids: list[str],
                 instance_frames: tuple[int, ...] = ()) -> Path:
    """One trial folder in the documented layout; ``steps=None`` writes a test-split trial (no plan)."""
    trial = root / split / f"pick_and_place_simple-Apple-None-CounterTop-{index}" / f"trial_{split}_{index:06d}"
    (trial / "raw_images").mkdir(parents=True)
    n_high = 1 + max((s["high_idx"] for s in steps), default=0) if steps else 2
    anns = [{"assignment_id": f"a{a}", "task_desc": f"Put the apple on the counter {a}.",
             "high_descs": [f"Step {h} of annotation {a}." for h in range(n_high)], "votes": [1]} for a in range(3)]
    data = {"task_id": f"trial_T{index}", "turk_annotations": {"anns": anns},
            "scene": {"floor_plan": "FloorPlan1", "object_ids": object_ids}, "images": [],
            "moca_sim": {"frame_size": [H, W], "split": split}}
    n_frames = 1
    if steps is not None:
        n_frames = len(steps) + 1
        data |= {"task_type": "pick_and_place_simple", "pddl_params": {"object_target": "Apple"}, "plan": {
            "high_pddl": [{"high_idx": h, "discrete_action": {"action": "GotoLocation", "args": []},
                           "planner_action": {"action": "GotoLocation", "location": f"loc|{h}|0|0|30"}}
                          for h in range(n_high)],
            "low_actions": steps}}
        data["images"] = [{"high_idx": steps[min(t, len(steps) - 1)]["high_idx"], "low_idx": t,
                           "image_name": f"{t:09d}.jpg"} for t in range(n_frames)]
    for t in range(n_frames):
        cv2.imwrite(str(trial / "raw_images" / f"{t:09d}.jpg"), np.full((H, W, 3), (10 * t, 100, 200), np.uint8))
    for t in instance_frames:
        (trial / "instance_masks").mkdir(exist_ok=True)
        ids = np.zeros((H, W), np.uint16)
        ids[:8] = 1
        ids[8:, :4] = len(object_ids)
        cv2.imwrite(str(trial / "instance_masks" / f"{t:09d}.png"), ids)
    (trial / "traj_data.json").write_text(json.dumps(data))
    return trial


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    root = tmp_path / "ds"
    place = [_step("MoveAhead_25", 0), _step("RotateLeft_90", 0), _step("PickupObject", 1, APPLE, 0),
             _step("MoveAhead_25", 2), _step("PutObject", 3, COUNTER, 1)]
    slicing = [_step("LookDown_15", 0), _step("SliceObject", 1, APPLE, 2), _step("PickupObject", 2, SLICE, 3)]
    _write_trial(root, "train", 0, place, [APPLE, COUNTER], instance_frames=(0, 3))
    _write_trial(root, "train", 1, slicing, [APPLE, SLICE])
    _write_trial(root, "valid_seen", 2, place, [APPLE, COUNTER])
    _write_trial(root, "tests_seen", 3, None, [APPLE, COUNTER])
    return root


def test_vocabularies_are_alfreds():
    assert ACTION_VOCAB[:3] == ("<<pad>>", "<<seg>>", "<<stop>>") and len(ACTION_VOCAB) == 15
    # <<none>>, the classes of rooms sorted, then the house-only classes in the order they were added (a door)
    assert CLASS_VOCAB[0] == "<<none>>" and list(CLASS_VOCAB[1:-1]) == sorted(CLASS_VOCAB[1:-1])
    assert len(CLASS_VOCAB) == 118
    assert CLASS_VOCAB[-1:] == HOUSE_CLASSES == ("Door",)
    assert {"Boots", "TeddyBear", "ShowerDoor", "AppleSliced"} <= set(CLASS_VOCAB)   # ALFRED's 108 and the sliced forms
    assert class_of(APPLE) == "Apple" and class_of(SLICE) == "AppleSliced"


def test_items_have_the_documented_shapes_and_values(dataset: Path):
    vocab = build_language_vocab(dataset)
    ds = TrajectoryDataset(dataset, "train", vocab, annotation=0)
    assert len(ds) == 2
    item = ds[0]
    assert item["frames"].shape == (6, 3, H, W) and item["frames"].dtype == torch.uint8
    red, blue = int(item["frames"][3, 0, 0, 0]), int(item["frames"][3, 2, 0, 0])  # written as BGR (30, 100, 200)
    assert abs(red - 200) <= 3 and abs(blue - 30) <= 3
    assert [ACTION_VOCAB[a] for a in item["actions"]] == ["MoveAhead_25", "RotateLeft_90", "PickupObject",
                                                          "MoveAhead_25", "PutObject", "<<stop>>"]
    assert item["action_high"].tolist() == [0, 0, 1, 2, 3, 3]
    assert item["interact"].tolist() == [False, False, True, False, True, False]
    assert [CLASS_VOCAB[c] for c in item["classes"]] == ["<<none>>", "<<none>>", "Apple", "<<none>>", "CounterTop",
                                                         "<<none>>"]
    assert item["masks"].dtype == torch.bool and item["masks"].shape == (2, H, W)
    assert np.array_equal(item["masks"][0].numpy(), _mask(0)) and np.array_equal(item["masks"][1].numpy(), _mask(1))
    assert torch.allclose(item["subgoal_progress"], torch.tensor([0, 0, 1, 2, 3, 3]) / 25)
    assert torch.allclose(item["overall_progress"], torch.arange(1, 7) / 6)
    assert vocab.decode(item["goal"].tolist()) == ["put", "the", "apple", "on", "the", "counter", "0", ".", "<<goal>>"]
    assert len(item["instructions"]) == 4
    assert vocab.decode(item["instructions"][0].tolist())[-1] == "<<seg>>"
    assert vocab.decode(item["instructions"][-1].tolist())[-2:] == ["<<seg>>", "<<stop>>"]
    assert item["task_type"] == "pick_and_place_simple" and item["task_id"] == "trial_T0"
    assert Path(item["path"]).is_dir()
    sliced = ds[1]
    assert [CLASS_VOCAB[c] for c in sliced["classes"]] == ["<<none>>", "Apple", "AppleSliced", "<<none>>"]
    assert np.array_equal(sliced["masks"][1].numpy(), _mask(3))


def test_all_annotations_triple_the_items_and_collate_pads(dataset: Path):
    vocab = build_language_vocab(dataset)
    ds = TrajectoryDataset(dataset, "train", vocab)
    assert len(ds) == 6 and {ds[k]["task_id"] for k in range(3)} == {"trial_T0"}
    batch = collate([ds[0], ds[3]])
    assert batch["frames"].shape == (2, 6, 3, H, W) and batch["actions"].shape == (2, 6)
    assert batch["n_steps"].tolist() == [6, 4] and batch["actions"][1, 4:].tolist() == [0, 0]
    assert batch["interact"].dtype == torch.bool and batch["goal"].shape[0] == 2 and batch["goal_len"].shape == (2,)
    assert isinstance(batch["masks"], list) and batch["masks"][1].shape == (2, H, W)
    assert isinstance(batch["instructions"], list) and batch["task_id"] == ["trial_T0", "trial_T1"]


def test_metadata_only_items_skip_the_frames(dataset: Path):
    ds = TrajectoryDataset(dataset, "valid_seen", build_language_vocab(dataset), frames=False, masks=False)
    assert len(ds) == 3 and "frames" not in ds[0] and "masks" not in ds[0]


def test_a_missing_frame_is_named(dataset: Path):
    ds = TrajectoryDataset(dataset, "valid_seen", build_language_vocab(dataset), annotation=1)
    missing = next(dataset.glob("valid_seen/*/*/raw_images/000000002.jpg"))
    missing.unlink()
    with pytest.raises(InvalidValueError, match="000000002.jpg"):
        ds[0]


def test_frame_dataset_serves_instance_masks(dataset: Path):
    ds = FrameDataset(dataset, "train")
    assert len(ds) == 2
    item = ds[1]
    assert item["frame"].shape == (3, H, W) and item["frame"].dtype == torch.uint8
    assert item["instances"].dtype == torch.int32 and item["instances"].shape == (H, W)
    assert item["instances"][0, 0] == 0 and item["instances"][15, 0] == 1 and item["instances"][15, 15] == -1
    assert [CLASS_VOCAB[c] for c in item["classes"]] == ["Apple", "CounterTop"]
    assert item["path"].endswith("000000003.jpg")
    with pytest.raises(InvalidValueError, match="instance masks enabled"):
        FrameDataset(dataset, "valid_seen")


def test_bad_roots_and_splits_say_what_is_wrong(dataset: Path, tmp_path: Path):
    vocab = build_language_vocab(dataset)
    with pytest.raises(UnknownNameError, match="valid_unseen"):
        trial_dirs(dataset, "validation")
    with pytest.raises(InvalidValueError, match="splits present: train, valid_seen, tests_seen"):
        TrajectoryDataset(dataset, "valid_unseen", vocab)
    with pytest.raises(InvalidValueError, match="does not exist"):
        trial_dirs(tmp_path / "nowhere", "train")
    with pytest.raises(InvalidValueError, match="'tests_seen'.*no expert actions"):
        TrajectoryDataset(dataset, "tests_seen", vocab)
    with pytest.raises(InvalidValueError, match="no annotation 5"):
        TrajectoryDataset(dataset, "train", vocab, annotation=5)
    assert len(trial_dirs(dataset, "tests_seen")) == 1  # test splits are still listed, with their language
    assert len(build_language_vocab(dataset, "tests_seen")) > 5


def test_the_real_alfred_example_as_a_trial(tmp_path: Path):
    trial = tmp_path / "train" / "pick_and_place_simple-Book-None-Sofa-212" / "trial_T20190908_032208_826399"
    trial.mkdir(parents=True)
    shutil.copy(EXAMPLE, trial / "traj_data.json")
    raw = json.loads(EXAMPLE.read_text())
    vocab = build_language_vocab(tmp_path)
    ds = TrajectoryDataset(tmp_path, "train", vocab, frames=False)
    assert len(ds) == len(raw["turk_annotations"]["anns"])
    item = ds[0]
    steps = raw["plan"]["low_actions"]
    assert [ACTION_VOCAB[a] for a in item["actions"][:-1]] == [s["discrete_action"]["action"] for s in steps]
    assert ACTION_VOCAB[item["actions"][-1]] == "<<stop>>" and "frames" not in item
    assert item["action_high"].tolist() == [s["high_idx"] for s in steps] + [steps[-1]["high_idx"]]
    assert item["masks"].shape == (int(item["interact"].sum()), 300, 300) and item["masks"].flatten(1).any(1).all()
    interactions = [CLASS_VOCAB[c] for c, hit in zip(item["classes"], item["interact"], strict=True) if hit]
    assert interactions == ["Book", "Sofa"]  # PutObject targets its receptacle
    assert torch.allclose(item["subgoal_progress"], item["action_high"] / 25) and item["overall_progress"][-1] == 1.0
    assert len(item["instructions"]) == len(raw["turk_annotations"]["anns"][0]["high_descs"])
    assert "<<unk>>" not in vocab.decode(item["goal"].tolist())
    assert isinstance(vocab, Vocab)
