"""The navigation trainers on a tiny setup (one kitchen, 40×40 frames): imitation learns, A2C and TRPO run, log,
checkpoint and resume, IL weights start RL, checkpoints evaluate through VDN-v0's harness, bad input is named.

Whether RL *learns* is not tested here: a few hundred steps of A2C/TRPO on this task move the return by less
than its noise, so such a test would be either flaky or vacuous. ``tools/results_nav.py`` measures it."""

import csv
from dataclasses import replace

import pytest
import torch

from agents import runs
from agents.nav.agent import agent_for, load_policy
from agents.nav.config import TINY_ENV
from agents.nav.env import teacher_action
from agents.nav.il import TINY, train_il
from agents.nav.rl import CONFIGS, train_rl
from moca_sim.cli import main
from moca_sim.envs.vdn import evaluate
from moca_sim.errors import InvalidValueError, UnknownNameError


def rows(folder):
    with (folder / runs.LOG).open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def il_run(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("nav_il")
    metrics = train_il(out, replace(TINY, steps=24, valid_every=24), resume=False, progress=False)
    return out, metrics


def test_the_teacher_walks_a_shortest_path():
    env = TINY_ENV.make()
    try:
        for k in range(2):
            env.reset(seed=5, options={"episode_index": k})
            reference = env.unwrapped.reference_actions()
            done, taken = False, []
            while not done:
                taken.append(teacher_action(env))
                _, _, terminated, truncated, info = env.step(taken[-1])
                done = terminated or truncated
            assert len(taken) == len(reference) and info["metrics"]["success"] and info["metrics"]["spl"] == 1.0
    finally:
        env.close()


def test_imitation_lowers_the_loss_and_logs_and_checkpoints(il_run):
    out, metrics = il_run
    losses = [float(r["loss"]) for r in rows(out)]
    assert len(losses) == 24 and metrics["step"] == 24
    assert sum(losses[-4:]) / 4 < 0.8 * sum(losses[:4]) / 4, losses
    assert rows(out)[-1]["valid_success"] != ""
    ckpt = runs.read_checkpoint(out / runs.CHECKPOINT, "nav-il")
    assert ckpt["state"]["step"] == 24 and (out / runs.METRICS).exists()
    assert list((out / runs.TENSORBOARD).glob("events.out.tfevents.*"))


def test_an_imitation_run_resumes_exactly(il_run, tmp_path):
    out, metrics = il_run
    short = replace(TINY, steps=24, valid_every=24, max_steps=12)
    train_il(tmp_path, short, resume=False, progress=False)
    resumed = train_il(tmp_path, replace(short, max_steps=None), progress=False)
    assert resumed["step"] == 24 and len(rows(tmp_path)) == 24
    assert resumed["loss"] == pytest.approx(metrics["loss"], rel=1e-5)


def test_student_forcing_trains(tmp_path):
    metrics = train_il(tmp_path, replace(TINY, forcing="student", steps=3, valid_split=None), progress=False)
    assert metrics["step"] == 3 and metrics["forcing"] == "student"


def test_a_checkpoint_is_evaluated_by_the_environment_harness(il_run):
    out, _ = il_run
    env = TINY_ENV.with_split("valid_seen").make()
    try:
        scores, summary = evaluate(env, agent_for(out / runs.CHECKPOINT), 2, seed=1)
    finally:
        env.close()
    assert summary["episodes"] == 2 and {"success", "spl", "navigation_error", "goal_progress"} <= set(summary)
    assert all("oracle_success" in s for s in scores)


def test_obstruction_detection_turns_a_blocked_move_into_the_likelier_rotation(il_run):
    from moca_sim.envs.vdn import MOVES

    out, _ = il_run
    ahead, walks = MOVES.index("MoveAhead"), {}
    for obstruction in (False, True):
        agent = agent_for(out / runs.CHECKPOINT, obstruction=obstruction)
        with torch.no_grad():  # its own logits with MoveAhead far ahead of the rest
            agent.policy.action_head.bias[ahead] += 100.0
        env = TINY_ENV.make()
        try:
            observation, info = env.reset(seed=1, options={"episode_index": 0})
            agent.reset(info)
            done, walk = False, []
            while not done:
                walk.append(MOVES[agent(observation, info)])
                observation, _, terminated, truncated, info = env.step(MOVES.index(walk[-1]))
                walk[-1] += "" if info["last_action_success"] else " (blocked)"
                done = terminated or truncated
        finally:
            env.close()
        walks[obstruction] = walk
    assert set(walks[False]) == {"MoveAhead", "MoveAhead (blocked)"} and walks[False][-1] == "MoveAhead (blocked)"
    turns = [k for k, a in enumerate(walks[True]) if not a.startswith("MoveAhead")]
    assert turns and all(walks[True][k - 1] == "MoveAhead (blocked)" for k in turns)
    assert walks[True][0] == walks[False][0]  # the same walk until the first blocked move


@pytest.mark.parametrize("algo", ["a2c", "trpo"])
def test_rl_trains_logs_checkpoints_and_resumes(algo, tmp_path):
    torch.set_num_threads(1)
    config = replace(CONFIGS[algo]["tiny"], timesteps=200, max_steps=100)
    first = train_rl(algo, tmp_path, config, resume=False, progress=False)
    assert first["timesteps"] == 100 and (tmp_path / "sb3.zip").exists()
    log = rows(tmp_path)
    assert log and int(log[-1]["step"]) == 100 and log[-1]["value_loss"] != ""
    second = train_rl(algo, tmp_path, replace(config, max_steps=None), progress=False)
    assert second["timesteps"] == 200 and second["updates"] > first["updates"]
    steps = [int(r["step"]) for r in rows(tmp_path)]
    assert steps == sorted(steps) and steps[-1] == 200 and len(set(steps)) == len(steps)
    policy, ckpt = load_policy(tmp_path / runs.CHECKPOINT, f"nav-{algo}")
    assert ckpt["state"]["timesteps"] == 200 and "valid_spl" in second
    env = TINY_ENV.make()
    try:
        _, summary = evaluate(env, agent_for(tmp_path / runs.CHECKPOINT), 1, seed=3)
    finally:
        env.close()
    assert summary["episodes"] == 1


def test_trpo_sub_samples_dict_observations():
    from agents.nav.sb3 import SliceableObservations

    obs = SliceableObservations({"rgb": torch.arange(10).reshape(5, 2), "valid": torch.arange(5)})
    half = obs[::2]
    assert isinstance(half, SliceableObservations) and set(half) == {"rgb", "valid"}
    assert half["valid"].tolist() == [0, 2, 4] and half["rgb"][:, 0].tolist() == [0, 4, 8]
    assert CONFIGS["trpo"]["tiny"].sub_sampling == 2  # so the test above trains TRPO through this path


def test_imitation_weights_start_rl(il_run, tmp_path):
    il_out, _ = il_run
    config = replace(CONFIGS["a2c"]["tiny"], init=str(il_out / runs.CHECKPOINT), max_steps=0, valid_split=None)
    train_rl("a2c", tmp_path, config, progress=False)
    il_policy, _ = load_policy(il_out / runs.CHECKPOINT, "nav-il")
    rl_policy, _ = load_policy(tmp_path / runs.CHECKPOINT, "nav-a2c")
    for (name, a), b in zip(il_policy.state_dict().items(), rl_policy.state_dict().values()):
        assert torch.equal(a, b), name


def test_bad_input_is_named(il_run, tmp_path):
    il_out, _ = il_run
    with pytest.raises(UnknownNameError, match="unknown nav-il config 'gpu'; valid choices: cpu, paper, tiny"):
        train_il(tmp_path, "gpu")
    with pytest.raises(UnknownNameError, match="RL algorithm 'ppo'"):
        train_rl("ppo", tmp_path)
    # resuming an RL run from a folder holding an imitation checkpoint
    with pytest.raises(InvalidValueError, match="kind 'nav-il'; expected kind 'nav-a2c'"):
        train_rl("a2c", il_out, "tiny", progress=False)
    other = tmp_path / "maskgen.pt"
    torch.save({"kind": "maskgen", "model": {}}, other)
    with pytest.raises(InvalidValueError, match="kind 'maskgen'; expected kind 'nav-il' or 'nav-a2c' or 'nav-trpo'"):
        agent_for(other)
    with pytest.raises(InvalidValueError, match="kind 'maskgen'; expected kind 'nav-il'"):
        train_rl("trpo", tmp_path / "run", replace(CONFIGS["trpo"]["tiny"], init=str(other)), progress=False)
    bigger = replace(CONFIGS["a2c"]["tiny"], init=str(il_out / runs.CHECKPOINT),
                     sizes=replace(CONFIGS["a2c"]["tiny"].sizes, hidden=32))
    with pytest.raises(InvalidValueError, match="its policy differs from this config's in .*hidden"):
        train_rl("a2c", tmp_path / "run2", bigger, progress=False)
    with pytest.raises(InvalidValueError, match="trained with batch_episodes=2, not 3"):
        train_il(il_out, replace(TINY, batch_episodes=3), progress=False)


def test_the_cli_refuses_an_unknown_config_and_a_dataset(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["train", "nav-il", "--out", str(tmp_path), "--config", "gpu"])
    assert "invalid choice: 'gpu'" in capsys.readouterr().err
    assert main(["train", "a2c", "--out", str(tmp_path), "--data", str(tmp_path)]) == 2
    assert "is not a dataset folder" in capsys.readouterr().err
