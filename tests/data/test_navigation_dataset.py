"""Navigation datasets (moca-sim generate --task-family navigation) and their evaluation (moca-sim eval
--task-family navigation): R2R/CVDN-like records in houses, seen/unseen houses, test answers kept apart, the
same files from the same command and from a killed run resumed, readers and torch Datasets, the shortest-path
agent at 100 % and random below it, and bad input named."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from moca_sim.cli import main
from moca_sim.data.generate import read_progress
from moca_sim.data.navigation import (
    AGENT_VISIBLE,
    FORMAT,
    NavigationOptions,
    episode_dirs,
    generate_navigation_dataset,
    navigation_records,
    read_navigation_record,
    record_episode,
    record_scene,
)
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.eval.navigation import NavigationEvalSettings, evaluate_navigation_dataset
from moca_sim.language.templates import display_name
from moca_sim.language.vocab import UNK
from moca_sim.tasks.navigation import NavigationEpisode, path_actions, room_at, sample_navigation_episode

COUNTS = {"train": 2, "valid_unseen": 2, "tests_unseen": 1}
OPTIONS = NavigationOptions(rooms=4, frames=True, width=64, height=64)
FLAGS = ["--task-family", "navigation", "--rooms", "4", "--frames", "--size", "64", "--quiet"]
#: Files whose bytes hold a run's timings.
TIMED = ("progress.jsonl", "summary.json")


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "moca_sim.cli", *args]


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name not in TIMED}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("navigation")
    summary = generate_navigation_dataset(out, COUNTS, options=OPTIONS, progress=False)
    assert summary["saved"] == sum(COUNTS.values()) and not summary["failed"], summary
    return out


def test_records_are_r2r_and_cvdn_like_with_the_house_and_its_hash(dataset):
    for folder in episode_dirs(dataset, "train"):
        record = read_navigation_record(folder)
        assert record["format"] == FORMAT and record["scan"].startswith("House4_")
        spec = record_scene(dataset, record)
        assert record["scene"]["hash"] == spec.hash() and record["scene"]["rooms"] == [r.name for r in spec.rooms]
        assert len(record["instructions"]) == len(record["goal_descriptions"]) == 3
        assert record["path"][0] == record["start"]["cell"] and record["heading"] == record["start"]["rotation"]
        assert record["distance"] == (len(record["path"]) - 1) * record["grid_step"]
        assert record["reference_actions"] == path_actions([tuple(c) for c in record["path"]], record["heading"])
        assert record["path"][-1] in record["goal"]["cells"]
        assert record["goal"]["room"] in {r.room_type for r in spec.rooms}
        roles = [turn["role"] for turn in record["dialog_history"]]
        assert roles == ["navigator", "oracle"] * (len(roles) // 2) and len(roles) in (0, 4)
        assert all(0 <= turn["nav_idx"] < len(record["reference_actions"]) + 1 for turn in record["dialog_history"])
        assert len(record["frames"]) == len(record["reference_actions"]) + 1
        assert all((folder / name).is_file() for name in record["frames"])
        if record["task_type"] == "navigate_to_region":
            assert display_name(record["goal"]["room"]) in record["instructions"][0].lower()
    types = {r["task_type"] for r in navigation_records(dataset, "train")}
    assert types == {"navigate_to_object", "navigate_to_region"}


def test_splits_keep_unseen_houses_apart_and_tests_keep_their_answers_apart(dataset):
    seen = {r["scan"] for r in navigation_records(dataset, "train")}
    unseen = navigation_records(dataset, "valid_unseen")
    assert all(r["scene"]["style_split"] == "unseen" and r["scan"] not in seen for r in unseen)
    [folder] = episode_dirs(dataset, "tests_unseen")
    view = json.loads((folder / "episode.json").read_text())
    assert set(view) == set(AGENT_VISIBLE) and view["frames"] == [] and not (folder / "rgb").exists()
    assert "path" not in view and "goal" not in view and "instruction_mentions" not in view
    assert all("cell" not in turn for turn in view["dialog_history"])
    [answer] = navigation_records(dataset, "tests_unseen")  # the whole record, from answers/
    assert answer["id"] == view["id"] and answer["instructions"] == view["instructions"] and answer["path"]
    with pytest.raises(InvalidValueError, match="answers"):
        record_episode(read_navigation_record(folder))
    splits = json.loads((dataset / "splits.json").read_text())
    assert {k: len(v) for k, v in splits.items()} == COUNTS
    assert sorted(p.name for p in (dataset / "scenes").iterdir()) == ["House4_0_seen.json", "House4_1000_unseen.json"]


def test_readers_round_trip_to_the_sampled_episode(dataset):
    for record in navigation_records(dataset, "valid_unseen"):
        episode = record_episode(record)
        spec = record_scene(dataset, record)
        assert NavigationEpisode.from_json(episode.to_json()) == episode
        assert episode == sample_navigation_episode(spec, record["seed"], record["task_type"])
        assert episode.goal_room == room_at(spec, (episode.path[-1][0] * 0.25, episode.path[-1][1] * 0.25))


def test_the_torch_datasets_serve_instructions_actions_and_frames(dataset):
    from moca_sim.data.datasets import (
        ACTION_VOCAB,
        NavigationDataset,
        build_navigation_vocab,
        collate_navigation,
    )

    vocab = build_navigation_vocab(dataset)
    r2r = NavigationDataset(dataset, "train", vocab, "r2r", frames=True)
    assert len(r2r) == 2 * 3
    item = r2r[0]
    assert item["frames"].shape[1:] == (3, 64, 64) and item["frames"].shape[0] == len(item["actions"])
    assert item["cells"].shape == (len(item["actions"]), 2) and ACTION_VOCAB[int(item["actions"][-1])] == "<<stop>>"
    assert UNK not in vocab.decode(item["instruction"].tolist())  # the split's vocabulary has every word
    cvdn = NavigationDataset(dataset, "train", vocab, "cvdn")
    assert len(cvdn) == 2 and len(cvdn[0]["dialog"]) > 0 and "frames" not in cvdn[0]
    batch = collate_navigation([r2r[0], r2r[3]])
    assert batch["actions"].shape[0] == 2 and batch["n_steps"].tolist() == [len(r2r[0]["actions"]),
                                                                          len(r2r[3]["actions"])]
    with pytest.raises(InvalidValueError, match="test split"):
        NavigationDataset(dataset, "tests_unseen", vocab)
    with pytest.raises(UnknownNameError, match="cvdn"):
        NavigationDataset(dataset, "train", vocab, "rxr")


def test_the_same_command_gives_the_same_files(dataset, tmp_path):
    out = tmp_path / "again"
    counts = [f"--{s.replace('_', '-')}={n}" for s, n in COUNTS.items()]
    result = subprocess.run(cli("generate", "--out", str(out), *counts, *FLAGS), capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert files(out) == files(dataset)
    ours, theirs = (json.loads((d / "summary.json").read_text()) for d in (out, dataset))
    assert {**ours, "this_run": None} == {**theirs, "this_run": None}


def test_a_killed_run_resumes_to_the_same_files(dataset, tmp_path):
    run = subprocess.Popen(cli("generate", "--out", str(tmp_path), "--train", "2", *FLAGS),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    progress = tmp_path / "progress.jsonl"
    deadline = time.time() + 300
    while run.poll() is None and not (progress.exists() and progress.read_text().strip()) and time.time() < deadline:
        time.sleep(0.1)
    run.send_signal(signal.SIGKILL)  # after its first episode, during its second
    run.wait()
    assert len(read_progress(tmp_path)) == 1
    summary = generate_navigation_dataset(tmp_path, {"train": 2}, options=OPTIONS, progress=False)
    assert summary["this_run"]["episodes"] == 1 and summary["saved"] == 2
    assert not list(tmp_path.rglob("*.partial"))
    theirs = {k: v for k, v in files(dataset).items() if k.startswith(("train/", "scenes/House4_0"))}
    assert {k: v for k, v in files(tmp_path).items() if k.startswith(("train/", "scenes/"))} == theirs


def test_shortest_path_replays_the_dataset_at_100_percent_and_random_is_lower(dataset, tmp_path):
    best = evaluate_navigation_dataset(NavigationEvalSettings("shortest-path", str(dataset), "valid_unseen"),
                                       tmp_path / "best", progress=False)
    assert best["episodes"] == 2 and best["missing"] == 0
    assert best["success"] == best["spl"] == best["ndtw"] == best["sdtw"] == best["oracle_success"] == 1.0
    assert best["navigation_error"] == 0.0 and best["success_ci"][1] == 1.0 and best["success_ci"][0] > 0
    assert set(best["per_task_type"]) == {"navigate_to_object", "navigate_to_region"}
    random = evaluate_navigation_dataset(NavigationEvalSettings("random", str(dataset), "valid_unseen"),
                                         tmp_path / "random", progress=False)
    assert random["success"] < 1.0 and random["spl"] < 1.0 and random["ndtw"] < 1.0
    assert random["navigation_error"] > 0.0
    test = evaluate_navigation_dataset(NavigationEvalSettings("shortest-path", str(dataset), "tests_unseen"),
                                       tmp_path / "test", progress=False)  # scored from the answers
    assert test["success"] == 1.0
    assert "| all | 2 | 100.0" in (tmp_path / "best" / "results.md").read_text()


def test_an_interrupted_evaluation_resumes_without_redoing_episodes(dataset, tmp_path, capsys):
    argv = ["eval", "--task-family", "navigation", "--agent", "random", "--data", str(dataset), "--split",
            "valid_unseen", "--out", str(tmp_path), "--quiet"]
    assert main([*argv, "--max-episodes", "1"]) == 0
    first = (tmp_path / "episodes.jsonl").read_text()
    assert main(argv) == 0
    assert "1 episodes in" in capsys.readouterr().out  # only the one not done before
    lines = (tmp_path / "episodes.jsonl").read_text()
    assert lines.startswith(first) and len(lines.splitlines()) == 2
    whole = evaluate_navigation_dataset(NavigationEvalSettings("random", str(dataset), "valid_unseen"),
                                        tmp_path / "whole", progress=False)
    resumed = json.loads((tmp_path / "summary.json").read_text())
    assert {**resumed, "this_run": None} == {**whole, "this_run": None}
    assert main([*argv, "--seed", "1"]) == 2  # other settings into the same folder are refused
    assert "other settings" in capsys.readouterr().err


def one_error_line(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("moca-sim: error: "), lines
    return lines[0]


def test_bad_input_is_named(dataset, tmp_path, capsys):
    out = str(tmp_path / "d")
    line = one_error_line(capsys, ["generate", "--out", out, "--train", "1", "--task-family", "chess"])
    assert "'chess'" in line and "alfred, navigation" in line
    line = one_error_line(capsys, ["generate", "--out", out, "--train", "1", "--task-family", "navigation",
                                   "--rooms", "50"])
    assert "got 50" in line and "1 (single rooms" in line and "2 to 8" in line
    line = one_error_line(capsys, ["generate", "--out", out, "--train", "1", "--task-family", "navigation",
                                   "--instance-masks"])
    assert "--instance-masks is for --task-family alfred" in line
    line = one_error_line(capsys, ["generate", "--out", out, "--train", "1", "--rooms", "3"])
    assert "--rooms is for --task-family navigation" in line
    assert not Path(out).exists()
    line = one_error_line(capsys, ["eval", "--task-family", "navigation", "--agent", "teleporter", "--data",
                                   str(dataset), "--split", "valid_unseen", "--out", str(tmp_path / "e")])
    assert "'teleporter'" in line and "random, shortest-path" in line
    line = one_error_line(capsys, ["eval", "--agent", "random", "--data", str(dataset), "--split", "valid_unseen",
                                   "--out", str(tmp_path / "e")])
    assert "navigation task family: give --task-family navigation" in line
    alfred = tmp_path / "alfred"
    alfred.mkdir()
    (alfred / "generation.json").write_text(json.dumps({"width": 300}))  # an ALFRED dataset's settings
    with pytest.raises(InvalidValueError, match="alfred task family"):
        generate_navigation_dataset(alfred, {"train": 1}, options=OPTIONS, progress=False)
    with pytest.raises(InvalidValueError, match="other settings"):
        generate_navigation_dataset(dataset, COUNTS, options=NavigationOptions(rooms=5), progress=False)
    with pytest.raises(InvalidValueError, match="not a navigation episode record"):
        read_navigation_record(dataset / "summary.json")
    with pytest.raises(InvalidValueError, match="no split 'valid_seen'"):
        episode_dirs(dataset, "valid_seen")
