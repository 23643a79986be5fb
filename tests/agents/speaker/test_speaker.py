"""The speaker: its metrics on hand-made cases, it overfits a tiny set, its command, augmentation of nav-il, and the
explaining controller."""

from dataclasses import replace

import pytest
import torch

from agents.nav.il import TINY as IL_TINY
from agents.nav.il import train_il
from agents.speaker.explain import ExplainingController
from agents.speaker.metrics import bleu4, cider_d
from agents.speaker.train import TINY, load_speaker, score, train_speaker, walk
from moca_sim.cli import main
from moca_sim.envs.vdn import evaluate


def test_bleu4_and_cider_d_on_hand_made_cases():
    refs = [[["turn", "left", "and", "walk", "to", "the", "sofa"]], [["go", "ahead", "two", "steps", "then", "stop"]]]
    same = [r[0] for r in refs]
    assert bleu4(same, refs) == pytest.approx(1.0)
    assert cider_d(same, refs) == pytest.approx(10.0)
    other = [["a", "b", "c", "d", "e"], ["f", "g", "h", "i", "j"]]
    assert bleu4(other, refs) == pytest.approx(0.0) and cider_d(other, refs) == 0.0
    half = [["turn", "left", "and", "walk", "to", "a", "chair"], same[1]]
    assert 0.0 < bleu4(half, refs) < 1.0 and 0.0 < cider_d(half, refs) < 10.0


@pytest.fixture(scope="module")
def speaker_run(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("speaker")
    return out, train_speaker(out, TINY, progress=False)


def test_the_speaker_overfits_a_tiny_set(speaker_run):
    out, metrics = speaker_run
    assert metrics["step"] == TINY.steps and metrics["train_episodes"] == 3
    assert metrics["train_bleu4"] > 0.95, metrics  # it writes its training instructions back
    assert {"valid_seen_bleu4", "valid_seen_cider", "valid_unseen_bleu4", "valid_unseen_cider"} <= set(metrics)
    speaker, ckpt = load_speaker(out / "checkpoint.pt")
    env = TINY.env.make()
    try:
        train = [walk(env, k, TINY.seed) for k in range(3)]
        assert score(speaker, train, env.unwrapped.vocab)["bleu4"] > 0.95
    finally:
        env.close()


def test_the_command_resumes_a_finished_run(speaker_run, capsys):
    out, metrics = speaker_run
    assert main(["train", "speaker", "--config", "tiny", "--out", str(out), "--quiet"]) == 0
    assert f'"step": {TINY.steps}' in capsys.readouterr().out


def test_augmentation_adds_speaker_labelled_episodes_and_the_controller_explains(speaker_run, tmp_path):
    out, _ = speaker_run
    config = replace(IL_TINY, env=TINY.env, steps=2, valid_split=None, augment=str(out / "checkpoint.pt"),
                     augment_episodes=1)
    metrics = train_il(tmp_path / "il", config, progress=False)
    assert metrics["step"] == 2 and metrics["augment"] == config.augment
    from agents.nav.agent import load_policy

    policy, _ = load_policy(tmp_path / "il" / "checkpoint.pt")
    speaker, _ = load_speaker(out / "checkpoint.pt")
    env = TINY.env.make()
    try:
        controller = ExplainingController(policy, speaker, env.unwrapped.vocab)
        episodes, _ = evaluate(env, controller, 1, seed=0)
    finally:
        env.close()
    steps = controller.explanations
    assert steps and len(steps) == len(controller.actions) and [s["action"] for s in steps] == controller.actions
    assert all(s["given"] and set(s["scores"]) == {0, 1, 2, 5} for s in steps)
    assert isinstance(steps[-1]["synthesized"], str) and steps[-1]["synthesized"]
