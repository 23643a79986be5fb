"""Oracle-perception agents: MOCA's and Seq2Seq's trained policies with ground-truth instance masks
(``moca-oracle-masks``, ``seq2seq-oracle-masks``), and the ground-truth view of the harness's
observations that only an agent asking for it gets."""

import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from agents.imitation.agent import moca, moca_oracle_masks, oracle_instance_for_mask, seq2seq_oracle_masks
from agents.imitation.train import CPU, train_policy
from moca_sim.catalog import get_class
from moca_sim.cli import main
from moca_sim.data.datasets import ACTION_VOCAB, CLASS_VOCAB, trial_dirs
from moca_sim.errors import InvalidValueError
from moca_sim.eval.agent import AgentAction, Observation
from moca_sim.eval.episode import _Stepper, ground_truth, load_trial, replay_expert, run_episode
from moca_sim.sim.actions import INTERACTION
from moca_sim.sim.interaction import applies
from moca_sim.sim.rle import decode_mask
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.sim.slicing import class_of

#: Two optimiser steps of batch 2 of the cpu network (as test_train_and_evaluate.py).
TINY = replace(CPU, batch_size=2, max_steps=2)
H = W = 64


@pytest.fixture(scope="module")
def moca_ckpt(tiny_data, tiny_maskgen, tmp_path_factory):
    out = tmp_path_factory.mktemp("oracle_moca_run")
    train_policy("moca", tiny_data, tiny_maskgen, out, TINY, progress=False)
    return out / "checkpoint.pt"


@pytest.fixture(scope="module")
def seq2seq_ckpt(tiny_data, tiny_maskgen, tmp_path_factory):
    out = tmp_path_factory.mktemp("oracle_seq2seq_run")
    train_policy("seq2seq", tiny_data, tiny_maskgen, out, replace(TINY, max_steps=1), progress=False)
    return out / "checkpoint.pt"


@pytest.fixture(scope="module")
def trial_and_sim(tiny_data):
    trial = load_trial(tiny_data, trial_dirs(tiny_data, "valid_seen")[0], "valid_seen")
    return trial, Simulator(SimConfig(width=trial.frame_size[1], height=trial.frame_size[0]))


@pytest.fixture
def scene(trial_and_sim):
    """The valid_seen trial and a simulator standing where its expert started."""
    trial, sim = trial_and_sim
    sim.reset(trial.episode.spec, pose=trial.start)
    return trial, sim


def _stub_policy(agent, monkeypatch, action="PickupObject", target=None, mask_logits=None):
    """Make the agent's policy always answer ``action`` with class ``target`` (MOCA) or the given
    mask logits (Seq2Seq); the rest of the agent (the oracle, association, notes) runs as it is."""
    action_logits = torch.full((1, len(ACTION_VOCAB)), -10.0)
    action_logits[0, ACTION_VOCAB.index(action)] = 10.0

    def step(state, features, prev):
        out = {"action_logits": action_logits}
        if target is not None:
            class_logits = torch.zeros(1, len(CLASS_VOCAB))
            class_logits[0, CLASS_VOCAB.index(target)] = 5.0
            out["class_logits"] = class_logits
        else:
            out["mask_logits"] = mask_logits
        return out, state

    monkeypatch.setattr(agent.model, "step", step)


def _hand_made(seg: np.ndarray, classes: tuple[str, ...]) -> Observation:
    return Observation(np.zeros((*seg.shape, 3), np.uint8), 0, instances=seg, instance_classes=classes)


def test_oracle_mask_is_exactly_the_ground_truth_instance_of_the_predicted_class(scene, moca_ckpt, monkeypatch):
    trial, sim = scene
    seg = sim.instance_segmentation()
    ids, counts = np.unique(seg[seg >= 0], return_counts=True)
    visible = [(int(i), int(n)) for i, n in zip(ids, counts) if class_of(sim.built.object_ids[i]) in CLASS_VOCAB]
    assert visible, "the trial's first frame shows no object"
    cls = class_of(sim.built.object_ids[visible[0][0]])
    # a new class: eq. 5 takes the most confident instance, here the one with the most pixels
    expected = max((n, -i) for i, n in visible if class_of(sim.built.object_ids[i]) == cls)
    agent = moca_oracle_masks(checkpoint=moca_ckpt)
    agent.reset(trial.start_for(0))
    _stub_policy(agent, monkeypatch, target=cls)
    obs = _Stepper(sim, agent, 10, 10).observation(None)
    reply = agent.act(obs)
    assert reply.action == "PickupObject"
    assert np.array_equal(reply.mask, sim.instance_segmentation() == -expected[1])
    assert reply.note.startswith(f"class {cls} (") and reply.note.endswith(", oracle mask")


def test_association_in_time_picks_the_instance_nearest_the_last_one(moca_ckpt, scene, monkeypatch):
    trial, _ = scene
    classes = ("Apple", "Apple", "CounterTop")
    first = np.full((H, W), -1, np.int32)
    first[40:, :] = 2
    first[10:30, 0:20] = 0  # the big apple, left
    first[10:15, 50:55] = 1  # a small apple, right
    later = np.full((H, W), -1, np.int32)
    later[40:, :] = 2
    later[10:15, 5:10] = 0  # the left apple is small now
    later[10:40, 35:64] = 1  # the right one big
    agent = moca_oracle_masks(checkpoint=moca_ckpt)
    agent.reset(trial.start_for(0))
    _stub_policy(agent, monkeypatch, target="Apple")
    assert np.array_equal(agent.act(_hand_made(first, classes)).mask, first == 0)  # new class: the largest
    assert np.array_equal(agent.act(_hand_made(later, classes)).mask, later == 0)  # repeated: the nearest
    agent.reset(trial.start_for(0))  # a new episode has no last instance: the largest again
    assert np.array_equal(agent.act(_hand_made(later, classes)).mask, later == 1)
    # ... and so does a change of class
    _stub_policy(agent, monkeypatch, target="CounterTop")
    assert np.array_equal(agent.act(_hand_made(later, classes)).mask, later == 2)


def test_an_absent_class_gives_an_empty_mask_and_says_so(scene, moca_ckpt, monkeypatch):
    trial, sim = scene
    seen = {class_of(sim.built.object_ids[i]) for i in np.unique(sim.instance_segmentation()) if i >= 0}
    absent = next(c for c in CLASS_VOCAB[1:] if c not in seen)
    agent = moca_oracle_masks(checkpoint=moca_ckpt)
    agent.reset(trial.start_for(0))
    _stub_policy(agent, monkeypatch, target=absent)
    reply = agent.act(Observation(sim.rgb(), 0, **ground_truth(sim)))
    assert reply.mask.shape == (sim.config.height, sim.config.width) and not reply.mask.any()
    assert reply.note.endswith(f", oracle: no {absent} visible")
    assert agent.associated is None  # an empty step leaves the association as it was
    ev = sim.step("PickupObject", mask=reply.mask)  # an empty mask is a failed step
    assert not ev.last_action_success


def test_only_an_agent_that_asks_gets_the_ground_truth(scene, moca_ckpt):
    trial, sim = scene
    ordinary, oracle = moca(checkpoint=moca_ckpt), moca_oracle_masks(checkpoint=moca_ckpt)
    assert not ordinary.wants_ground_truth and oracle.wants_ground_truth
    obs = _Stepper(sim, ordinary, 10, 10).observation(None)
    assert obs.instances is None and obs.instance_classes is None
    obs = _Stepper(sim, oracle, 10, 10).observation({"action": "RotateLeft", "success": True, "error": ""})
    assert np.array_equal(obs.instances, sim.instance_segmentation()) and not obs.instances.flags.writeable
    assert obs.instance_classes == tuple(class_of(o) for o in sim.built.object_ids)
    assert obs.last_action == "RotateLeft"
    oracle.reset(trial.start_for(0))
    with pytest.raises(InvalidValueError, match="ground-truth instances"):  # an oracle refuses a plain observation
        oracle._oracle_class_mask("PickupObject", torch.zeros(len(CLASS_VOCAB)), Observation(sim.rgb(), 0))

    class Watcher:  # the expert's steps in subgoal evaluation carry it too, for the agent that asks
        def __init__(self, wants):
            self.wants_ground_truth, self.seen = wants, []

        def observe_expert(self, observation, action):
            self.seen.append(observation.instances)

    plain, asking = Watcher(False), Watcher(True)
    replay_expert(sim, trial, 1, plain)
    replay_expert(sim, trial, 1, asking)
    assert plain.seen and all(s is None for s in plain.seen)
    assert len(asking.seen) == len(plain.seen) and all(s is not None and s.shape == (H, W) for s in asking.seen)


def test_an_ordinary_agent_never_renders_the_segmentation(scene, monkeypatch):
    trial, sim = scene
    calls = []
    render = Simulator.instance_segmentation
    monkeypatch.setattr(Simulator, "instance_segmentation", lambda self: calls.append(1) or render(self))

    class Turner:
        def reset(self, start):
            self.left = 3

        def act(self, observation):  # no segmentation was rendered for any of its observations
            assert observation.instances is None and calls == []
            self.left -= 1
            return AgentAction("RotateLeft" if self.left >= 0 else "Stop")

    record = run_episode(sim, Turner(), trial)  # (the goal check at its end may render one)
    assert record["steps"] == 3


def test_seq2seq_oracle_takes_the_instance_of_largest_iou_else_the_one_nearest_the_peak():
    seg = np.full((H, W), -1, np.int32)
    seg[30:, :] = 0  # a counter
    seg[20:30, 20:30] = 1  # an apple on it
    seg[5:10, 50:60] = 2  # a mug
    masks = seg[None] == np.arange(3)[:, None, None]
    probs = np.zeros((H, W), np.float32)
    predicted = np.zeros((H, W), bool)
    predicted[20:36, 10:40] = True  # the whole apple and more counter pixels than apple pixels
    overlap = (masks & predicted).sum(axis=(1, 2))
    assert overlap.argmax() == 0  # by overlap alone the counter would win ...
    assert oracle_instance_for_mask(predicted, probs, masks)[0] == 1  # ... by IoU it is the apple
    assert oracle_instance_for_mask(predicted, probs, masks)[1].startswith("IoU 0.")
    probs[8, 40] = 0.3  # an empty mask (nothing passed 0.5): the instance nearest the peak, the mug
    assert oracle_instance_for_mask(np.zeros((H, W), bool), probs, masks) == (2, "nearest its peak")
    on_the_wall = np.zeros((H, W), bool)
    on_the_wall[0:4, 0:4] = True  # a mask on walls only overlaps nothing: the peak decides too
    assert oracle_instance_for_mask(on_the_wall, probs, masks) == (2, "nearest its peak")
    probs[28, 5] = 0.9  # just above the counter: its pixels are nearest, though the apple's centre is nearer
    assert oracle_instance_for_mask(on_the_wall, probs, masks) == (0, "nearest its peak")
    assert oracle_instance_for_mask(predicted, probs, masks[:0]) == (None, "")


def test_seq2seq_oracle_agent_replaces_its_mask(scene, seq2seq_ckpt, monkeypatch):
    trial, _ = scene
    seg = np.full((H, W), -1, np.int32)
    seg[30:, :] = 0
    seg[20:30, 20:30] = 1
    classes = ("CounterTop", "Apple")
    logits = torch.full((1, 1, H, W), -5.0)
    logits[0, 0, 22:28, 22:33] = 5.0  # mostly the apple, a little of the floor beside it
    agent = seq2seq_oracle_masks(checkpoint=seq2seq_ckpt)
    agent.reset(trial.start_for(0))
    _stub_policy(agent, monkeypatch, mask_logits=logits)
    reply = agent.act(_hand_made(seg, classes))
    assert np.array_equal(reply.mask, seg == 1) and reply.note.startswith("mask 66 px, oracle mask Apple (IoU 0.")
    empty = np.full((H, W), -1, np.int32)  # nothing visible: an empty mask
    reply = agent.act(_hand_made(empty, classes))
    assert not reply.mask.any() and reply.note == "mask 66 px, oracle: no instance visible"


@pytest.mark.parametrize("agent", ["moca-oracle-masks", "seq2seq-oracle-masks"])
def test_oracle_agents_run_through_the_harness_from_the_cli(tiny_data, moca_ckpt, seq2seq_ckpt, tmp_path, agent):
    checkpoint = moca_ckpt if agent.startswith("moca") else seq2seq_ckpt
    assert main(["eval", "--agent", agent, "--data", str(tiny_data), "--split", "valid_seen", "--checkpoint",
                 str(checkpoint), "--out", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["episodes"] == 1 and summary["missing"] == 0
    record = json.loads((tmp_path / "episodes.jsonl").read_text().splitlines()[0])
    interactions = [a for a in record["actions"] if a["action"] in INTERACTION]
    assert all("oracle" in a["note"] for a in interactions)  # every interaction says what the oracle chose
    trial = load_trial(tiny_data, trial_dirs(tiny_data, "valid_seen")[0], "valid_seen")
    sim = Simulator(SimConfig(width=W, height=H))
    sim.reset(trial.episode.spec, pose=trial.start)
    for a in record["actions"]:  # re-simulated, each interaction's mask is one whole ground-truth instance
        if a["action"] in INTERACTION and a["mask"] is not None:
            mask = decode_mask(a["mask"], (H, W))
            seg = sim.instance_segmentation()
            if mask.any():
                (instance,) = np.unique(seg[mask])
                assert instance >= 0 and np.array_equal(mask, seg == instance)
        sim.step(a["action"], mask=None if a["mask"] is None else decode_mask(a["mask"], (H, W)))


def test_through_the_harness_the_oracle_mask_is_what_the_simulator_gets(scene, moca_ckpt, monkeypatch):
    trial, sim = scene
    seg = sim.instance_segmentation().copy()
    ids, counts = np.unique(seg[seg >= 0], return_counts=True)
    by_size = sorted(((int(n), int(i)) for i, n in zip(ids, counts)), reverse=True)
    # the largest object in view that an action applies to (so its class's largest visible instance)
    action, instance = next((a, i) for _, i in by_size for a in ("OpenObject", "PickupObject", "ToggleObjectOn")
                            if class_of(sim.built.object_ids[i]) in CLASS_VOCAB
                            and applies(a, get_class(sim.built.object_types[i])))
    cls = class_of(sim.built.object_ids[instance])
    agent = moca_oracle_masks(checkpoint=moca_ckpt)
    _stub_policy(agent, monkeypatch, action=action, target=cls)
    record = run_episode(sim, agent, trial, max_steps=3)
    first = record["actions"][0]
    assert first["action"] == action
    assert first["note"].startswith(f"class {cls} (") and first["note"].endswith(", oracle mask")
    assert np.array_equal(decode_mask(first["mask"], (H, W)), seg == instance)
    assert first["target"] == sim.built.object_ids[instance]  # the simulator's mask rule took the object meant
