"""The perception ceiling: the expert's actions with the mask generator's masks
(``expert-learned-masks``), and the object-centric mask choice it shares with MOCA."""

import json

import numpy as np
import pytest
import torch

from agents.expert_replay.learned_masks import expert_learned_masks
from agents.maskgen.model import Detection
from agents.moca.perception import class_mask
from moca_sim.cli import main
from moca_sim.data.datasets import CLASS_VOCAB, trial_dirs
from moca_sim.errors import InvalidValueError
from moca_sim.eval.episode import load_trial, run_episode
from moca_sim.sim.actions import INTERACTION
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.sim.slicing import class_of

H = W = 64


@pytest.fixture(scope="module")
def trial_and_sim(tiny_data):
    trial = load_trial(tiny_data, trial_dirs(tiny_data, "valid_seen")[0], "valid_seen")
    return trial, Simulator(SimConfig(width=W, height=H))


class _Generator:
    """A stand-in mask generator: each frame's detections are made by ``detect(frame)``, and its class
    probabilities are ``probs`` (zero by default: no peak region)."""

    def __init__(self, detect, probs=None):
        self.detect, self.probs = detect, probs

    def predict_with_probs(self, pixels):
        probs = np.zeros((len(CLASS_VOCAB), H, W), np.float32) if self.probs is None else self.probs
        return [(self.detect(pixels), probs)]


def test_it_plays_the_experts_actions_with_the_mask_generators_masks(trial_and_sim, tiny_maskgen):
    trial, sim = trial_and_sim
    agent = expert_learned_masks(checkpoint=tiny_maskgen)
    record = run_episode(sim, agent, trial)
    expert = [a.action for a in trial.answers.expert().low_actions]
    actions = [a["action"] for a in record["actions"]]
    assert actions == expert[: len(actions)]  # the expert's, until the end or ALFRED's failure limit
    interactions = [a for a in record["actions"] if a["action"] in INTERACTION]
    assert interactions and all(a["note"].startswith("class ") for a in interactions)


def test_a_generator_that_finds_the_target_finishes_the_task_and_one_that_finds_nothing_fails(trial_and_sim,
                                                                                            tiny_maskgen):
    """With detections that are the ground-truth instance of the expert's target, the episode succeeds
    as expert replay does; with no detections (and no probability peak) every interaction gets an
    empty mask and the task fails: the agent's masks are the generator's, not the expert's."""
    trial, sim = trial_and_sim
    agent = expert_learned_masks(checkpoint=tiny_maskgen)

    def ground_truth_of_target(pixels):
        target = agent.actions[agent.next - 1].target
        seg = sim.instance_segmentation()
        index = sim.built.object_ids.index(target)
        name = class_of(target)
        return [Detection(seg == index, CLASS_VOCAB.index(name), name, 1.0)]

    agent.maskgen = _Generator(ground_truth_of_target)
    assert run_episode(sim, agent, trial)["success"]
    agent.maskgen = _Generator(lambda pixels: [])
    record = run_episode(sim, agent, trial)
    assert not record["success"]
    interactions = [a for a in record["actions"] if a["action"] in INTERACTION]
    assert interactions and all(not a["success"] and a["note"].endswith(", not detected") for a in interactions)


def test_class_mask_associates_in_time_then_falls_back_to_the_peak_region():
    cls = CLASS_VOCAB.index("Apple")
    left, right = np.zeros((H, W), bool), np.zeros((H, W), bool)
    left[10:14, 5:9], right[10:14, 50:54] = True, True
    pixels = torch.zeros(1, 3, H, W, dtype=torch.uint8)
    detections = [Detection(left, cls, "Apple", 0.6), Detection(right, cls, "Apple", 0.9)]
    first = class_mask(_Generator(lambda p: detections), pixels, cls, None)
    assert np.array_equal(first.mask, right) and first.how == ""  # a new class: the most confident
    moved = [Detection(np.roll(left, 40, axis=1), cls, "Apple", 0.9), Detection(np.roll(right, 2, axis=1), cls,
                                                                            "Apple", 0.5)]
    second = class_mask(_Generator(lambda p: moved), pixels, cls, first.associated)
    assert np.array_equal(second.mask, moved[1].mask)  # the same class again: the nearest the last one
    probs = np.zeros((len(CLASS_VOCAB), H, W), np.float32)
    probs[cls, 30:33, 30:32] = 0.4
    peak = class_mask(_Generator(lambda p: [], probs), pixels, cls, second.associated)
    assert peak.mask.sum() == 6 and peak.how == ", not detected: its peak region"
    assert peak.associated == second.associated  # a step with no instance leaves the state as it was


def test_it_needs_a_mask_generator_checkpoint(tmp_path):
    with pytest.raises(InvalidValueError, match="expert-learned-masks needs a mask-generator checkpoint"):
        expert_learned_masks()
    assert main(["eval", "--agent", "expert-learned-masks", "--data", str(tmp_path), "--split", "valid_seen",
                 "--out", str(tmp_path / "eval"), "--quiet"]) != 0


def test_through_the_cli(tiny_data, tiny_maskgen, tmp_path):
    assert main(["eval", "--agent", "expert-learned-masks", "--data", str(tiny_data), "--split", "valid_seen",
                 "--checkpoint", str(tiny_maskgen), "--out", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["episodes"] == 1 and summary["missing"] == 0
