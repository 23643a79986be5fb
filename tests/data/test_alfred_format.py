"""ALFRED's run-length masks and the one trajectory reader, tested on the real ALFRED example and on bad files."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from moca_sim.data.alfred_format import TrajectoryFileError, parse_traj, read_traj
from moca_sim.sim.rle import decode_mask, encode_mask, mask_bbox
from moca_sim.data.trajectory import load_episode
from moca_sim.errors import InvalidValueError
from moca_sim.scene import generate_scene

EXAMPLE = Path(__file__).resolve().parent / "alfred_traj_data_example.json"
RAW = json.loads(EXAMPLE.read_text())
PICKUP = 10  # the example's first interaction step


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


@pytest.mark.parametrize("runs, match", [([[89990, 20]], "does not fit"), ([[0, -1]], "does not fit"),
                                         ([[0, 1, 2]], "two integers"), ([["0", 1]], "two integers"),
                                         ([[0.5, 1]], "two integers"), ("0 16", "must be a list")])
def test_bad_runs_are_named(runs, match):
    with pytest.raises(InvalidValueError, match=match):
        decode_mask(runs)


def test_the_real_alfred_example_reads_and_its_masks_decode():
    traj = read_traj(EXAMPLE)
    assert traj.task.task_type == "pick_and_place_simple" and traj.task.object_target == "Book"
    assert traj.subgoals[0] == "GotoLocation" and len(traj.annotations) >= 3
    assert traj.frame_size == (300, 300) and traj.recorded is None and traj.floor_plan == RAW["scene"]["floor_plan"]
    assert traj.interaction_mode == "abstract"  # ALFRED's own files: its abstract interactions
    assert traj.plan.high_pddl[0].location.rotation == 90 and traj.plan.high_pddl[3].receptacle_id.startswith("Sofa|")
    assert len(traj.images) == len(RAW["images"]) and traj.images[-1].low_idx == 28
    for step, low in zip(RAW["plan"]["low_actions"], traj.plan.low_actions, strict=True):
        if low.mask_runs is None:
            continue
        mask = low.mask(traj.frame_size)
        assert mask.shape == (300, 300) and mask.any()
        assert encode_mask(mask) == low.mask_runs  # the same runs back
        x0, y0, x1, y1 = step["discrete_action"]["args"]["bbox"]
        bx0, by0, bx1, by1 = mask_bbox(mask)
        assert abs(bx0 - x0) <= 1 and abs(by0 - y0) <= 1 and abs(bx1 - x1) <= 1 and abs(by1 - y1) <= 1
    assert {a.action for a in traj.plan.low_actions} <= {"MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown",
                                                          "PickupObject", "PutObject"}
    assert traj.plan.low_actions[28].target.startswith("Sofa|")  # a put acts on its receptacle


def test_a_test_split_trial_has_no_plan_and_says_so(tmp_path):
    view = {k: RAW[k] for k in ("images", "scene", "task_id", "turk_annotations")}
    view["moca_sim"] = {"frame_size": [96, 128]}
    path = tmp_path / "traj_data.json"
    path.write_text(json.dumps(view))
    traj = read_traj(path)
    assert traj.plan is None and traj.task is None and traj.frame_size == (96, 128) and traj.annotations
    with pytest.raises(TrajectoryFileError, match="plan.*test split"):
        traj.expert()


def _low(d: dict, k: int) -> dict:
    return d["plan"]["low_actions"][k]


def _moca_scene(raw: dict, **init) -> None:
    raw["scene"].update(spec={}, spec_hash="0" * 64, random_seed=0,
                        init_action={**raw["scene"]["init_action"], "cell": [1, 2], **init})


# (edit of the ALFRED example, the field the error names, what it says)
BAD_FILES = [
    (lambda d: d.pop("task_id"), "task_id", "is missing"),
    (lambda d: _low(d, 3).pop("api_action"), "plan.low_actions[3].api_action", "is missing"),
    (lambda d: _low(d, 3).update(high_idx="0"), "plan.low_actions[3].high_idx", "must be an integer, got '0'"),
    (lambda d: _low(d, 3).update(high_idx=True), "plan.low_actions[3].high_idx", "must be an integer"),
    (lambda d: _low(d, 3).update(high_idx=7), "plan.low_actions[3].high_idx", "not a subgoal"),
    (lambda d: _low(d, 12).update(high_idx=0), "plan.low_actions[12].high_idx", "not a subgoal at or after"),
    (lambda d: _low(d, 0)["discrete_action"].update(action="Fly"), "plan.low_actions[0].discrete_action.action",
     "unknown action 'Fly'"),
    (lambda d: _low(d, 0)["api_action"].update(action="MoveAhead"), "plan.low_actions[0].api_action.action",
     "not the discrete action"),
    (lambda d: _low(d, PICKUP)["discrete_action"]["args"].update(mask=[[89990, 20]]),
     f"plan.low_actions[{PICKUP}].discrete_action.args.mask", "does not fit a 300x300 frame"),
    (lambda d: _low(d, PICKUP)["discrete_action"]["args"].update(mask=[["a", 1]]),
     f"plan.low_actions[{PICKUP}].discrete_action.args.mask", "two integers"),
    (lambda d: _low(d, PICKUP)["discrete_action"].update(args={}),
     f"plan.low_actions[{PICKUP}].discrete_action.args.mask", "needs a mask"),
    (lambda d: _low(d, 0)["discrete_action"].update(args={"mask": [[0, 1]]}),
     "plan.low_actions[0].discrete_action.args.mask", "takes no mask"),
    (lambda d: _low(d, PICKUP)["api_action"].pop("objectId"), f"plan.low_actions[{PICKUP}].api_action.objectId",
     "is missing"),
    (lambda d: d["plan"].pop("high_pddl"), "plan.high_pddl", "is missing"),
    (lambda d: d["plan"]["high_pddl"][0]["planner_action"].update(location="loc|a|b"),
     "plan.high_pddl[0].planner_action.location", "'loc|i|j|r|h'"),
    (lambda d: d["plan"]["high_pddl"][0]["planner_action"].update(location="loc|1|2|5|30"),
     "plan.high_pddl[0].planner_action.location", "rotation"),
    (lambda d: d["plan"]["high_pddl"][1].update(high_idx=0), "plan.high_pddl[1].high_idx", "its position 1"),
    (lambda d: d["turk_annotations"]["anns"][1].update(high_descs="Walk."), "turk_annotations.anns[1].high_descs",
     "must be a list"),
    (lambda d: d.update(task_type="make_coffee"), "task_type", "unknown task type 'make_coffee'"),
    (lambda d: d["pddl_params"].update(colour="red"), "pddl_params.colour", "not one of ALFRED's pddl_params"),
    (lambda d: d["pddl_params"].update(object_sliced="no"), "pddl_params.object_sliced", "true or false"),
    (lambda d: d.pop("pddl_params"), "pddl_params", "is missing"),
    (lambda d: d["images"][0].update(image_name="../../etc/passwd"), "images[0].image_name", "a file name"),
    (lambda d: d["images"][0].update(low_idx=-1), "images[0].low_idx", "non-negative"),
    (lambda d: d.update(moca_sim={"frame_size": [0, 300]}), "moca_sim.frame_size", "[height, width]"),
    (lambda d: d.update(moca_sim={"frame_size": [300, 300.0]}), "moca_sim.frame_size", "[height, width]"),
    (lambda d: d.update(moca_sim={"interaction_mode": "telekinesis"}), "moca_sim.interaction_mode",
     "must be one of abstract, arm, got 'telekinesis'"),
    (lambda d: _moca_scene(d, rotation=45), "scene.init_action", "rotation 45"),
    (lambda d: _moca_scene(d, cell=[1]), "scene.init_action", "cell [1]"),
    (lambda d: _moca_scene(d) or d["scene"].pop("random_seed"), "scene.random_seed", "is missing"),
    (lambda d: d["scene"].pop("floor_plan"), "scene.floor_plan", "is missing"),
]


@pytest.mark.parametrize("edit, field, problem", BAD_FILES, ids=[f for _, f, _ in BAD_FILES])
def test_a_bad_file_is_one_line_naming_the_file_field_and_value(tmp_path, edit, field, problem):
    raw = copy.deepcopy(RAW)
    edit(raw)
    path = tmp_path / "traj_data.json"
    path.write_text(json.dumps(raw))
    with pytest.raises(TrajectoryFileError) as err:
        read_traj(path)
    message = str(err.value)
    assert err.value.field == field and message.startswith(f"{path}: {field}: ") and problem in message, message
    assert "\n" not in message


@pytest.mark.parametrize("text, problem", [(EXAMPLE.read_text()[:5000], "is not valid JSON"), ("", "is not valid JSON"),
                                           ("[" * 100_000, "is not valid JSON"), ("[1, 2]", "must be an object")])
def test_a_truncated_or_foreign_file_is_one_line(tmp_path, text, problem):
    path = tmp_path / "traj_data.json"
    path.write_text(text)
    with pytest.raises(TrajectoryFileError, match=problem) as err:
        read_traj(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_a_missing_file_or_a_folder_is_one_line(tmp_path):
    for path, problem in ((tmp_path / "none" / "traj_data.json", "No such file"), (tmp_path, "Is a directory")):
        with pytest.raises(TrajectoryFileError, match=f"^{path}: cannot be read: {problem}"):
            read_traj(path)


def _leaves(node, path=()):
    """Every (path, value) of a JSON document, one per list for lists longer than 3 (masks, images)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list):
        for k, v in enumerate(node[:3] if len(node) > 3 else node):
            yield from _leaves(v, (*path, k))
    yield path, node


def test_no_edit_of_a_file_crashes_the_reader():
    """Every field of the example replaced by a value of another kind: a Trajectory or a TrajectoryFileError."""
    raw = copy.deepcopy(RAW)
    _moca_scene(raw)
    raw["moca_sim"] = {"frame_size": [300, 300]}
    raw["images"] = raw["images"][:3]  # a smaller file, as good a test
    for step in raw["plan"]["low_actions"]:
        if step["discrete_action"]["args"]:
            step["discrete_action"]["args"]["mask"] = step["discrete_action"]["args"]["mask"][:3]
    refused, leaves = 0, list(_leaves(raw))
    for path, _ in leaves:
        for value in (None, "x", -1, 1.5, {}):
            edited = copy.deepcopy(raw)
            node = edited
            for key in path[:-1]:
                node = node[key]
            if path:
                node[path[-1]] = value
            try:
                parse_traj(edited if path else value)
            except TrajectoryFileError:
                refused += 1
    assert refused > len(leaves)  # most of the edits were bad ones


@pytest.fixture(scope="module")
def recorded() -> dict:
    """The ALFRED example as if moca_sim had recorded it in a living room of its own."""
    spec = generate_scene("LivingRoom", 2)
    raw = copy.deepcopy(RAW)
    _moca_scene(raw)
    raw["scene"].update(spec=json.loads(spec.to_json()), spec_hash=spec.hash(), random_seed=7)
    return raw


def test_a_recorded_trajectory_gives_its_episode(recorded):
    episode, start = load_episode(parse_traj(recorded))
    assert episode.task.object_target == "Book" and episode.task.parent_target == "Sofa"
    assert episode.spec.scene_id == "LivingRoom_2_seen" and episode.start_seed == 7
    assert (start.cell, start.rotation, start.horizon) == ((1, 2), 270, 30)


@pytest.mark.parametrize("edit, field, problem", [
    (lambda d: d["scene"]["spec"]["objects"][0]["pos"].__setitem__(0, float("nan")), "scene.spec",
     "SceneSpec field 'objects[0].pos[0]': must be a finite number"),
    (lambda d: d["scene"]["spec"]["objects"][0]["pos"].__setitem__(2, 0.0), "scene.spec_hash", "is not the hash"),
    (lambda d: d["pddl_params"].update(parent_target="Toilet"), "pddl_params", "Toilet"),
])
def test_a_recorded_scene_or_task_that_does_not_hold_is_named(recorded, edit, field, problem):
    raw = copy.deepcopy(recorded)
    edit(raw)
    with pytest.raises(TrajectoryFileError) as err:
        load_episode(parse_traj(raw, "trial/traj_data.json"))
    assert err.value.field == field and problem in str(err.value), str(err.value)
    assert str(err.value).startswith(f"trial/traj_data.json: {field}: ")
