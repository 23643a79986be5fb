"""The evaluation harness: ALFRED's rules, the baselines' floor and ceiling, resuming, bad input."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from moca_sim.errors import InvalidValueError
from moca_sim.eval.agent import AgentAction, load_agent
from moca_sim.eval.episode import SubgoalCheck, load_trial, replay_expert, run_episode
from moca_sim.eval.runner import EvalSettings, evaluate
from moca_sim.jobs import read_jsonl
from moca_sim.sim.simulator import SimConfig, Simulator

REPO = Path(__file__).resolve().parents[2]


def _run(data, agent, split, out, max_episodes=None, **kw):
    return evaluate(EvalSettings(agent, str(data), split, **kw), out, max_episodes=max_episodes, progress=False)


def _trial(data, split="valid_seen", k=0):
    folder = sorted((data / split).glob("**/traj_data.json"))[k].parent
    return load_trial(data, folder, split)


@pytest.mark.parametrize("split", ["valid_seen", "valid_unseen", "tests_seen"])
def test_the_expert_replay_agent_scores_full_marks(eval_data, tmp_path, split):
    summary = _run(eval_data, "expert", split, tmp_path)
    assert summary["missing"] == 0 and summary["episodes"] >= 1
    for key in ("success_rate", "goal_condition_rate", "plw_success_rate", "plw_goal_condition_rate"):
        assert summary[key] == 1.0, (key, summary)
    for r in read_jsonl(tmp_path / "episodes.jsonl"):
        assert r["end"] == "stop" and r["failures"] == 0 and r["steps"] == r["expert_length"]
        assert r["actions"][-1]["subgoal"] == len(load_trial(eval_data, eval_data / r["trial"], split).subgoals)


def test_the_random_agent_ends_by_the_failure_limit_and_scores_low(eval_data, tmp_path):
    summary = _run(eval_data, "random", "valid_seen", tmp_path)
    records = read_jsonl(tmp_path / "episodes.jsonl")
    assert all(r["end"] in ("max_fails", "max_steps") for r in records)
    assert all(r["failures"] == 10 for r in records if r["end"] == "max_fails")
    assert summary["goal_condition_rate"] < 0.5
    assert (tmp_path / "results.md").read_text().startswith("# random on valid_seen")


def test_the_same_seed_gives_the_same_records(eval_data, tmp_path):
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]  # noqa: E731
    _run(eval_data, "random", "valid_unseen", tmp_path / "a")
    _run(eval_data, "random", "valid_unseen", tmp_path / "b", seed=0)
    _run(eval_data, "random", "valid_unseen", tmp_path / "c", seed=1)
    a, b, c = (strip(sorted(read_jsonl(tmp_path / x / "episodes.jsonl"), key=lambda r: r["trial"])) for x in "abc")
    assert a == b
    assert a != c


def _without_run(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "this_run"}


def test_a_killed_evaluation_resumes_to_the_same_summary(eval_data, tmp_path):
    agents = tmp_path / "agents_dir"
    agents.mkdir()
    (agents / "slow_random.py").write_text(textwrap.dedent("""
        import time
        from agents.random_agent import RandomAgent

        class SlowRandom(RandomAgent):
            def act(self, observation):
                time.sleep(0.05)
                return super().act(observation)
        """))
    whole = _run(eval_data, "random", "valid_seen", tmp_path / "whole")
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": f"{agents}{os.pathsep}{REPO}"}
    cmd = [sys.executable, "-m", "moca_sim.cli", "eval", "--agent", "slow_random:SlowRandom", "--data", str(eval_data),
           "--split", "valid_seen", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and len(read_jsonl(out / "episodes.jsonl")) < 1:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = len(read_jsonl(out / "episodes.jsonl"))
    assert 1 <= finished < whole["episodes"]  # it was killed in the middle
    resumed = subprocess.run(cmd, env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["this_run"]["episodes"] == whole["episodes"] - finished  # nothing done twice
    assert _without_run(summary) == {**_without_run(whole), "agent": "slow_random:SlowRandom"}


def test_a_torn_log_line_is_redone(eval_data, tmp_path):
    whole = _run(eval_data, "random", "valid_seen", tmp_path)
    lines = (tmp_path / "episodes.jsonl").read_text().splitlines()
    (tmp_path / "episodes.jsonl").write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])
    again = _run(eval_data, "random", "valid_seen", tmp_path)
    assert again["this_run"]["episodes"] == whole["episodes"] - 1
    assert _without_run(again) == _without_run(whole)


class _Scripted:
    """An agent that plays a fixed list of replies, then stops."""

    def __init__(self, replies):
        self.replies = list(replies)

    def reset(self, start):
        self.start = start

    def act(self, observation):
        return self.replies.pop(0) if self.replies else AgentAction("Stop")


def test_bad_actions_and_masks_are_failed_steps_with_a_message(eval_data):
    trial = _trial(eval_data)
    h, w = trial.frame_size
    agent = _Scripted([AgentAction("Fly"), AgentAction("PickupObject"),
                       AgentAction("PickupObject", np.ones((3, 3), bool)),
                       AgentAction("OpenObject", np.zeros((h, w), np.uint8)),
                       AgentAction("MoveAhead", np.ones((h, w), bool)),
                       "RotateLeft"])
    with Simulator(SimConfig(width=w, height=h)) as sim:
        record = run_episode(sim, agent, trial)
    steps = record["actions"]
    assert [s["success"] for s in steps] == [False] * 5 + [True]
    assert "Fly" in steps[0]["error"] and "needs a mask" in steps[1]["error"]
    assert "mask" in steps[2]["error"] and "boolean" in steps[3]["error"] and "takes no mask" in steps[4]["error"]
    assert record["end"] == "stop" and record["failures"] == 5 and record["steps"] == 6
    assert agent.start.goal and agent.start.instructions  # it was told the goal and the instructions


def test_the_failure_and_step_limits_end_an_episode(eval_data):
    trial = _trial(eval_data)
    with Simulator(SimConfig(width=trial.frame_size[1], height=trial.frame_size[0])) as sim:
        fails = run_episode(sim, _Scripted(["Fly"] * 50), trial, max_fails=4)
        steps = run_episode(sim, _Scripted(["RotateLeft"] * 50), trial, max_steps=7)
    assert (fails["end"], fails["steps"], fails["failures"]) == ("max_fails", 4, 4)
    assert (steps["end"], steps["steps"], steps["failures"]) == ("max_steps", 7, 0)


def test_each_subgoal_is_done_right_after_the_expert_does_it(eval_data):
    # pick_two: the second PutObject is not done by the first object already in the receptacle
    trial = next(t for t in (_trial(eval_data, "valid_seen", k) for k in range(3))
                 if t.episode.task.task_type == "pick_two_obj_and_place")
    check = SubgoalCheck(trial.subgoals)
    with Simulator(SimConfig(width=trial.frame_size[1], height=trial.frame_size[0])) as sim:
        for k in range(len(trial.subgoals)):
            replay_expert(sim, trial, k)
            check.begin(sim, k)
            assert not check.done(sim, k) or trial.subgoals[k].action == "GotoLocation"
            replay_expert(sim, trial, k + 1)
            assert check.done(sim, k), (k, trial.subgoals[k])


def test_subgoal_evaluation_with_navigation_metrics(eval_data, tmp_path):
    expert = _run(eval_data, "expert", "valid_seen", tmp_path / "expert", subgoals=True)
    assert all(s["success_rate"] == 1.0 and s["plw_success_rate"] == 1.0 for s in expert["subgoals"].values())
    nav = expert["navigation"]
    assert nav["success"] == 1.0 and nav["spl"] > 0.9 and nav["navigation_error"] < 0.5
    random = _run(eval_data, "random", "valid_seen", tmp_path / "random", subgoals=True)
    assert random["subgoals"]["GotoLocation"]["success_rate"] < 1.0
    assert "GotoLocation" in (tmp_path / "random" / "results.md").read_text()


def test_bad_input_gets_a_clear_error(eval_data, tmp_path):
    with pytest.raises(InvalidValueError, match="does not exist"):
        _run(tmp_path / "nowhere", "random", "valid_seen", tmp_path / "o")
    with pytest.raises(InvalidValueError, match="splits present"):
        _run(eval_data, "random", "train", tmp_path / "o")
    with pytest.raises(InvalidValueError, match="unknown agent 'nobody'; installed agents: expert, ") as error:
        load_agent("nobody")
    assert all(f" {name}," in str(error.value) for name in ("moca", "random", "seq2seq"))  # the others too
    with pytest.raises(InvalidValueError, match="cannot load"):
        load_agent("no_such_module:Agent")
    _run(eval_data, "random", "valid_seen", tmp_path / "o2", max_episodes=1)
    with pytest.raises(InvalidValueError, match="other settings"):
        _run(eval_data, "random", "valid_seen", tmp_path / "o2", seed=5)


def test_the_eval_command(eval_data, tmp_path):
    out = tmp_path / "cli"
    result = subprocess.run([sys.executable, "-m", "moca_sim.cli", "eval", "--agent", "expert", "--data",
                             str(eval_data), "--split", "valid_unseen", "--out", str(out), "--workers", "2", "--quiet"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "| all | 2 | 100.0 | 100.0 | 100.0 | 100.0 |" in result.stdout
    video = subprocess.run([sys.executable, "-m", "moca_sim.cli", "viz", "--run", str(out), "--episode", "1",
                            "--out", str(tmp_path / "ep.mp4")], capture_output=True, text=True)
    assert video.returncode == 0 and (tmp_path / "ep.mp4").stat().st_size > 0, video.stderr
    plot = subprocess.run([sys.executable, "-m", "moca_sim.cli", "viz", "--compare", str(out), "--out",
                           str(tmp_path / "p.png")], capture_output=True, text=True)
    assert plot.returncode == 0 and (tmp_path / "p.png").exists(), plot.stderr
    missing = subprocess.run([sys.executable, "-m", "moca_sim.cli", "viz", "--run", str(out), "--episode", "9",
                              "--out", str(tmp_path / "x.mp4")], capture_output=True, text=True)
    assert missing.returncode == 2 and "out of range" in missing.stderr
    bad = subprocess.run([sys.executable, "-m", "moca_sim.cli", "eval", "--agent", "expert", "--data",
                          str(tmp_path / "none"), "--split", "valid_unseen", "--out", str(out)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "does not exist" in bad.stderr
