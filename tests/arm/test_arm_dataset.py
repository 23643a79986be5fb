"""A dataset generated in arm mode: the expert's demonstration executed by the arm while it is recorded, written
with its interaction mode, and replayed and re-rendered in arm mode to the same goal and frames."""

import json

import cv2
import numpy as np
import pytest

from moca_sim.data.generate import GenerationOptions, generate_trial
from moca_sim.data.render import render_trial
from moca_sim.data.trajectory import replay_trial
from moca_sim.envs.gym_env import AlfredEnv
from moca_sim.errors import UnknownNameError

#: Train index 1 is the first whose draws include a task the arm finishes at 64×64 (index 0's six do not).
INDEX, SIZE = 1, 64


@pytest.fixture(scope="module")
def arm_trial(tmp_path_factory):
    out = tmp_path_factory.mktemp("arm_dataset")
    record = generate_trial(out, "train", INDEX, GenerationOptions(width=SIZE, height=SIZE, interaction_mode="arm"))
    assert record["status"] == "saved", record
    return out / record["path"], record


def test_an_arm_trial_records_its_mode_and_replays_to_its_goal_in_arm_mode(arm_trial):
    folder, record = arm_trial
    traj = json.loads((folder / "traj_data.json").read_text())
    assert traj["moca_sim"]["interaction_mode"] == "arm"
    assert any("replay step" in d["reason"] for d in record["discarded"])  # tasks the arm failed were not kept
    progress = replay_trial(folder)  # in arm mode, as recorded
    assert progress.goal_satisfied and progress.satisfied == progress.total


def test_an_arm_trial_renders_again_to_the_same_frames(arm_trial, tmp_path):
    folder, _ = arm_trial
    names = sorted(p.name for p in (folder / "raw_images").iterdir())
    before = [cv2.imread(str(folder / "raw_images" / n)) for n in names]
    assert render_trial(folder) == len(names)
    after = [cv2.imread(str(folder / "raw_images" / n)) for n in names]
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


def test_bad_interaction_modes_are_named_with_the_choices():
    with pytest.raises(UnknownNameError, match=r"interaction mode.*'telekinesis'.*abstract.*arm"):
        GenerationOptions(interaction_mode="telekinesis")
    with pytest.raises(UnknownNameError, match=r"interaction mode.*'grip'.*abstract.*arm"):
        AlfredEnv(interaction_mode="grip")


def test_the_harness_evaluates_an_arm_trial_in_arm_mode(arm_trial, tmp_path, monkeypatch):
    from moca_sim.eval.runner import EvalSettings, evaluate
    from moca_sim.sim import simulator

    made = []

    class Recorded(simulator.Simulator):
        def __init__(self, config, *args, **kwargs):
            made.append(config.interaction_mode)
            super().__init__(config, *args, **kwargs)

    monkeypatch.setattr(simulator, "Simulator", Recorded)
    folder, _ = arm_trial
    summary = evaluate(EvalSettings("expert", str(folder.parents[2]), "train"), tmp_path / "eval", progress=False)
    assert made == ["arm"]  # the episode ran in the mode its trial was recorded in
    assert summary["episodes"] == 1 and summary["success_rate"] == 1.0  # the expert's actions, run by the arm


def test_the_arm_video_films_the_motion_between_actions(arm_trial, tmp_path):
    from moca_sim.viz.arm_video import arm_trial_video

    folder, record = arm_trial
    path = arm_trial_video(folder, tmp_path / "arm.mp4", fps=5)
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame.astype(int))
    assert len(frames) > 2 * (record["steps"] + 1)  # frames while the arm moves, not one per action
    body = [f[f.shape[0] // 4:] for f in frames]  # below the captions
    moving = sum(np.abs(a - b).mean() > 1.0 for a, b in zip(body, body[1:]))
    assert moving > record["steps"]  # the picture changes from frame to frame, within interactions too
    half = frames[0].shape[1] // 2
    assert np.abs(body[0][:, :half] - body[0][:, half:2 * half]).mean() > 10  # two different views side by side


def test_an_abstract_trial_has_no_arm_video(tmp_path):
    from moca_sim.errors import InvalidValueError
    from moca_sim.viz.arm_video import arm_trial_video

    record = generate_trial(tmp_path, "train", 0, GenerationOptions(width=SIZE, height=SIZE))
    with pytest.raises(InvalidValueError, match="recorded in abstract mode"):
        arm_trial_video(tmp_path / record["path"])
