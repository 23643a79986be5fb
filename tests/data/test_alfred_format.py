"""ALFRED's run-length masks and trajectory files, tested on the real ALFRED example."""

import json
from pathlib import Path

import numpy as np
import pytest

from moca_sim.data.alfred_format import parse_traj, read_traj
from moca_sim.data.rle import decode_mask, encode_mask, mask_bbox
from moca_sim.errors import InvalidValueError

EXAMPLE = Path(__file__).resolve().parent / "alfred_traj_data_example.json"


def test_rle_round_trip_on_random_masks():
    rng = np.random.default_rng(0)
    for _ in range(20):
        mask = rng.random((300, 300)) < rng.uniform(0.0, 0.3)
        assert np.array_equal(decode_mask(encode_mask(mask)), mask)
    assert encode_mask(np.zeros((4, 4), bool)) == []
    full = np.ones((4, 4), bool)
    assert encode_mask(full) == [[0, 16]] and np.array_equal(decode_mask([[0, 16]], (4, 4)), full)


def test_rle_is_row_major_runs():
    mask = np.zeros((3, 5), bool)
    mask[0, 3:5] = True
    mask[1, 0] = True
    mask[2, 1:3] = True
    assert encode_mask(mask) == [[3, 3], [11, 2]]


def test_the_real_alfred_example_reads_and_its_masks_decode():
    traj = read_traj(EXAMPLE)
    assert traj.task_type == "pick_and_place_simple" and traj.pddl_params["object_target"] == "Book"
    assert traj.subgoals[0] == "GotoLocation" and len(traj.annotations) >= 3
    raw = json.loads(EXAMPLE.read_text())
    for step, low in zip(raw["plan"]["low_actions"], traj.low_actions):
        if low.mask_runs is None:
            continue
        mask = low.mask()
        assert mask.shape == (300, 300) and mask.any()
        assert encode_mask(mask) == low.mask_runs  # the same runs back
        x0, y0, x1, y1 = step["discrete_action"]["args"]["bbox"]
        bx0, by0, bx1, by1 = mask_bbox(mask)
        assert abs(bx0 - x0) <= 1 and abs(by0 - y0) <= 1 and abs(bx1 - x1) <= 1 and abs(by1 - y1) <= 1
    assert {a.action for a in traj.low_actions} <= {"MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown",
                                                     "PickupObject", "PutObject"}


def test_bad_files_say_what_is_wrong():
    raw = json.loads(EXAMPLE.read_text())
    del raw["plan"]["high_pddl"]
    with pytest.raises(InvalidValueError, match="plan.high_pddl"):
        parse_traj(raw)
    with pytest.raises(InvalidValueError, match="does not fit"):
        decode_mask([[89990, 20]])
