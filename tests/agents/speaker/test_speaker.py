"""The speaker: its metrics on hand-made cases, it overfits a tiny set, its command, augmentation of nav-il, the
explaining controller, and its explained episode as a navigation trace (``moca-sim explain``)."""

import json
from dataclasses import replace

import gymnasium
import pytest
import torch

from agents.nav.il import TINY as IL_TINY
from agents.nav.il import train_il
from agents.speaker.explain import ExplainingController, explain_episode
from agents.speaker.metrics import bleu4, cider_d
from agents.speaker.train import TINY, load_speaker, score, train_speaker, walk
from moca_sim import plugins
from moca_sim.cli import main
from moca_sim.envs.vdn import evaluate
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import STOP
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import NavigationEpisode
from moca_sim.viz.nav_trace import nav_trace_frames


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


@pytest.fixture(scope="module")
def augmented_policy(speaker_run, tmp_path_factory):
    """A nav-il policy trained for two steps with speaker augmentation, on the speaker's environment: its
    checkpoint, the run's metrics and its config."""
    out, _ = speaker_run
    config = replace(IL_TINY, env=TINY.env, steps=2, valid_split=None, augment=str(out / "checkpoint.pt"),
                     augment_episodes=1)
    il = tmp_path_factory.mktemp("il")
    return il / "checkpoint.pt", train_il(il, config, progress=False), config


def test_augmentation_adds_speaker_labelled_episodes_and_the_controller_explains(speaker_run, augmented_policy):
    out, _ = speaker_run
    checkpoint, metrics, config = augmented_policy
    assert metrics["step"] == 2 and metrics["augment"] == config.augment
    from agents.nav.agent import load_policy

    policy, _ = load_policy(checkpoint)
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


class Poses(gymnasium.Wrapper):
    """The environment, recording the agent's pose after the reset and after every step."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.poses = [info["pose"]]
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.poses.append(info["pose"])
        return obs, reward, terminated, truncated, info


def test_an_explained_episode_traces_one_synthesized_instruction_per_step_and_replays(speaker_run, augmented_policy,
                                                                                     tmp_path):
    from agents.nav.agent import load_policy

    speaker, _ = load_speaker(speaker_run[0] / "checkpoint.pt")
    policy, _ = load_policy(augmented_policy[0])
    env = Poses(TINY.env.make())
    try:
        path, metrics = explain_episode(env, policy, speaker, 1, tmp_path / "trace.json", seed=3)
    finally:
        env.close()
    data = json.loads(path.read_text())
    steps = data["steps"]
    assert len(steps) == len(env.poses) - 1 == metrics["steps"] + (steps[-1]["action"] == STOP)
    assert all(isinstance(s["synthesized"], str) and s["synthesized"] for s in steps)  # one per step
    assert all(set(s["scores"]) == {"policy", "speaker"} and s["scores"]["policy"] <= 0 for s in steps)
    assert data["instruction"] and data["version"] == 1
    # the walk re-simulates from the trace alone to the poses the environment recorded
    episode = NavigationEpisode.from_json(data["episode"])
    with Simulator(SimConfig(width=data["width"], height=data["height"])) as sim:
        sim.reset(SceneSpec.from_json(data["scene"]), pose=episode.start)
        replayed = [sim.pose]
        for step in steps:
            if step["action"] != STOP:
                sim.step(step["action"])
            replayed.append(sim.pose)
    assert replayed == env.poses
    assert len(nav_trace_frames(path)) == len(steps) + 1


def test_the_explain_command_writes_the_trace_viz_draws(speaker_run, augmented_policy, tmp_path, capsys):
    assert "explain" in plugins.commands(plugins.COMMANDS)
    speaker, policy, trace = speaker_run[0] / "checkpoint.pt", augmented_policy[0], tmp_path / "trace.json"
    assert main(["explain", "--speaker", str(speaker), "--policy", str(policy), "--split", "valid_unseen",
                 "--episode", "0", "--out", str(trace)]) == 0
    assert f"wrote {trace}" in capsys.readouterr().out
    assert SceneSpec.from_json(json.loads(trace.read_text())["scene"]).style_split == "unseen"
    assert main(["viz", "--nav-trace", str(trace), "--out", str(tmp_path / "x.mp4")]) == 0
    assert (tmp_path / "x.mp4").stat().st_size > 0


@pytest.mark.parametrize("which", ["--speaker", "--policy"])
def test_explain_with_a_missing_checkpoint_is_an_error_naming_it(speaker_run, augmented_policy, tmp_path, capsys,
                                                                 which):
    given = {"--speaker": str(speaker_run[0] / "checkpoint.pt"), "--policy": str(augmented_policy[0])}
    given[which] = str(tmp_path / "none.pt")
    args = [x for k, v in given.items() for x in (k, v)]
    assert main(["explain", *args, "--out", str(tmp_path / "trace.json")]) == 2
    assert f"{which}: checkpoint {tmp_path / 'none.pt'} does not exist" in capsys.readouterr().err
    assert not (tmp_path / "trace.json").exists()
