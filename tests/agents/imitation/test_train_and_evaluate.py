"""End to end on a tiny dataset: train MOCA and Seq2Seq for a few steps (resuming exactly), run
them through the evaluation harness, and refuse wrong checkpoints and incomplete datasets."""

import csv
import json
import math
import shutil
from dataclasses import replace

import pytest
import torch

from agents.imitation.agent import PolicyAgent
from agents.imitation.train import CPU, load_policy, train_policy, with_ablation
from moca_sim.cli import main
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.eval.runner import EvalSettings, evaluate
from moca_sim.sim.actions import INTERACTION
from moca_sim.viz.episode_video import episode_video

#: Two optimiser steps of batch 2 of the cpu network.
TINY = replace(CPU, batch_size=2, max_steps=2)


def _losses(out):
    with (out / "log.csv").open() as f:
        return [row["loss"] for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def moca_run(tiny_data, tiny_maskgen, tmp_path_factory):
    out = tmp_path_factory.mktemp("moca_run")
    metrics = train_policy("moca", tiny_data, tiny_maskgen, out, TINY, progress=False)
    return out, metrics


def test_moca_trains_logs_validates_and_checkpoints(moca_run):
    out, metrics = moca_run
    assert metrics["step"] == 2 and math.isfinite(metrics["loss"]) and 0 <= metrics["valid_action_accuracy"] <= 1
    assert metrics["train_items"] == 6  # 2 trials × 3 annotations
    with (out / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [1, 2] and all(float(r["class_"]) > 0 for r in rows)
    policy = load_policy(out / "checkpoint.pt")
    assert policy.kind == "moca" and policy.config == TINY and len(policy.vocab) == metrics["vocab"]
    assert not policy.model.training


def test_resumed_training_equals_uninterrupted(tiny_data, tiny_maskgen, moca_run, tmp_path):
    straight, _ = moca_run
    train_policy("moca", tiny_data, tiny_maskgen, tmp_path, replace(TINY, max_steps=1), progress=False)
    train_policy("moca", tiny_data, tiny_maskgen, tmp_path, TINY, progress=False)
    assert _losses(tmp_path) == _losses(straight)
    with pytest.raises(InvalidValueError, match="hidden=128"):  # other settings into the same run are refused
        train_policy("moca", tiny_data, tiny_maskgen, tmp_path, replace(TINY, hidden=64), progress=False)


def test_a_run_resumes_with_its_mask_generator_wherever_it_lies(tiny_data, tiny_maskgen, moca_run, tmp_path):
    out, metrics = moca_run
    run, moved = tmp_path / "run", tmp_path / "elsewhere" / "maskgen.pt"
    shutil.copytree(out, run)
    moved.parent.mkdir()
    shutil.copy(tiny_maskgen, moved)
    again = train_policy("moca", tiny_data, moved, run, TINY, progress=False)  # finished: it only validates again
    assert again["step"] == metrics["step"] and again["valid_loss"] == pytest.approx(metrics["valid_loss"])
    other = torch.load(moved, weights_only=False)
    other["step"] += 1
    torch.save(other, tmp_path / "other.pt")
    with pytest.raises(InvalidValueError, match="another mask generator"):
        train_policy("moca", tiny_data, tmp_path / "other.pt", run, TINY, progress=False)
    reference = torch.load(run / "checkpoint.pt", weights_only=False) | {"optimizer": None}  # as exported
    torch.save(reference, run / "checkpoint.pt")
    assert train_policy("moca", tiny_data, moved, run, replace(TINY, max_steps=3), progress=False)["step"] == 3


@pytest.mark.parametrize("kind, ablation", [("seq2seq", None), ("moca", "no-object-centric"), ("moca", "no-decoupling"),
                                            ("moca", "no-dynamic-filters")])
def test_baseline_and_ablations_train(tiny_data, tiny_maskgen, tmp_path, kind, ablation):
    metrics = train_policy(kind, tiny_data, tiny_maskgen, tmp_path, replace(with_ablation(TINY, ablation), max_steps=1),
                           progress=False)
    assert metrics["step"] == 1 and math.isfinite(metrics["loss"])
    with (tmp_path / "log.csv").open() as f:
        row = next(csv.DictReader(f))
    assert float(row["mask" if kind == "seq2seq" or ablation == "no-object-centric" else "class_"]) > 0


@pytest.mark.parametrize("agent", ["moca", "moca-random-instance", "moca-no-obstruction"])
def test_trained_moca_runs_through_the_harness(tiny_data, moca_run, tmp_path, agent):
    out, _ = moca_run
    settings = EvalSettings(agent, str(tiny_data), "valid_seen", checkpoint=str(out / "checkpoint.pt"), max_steps=20)
    summary = evaluate(settings, tmp_path, progress=False)
    assert summary["episodes"] == 1 and summary["missing"] == 0 and summary["checkpoint"] == str(out / "checkpoint.pt")
    record = json.loads((tmp_path / "episodes.jsonl").read_text().splitlines()[0])
    assert 1 <= record["steps"] <= 20
    notes = [a["note"] for a in record["actions"] if "note" in a]
    assert all(n.startswith("class ") for n in notes)  # every interaction names the class it predicted
    assert len(notes) == sum(a["action"] in INTERACTION for a in record["actions"])
    if agent == "moca":  # the episode re-simulates into a video, notes drawn
        assert episode_video(record, tiny_data, tmp_path / "episode.mp4").stat().st_size > 0


def test_a_trained_agent_is_deterministic(tiny_data, moca_run, tmp_path):
    out, _ = moca_run
    runs = []
    for k in range(2):
        settings = EvalSettings(
            "moca", str(tiny_data), "valid_seen", checkpoint=str(out / "checkpoint.pt"), max_steps=15
        )
        evaluate(settings, tmp_path / str(k), progress=False)
        runs.append(json.loads((tmp_path / str(k) / "episodes.jsonl").read_text())["actions"])
    assert runs[0] == runs[1]


def test_seq2seq_cli_train_then_eval(tiny_data, tiny_maskgen, tmp_path, capsys):
    run = tmp_path / "seq2seq"
    assert main(["train", "seq2seq", "--data", str(tiny_data), "--maskgen", str(tiny_maskgen), "--out", str(run),
                 "--max-steps", "1", "--quiet"]) == 0
    assert json.loads((run / "metrics.json").read_text())["kind"] == "seq2seq"
    settings = EvalSettings(
        "seq2seq", str(tiny_data), "valid_seen", checkpoint=str(run / "checkpoint.pt"), max_steps=10
    )
    assert evaluate(settings, tmp_path / "eval", progress=False)["episodes"] == 1


def test_wrong_checkpoints_and_inputs_are_refused_by_name(tiny_data, tiny_maskgen, moca_run, tmp_path):
    out, _ = moca_run
    with pytest.raises(InvalidValueError, match="kind 'maskgen'; expected kind 'moca'"):
        PolicyAgent(tiny_maskgen, kinds=("moca",))
    with pytest.raises(InvalidValueError, match="kind 'moca'; expected kind 'seq2seq'"):
        evaluate(
            EvalSettings("seq2seq", str(tiny_data), "valid_seen", checkpoint=str(out / "checkpoint.pt")),
            tmp_path / "e",
            progress=False,
        )
    with pytest.raises(InvalidValueError, match="kind 'moca'; expected kind 'maskgen'"):
        train_policy("moca", tiny_data, out / "checkpoint.pt", tmp_path / "m", TINY, progress=False)
    with pytest.raises(InvalidValueError, match="needs a trained checkpoint"):
        evaluate(EvalSettings("moca", str(tiny_data), "valid_seen"), tmp_path / "n", progress=False)
    with pytest.raises(InvalidValueError, match="takes no checkpoint"):
        evaluate(
            EvalSettings("random", str(tiny_data), "valid_seen", checkpoint=str(out / "checkpoint.pt")),
            tmp_path / "r",
            progress=False,
        )
    torch.save({"not": "a checkpoint"}, tmp_path / "junk.pt")
    with pytest.raises(InvalidValueError, match="kind None"):
        load_policy(tmp_path / "junk.pt")
    with pytest.raises(UnknownNameError, match="no-such-part"):
        with_ablation(TINY, "no-such-part")
    with pytest.raises(InvalidValueError, match="ablation switches are MOCA's"):
        train_policy(
            "seq2seq", tiny_data, tiny_maskgen, tmp_path / "s", with_ablation(TINY, "no-decoupling"), progress=False
        )


def test_a_dataset_without_instance_masks_cannot_train_a_mask_generator(tmp_path):
    from agents.maskgen.train import train_maskgen
    from moca_sim.data.generate import GenerationOptions, generate_dataset

    generate_dataset(tmp_path / "data", {"train": 1}, options=GenerationOptions(width=64, height=64), progress=False)
    with pytest.raises(InvalidValueError, match="no instance masks"):
        train_maskgen(tmp_path / "data", tmp_path / "mg", progress=False)


def test_cli_names_what_a_policy_needs(tiny_data, tmp_path, capsys):
    assert main(["train", "moca", "--data", str(tiny_data), "--out", str(tmp_path), "--quiet"]) == 2
    assert "--maskgen" in capsys.readouterr().err
    assert main(["train", "seq2seq", "--data", str(tiny_data), "--maskgen", "x.pt", "--ablation", "no-decoupling",
                 "--out", str(tmp_path)]) == 2
    assert "--ablation is MOCA's" in capsys.readouterr().err
    assert main(["features", "--data", str(tiny_data), "--maskgen", str(tmp_path / "missing.pt"), "--quiet"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_trained_moca_follows_the_expert_in_subgoal_evaluation(tiny_data, moca_run, tmp_path, monkeypatch):
    out, _ = moca_run
    seen = []
    original = PolicyAgent.observe_expert
    monkeypatch.setattr(
        PolicyAgent,
        "observe_expert",
        lambda self, obs, action: seen.append(action.action) or original(self, obs, action),
    )
    settings = EvalSettings(
        "moca", str(tiny_data), "valid_seen", checkpoint=str(out / "checkpoint.pt"), subgoals=True, max_steps=5
    )
    summary = evaluate(settings, tmp_path, progress=False)
    assert summary["missing"] == 0 and summary["episodes"] >= 2
    assert seen  # the expert's steps before each later subgoal went through the policy
