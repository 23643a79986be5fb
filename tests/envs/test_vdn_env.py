"""MocaSim/VDN-v0, navigation with dialog: the API checker, the spaces, the reward of the shortest path, the
oracle's answers, bad input, determinism, spawned vector workers, stable-baselines3 and the evaluation."""

import warnings
from dataclasses import replace
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AsyncVectorEnv
from stable_baselines3 import PPO

import moca_sim.sim.simulator as simulator_module
from moca_sim.dialog import Oracle, Question
from moca_sim.envs import VDN_ENV_ID
from moca_sim.envs.vdn import (
    ASKS,
    DEPTH_MAX,
    MOVES,
    RandomPolicy,
    RoomScenes,
    ShortestPathPolicy,
    VdnEnv,
    evaluate,
    navigation_vocab,
)
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.eval.metrics import score_navigation_episode
from moca_sim.eval.navigation import ShortestPathAgent, rollout
from moca_sim.language.vocab import SEG, UNK, tokenize
from moca_sim.scene.navgrid import NavGrid
from moca_sim.sim.simulator import EpisodeFinishedError, SimConfig, Simulator

#: One small bathroom (47 grid cells): every reset after the first only moves the agent.
SCENES = RoomScenes(("Bathroom",), seeds=(2, 3))
SMALL = {"scenes": SCENES, "width": 32, "height": 32}
STOP = MOVES.index("Stop")


def halves(spec, point):
    """A stub house: the room's west half is a kitchen, the rest a bedroom."""
    xs = [p[0] for p in spec.footprint]
    return "Kitchen" if point[0] < (min(xs) + max(xs)) / 2 else "Bedroom"


@pytest.fixture(scope="module")
def env():
    with VdnEnv(**SMALL) as e:
        yield e


def walk(env, actions):
    """Each step's (observation, reward, terminated, truncated, info)."""
    return [env.step(a) for a in actions]


def test_check_env_passes_without_warnings():
    made = gym.make(VDN_ENV_ID, **SMALL, depth=True, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(made.unwrapped)
    made.close()
    assert [str(w.message) for w in caught] == []


def test_the_spaces(env):
    assert env.action_space == gym.spaces.Discrete(len(MOVES) + len(ASKS)) == gym.spaces.Discrete(13)
    assert [env.action_meaning(k) for k in range(13)] == [
        "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "Stop", "Ask(direction)",
        "Ask(yes_no, ahead)", "Ask(yes_no, left)", "Ask(yes_no, right)", "Ask(yes_no, back)", "Ask(location)",
        "Ask(appearance)"]
    assert env.ask_action("yes_no", "right") == 9
    assert set(env.observation_space) == {"rgb", "instruction", "dialog"}
    assert env.observation_space["dialog"].high.max() == len(navigation_vocab()) - 1
    with VdnEnv(**SMALL, depth=True, questions=("direction", "location")) as e:
        assert e.action_space == gym.spaces.Discrete(8) and e.action_meaning(7) == "Ask(location)"
        obs, _ = e.reset(seed=0)
        assert obs["depth"].shape == (32, 32, 1) and 0 < obs["depth"].min() <= obs["depth"].max() <= DEPTH_MAX


@pytest.mark.parametrize("style", ["route", "goal", "dialog"])
def test_the_observation_carries_the_instruction_and_the_dialog_as_token_ids(style):
    with VdnEnv(**SMALL, instruction_style=style) as e:
        obs, info = e.reset(seed=3)
        words = e.vocab.decode(obs["instruction"][obs["instruction"] > 0])
        assert words == tokenize(info["instruction"]) and UNK not in words
        dialog = e.vocab.decode(obs["dialog"][obs["dialog"] > 0])
        assert dialog == [w for q, a in info["dialog"] for w in tokenize(q) + tokenize(a) + [SEG]]
        assert (len(info["dialog"]) == 2) == (style == "dialog")


@pytest.mark.parametrize("goal", ["object", "region"])
def test_the_shortest_path_reaches_the_goal_and_its_rewards_sum_to_the_start_distance_plus_the_bonus(goal):
    kwargs = {"task_type": "navigate_to_region", "rooms": halves, "min_distance": 0.5} if goal == "region" else {}
    with VdnEnv(**SMALL, **kwargs, success_reward=2.5, distance_reward=1.0, question_cost=-0.1) as e:
        for k in range(3):
            _, info = e.reset(seed=11) if k == 0 else e.reset()
            assert info["task_type"] == f"navigate_to_{goal}" and info["episode_index"] == k
            start = info["start_distance"]
            assert start == info["distance"] >= 0.5
            steps = walk(e, e.reference_actions())
            *_, terminated, truncated, last = steps[-1]
            assert terminated and not truncated and last["last_action"] == "Stop"
            assert not any(t or u for _, _, t, u, _ in steps[:-1])
            assert sum(r for _, r, _, _, _ in steps) == pytest.approx(start + 2.5, abs=1e-9)
            assert last["reward_terms"]["success"] == 2.5 and last["success"] and last["distance"] == 0.0
            metrics = last["metrics"]
            assert (metrics["success"], metrics["spl"], metrics["ndtw"], metrics["questions"]) == (True, 1.0, 1.0, 0)
            assert metrics["navigation_error"] == 0.0 and metrics["goal_progress"] == pytest.approx(start)
            # the evaluation's own rollout of the same episode scores it the same
            with Simulator(SimConfig(width=16, height=16)) as sim:
                spec = e.sim.spec
                record = rollout(sim, spec, e.episode, ShortestPathAgent())
                assert score_navigation_episode(record, sim.grid) == metrics
            with pytest.raises(EpisodeFinishedError):
                e.step(0)


def test_an_ask_gets_the_oracles_answer_in_the_next_observation_and_costs_the_question_cost():
    with VdnEnv(**SMALL, instruction_style="route", question_cost=-0.25, step_penalty=0.0) as e:
        _, info = e.reset(seed=5)
        e.step(e.reference_actions()[0])  # somewhere else than the start
        episode, pose = e.episode, e.sim.pose
        with Simulator(SimConfig(width=16, height=16)) as sim:
            sim.reset(e.sim.spec, pose=pose)
            oracle = Oracle(sim, episode.goal_object_id, goal_pose=episode.reference_poses[-1])
            target = sim.built.type_of(episode.goal_object_id)
            for i, (kind, direction) in enumerate(e.asks):
                question = Question(kind, None if kind == "direction" else target, direction)
                expected = oracle.answer(question).text
                obs, reward, terminated, truncated, info = e.step(6 + i)
                assert (info["question"], info["answer"]) == (question.text, expected)
                assert info["dialog"][-1] == (question.text, expected) and info["questions_asked"] == i + 1
                assert reward == -0.25 and info["reward_terms"]["question"] == -0.25
                assert info["last_action"] == e.action_meaning(6 + i) and info["last_action_success"]
                assert not (terminated or truncated) and e.sim.pose == pose
                tail = tokenize(question.text) + tokenize(expected) + [SEG]
                dialog = e.vocab.decode(obs["dialog"][obs["dialog"] > 0])
                assert dialog[-len(tail):] == tail
        *_, last = e.step(STOP)
        assert last["metrics"]["questions"] == len(e.asks) and last["metrics"]["answers_closer"] == 0


def test_bad_input_is_named(env, monkeypatch):
    _, info = env.reset(seed=0)
    with pytest.raises(InvalidValueError, match=r"integer in 0\.\.12.*Ask\(0\.\.6\); got 13"):
        env.step(13)
    with pytest.raises(InvalidValueError, match=r"0\.\.12.*got -1"):
        env.step(-1)
    with pytest.raises(InvalidValueError, match=r"Ask index must be an integer in 0\.\.6.*got 7"):
        env.question(7)
    with pytest.raises(UnknownNameError, match="'where'.*appearance, direction, location, yes_no"):
        env.ask_action("where")
    with pytest.raises(UnknownNameError, match=r"'Ask\(yes_no, up\)'.*Ask\(direction\)"):
        env.ask_action("yes_no", "up")
    with pytest.raises(UnknownNameError, match="'where'"):
        VdnEnv(**SMALL, questions=("direction", "where"))
    with pytest.raises(UnknownNameError, match="'chat'.*dialog, goal, route"):
        VdnEnv(**SMALL, instruction_style="chat")
    with pytest.raises(InvalidValueError, match="not both"):
        VdnEnv(scenes=SCENES, split="valid_unseen")
    with pytest.raises(InvalidValueError, match="question_cost.*<= 0.*0.5"):
        VdnEnv(**SMALL, question_cost=0.5)
    with pytest.raises(UnknownNameError, match="'episode_seed'"):
        env.reset(options={"episode_seed": 3})
    # a goal that is not on the grid, one that cannot be reached, a scene that cannot pose the task type
    spec, episode = env.sim.spec, env.episode
    off = replace(episode, goal_cells=((999, 999),))
    with pytest.raises(InvalidValueError, match=r"cell \(999, 999\) is not on the navigation grid"):
        env.reset(options={"scene": spec, "episode": off})
    goal = episode.goal_cells[0]
    real = simulator_module.open_nav_grid

    def island(s):  # the goal cell cut off from the rest of the grid
        grid = real(s)
        ring = {(goal[0] + di, goal[1] + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)} - {goal}
        return NavGrid(grid.step, tuple(c for c in grid.cells if c not in ring))

    monkeypatch.setattr(simulator_module, "open_nav_grid", island)
    with VdnEnv(**SMALL) as e, pytest.raises(InvalidValueError, match="its goal cannot be reached: no path"):
        e.reset(options={"scene": spec, "episode": episode})
    monkeypatch.undo()
    with VdnEnv(**SMALL, task_type="navigate_to_region") as e, pytest.raises(
            InvalidValueError, match="cannot pose navigate_to_region: its grid spans one room"):
        e.reset(seed=0)


def test_an_ask_without_a_target_is_a_failed_step_with_a_message(env):
    env.reset(seed=0)
    env.oracle = None  # a region goal without a hint object
    _, reward, terminated, _, info = env.step(env.ask_action("direction"))
    assert not info["last_action_success"] and "no target to ask about" in info["error_message"]
    assert reward == env.question_cost and not terminated and info["questions_asked"] == 0


def test_the_same_seed_gives_the_same_episodes_and_observations():
    runs = []
    for _ in range(2):
        with VdnEnv(**SMALL) as e:
            episodes, frames = [], []
            for k in range(3):
                obs, info = e.reset(seed=21) if k == 0 else e.reset()
                episodes.append(e.episode)
                rng = np.random.default_rng(k)
                for _ in range(4):
                    step = e.step(int(rng.integers(13)))
                    frames.append((step[0], step[1]))
                    if step[2] or step[3]:
                        break
            runs.append((episodes, frames, e.reset(seed=21, options={"episode_index": 2})[1]["episode_id"]))
    (ep_a, fr_a, third_a), (ep_b, fr_b, third_b) = runs
    assert ep_a == ep_b and len({e.episode_id for e in ep_a}) == 3 and third_a == third_b == ep_a[2].episode_id
    for (obs_a, r_a), (obs_b, r_b) in zip(fr_a, fr_b, strict=True):
        assert r_a == r_b and all(np.array_equal(obs_a[k], obs_b[k]) for k in obs_a)


def test_async_vector_env_with_two_spawned_workers_steps():
    kwargs = {**SMALL, "max_steps": 40}
    envs = AsyncVectorEnv([partial(VdnEnv, **kwargs)] * 2, context="spawn")
    try:
        obs, infos = envs.reset(seed=0)
        assert obs["rgb"].shape == (2, 32, 32, 3) and obs["dialog"].shape == (2, 160)
        assert infos["episode_id"][0] != infos["episode_id"][1]  # seeds 0 and 1
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(150):
            obs, rewards, terminated, truncated, infos = envs.step(rng.integers(13, size=2))
            assert obs in envs.observation_space and np.isfinite(rewards).all()
            done = terminated | truncated
            if done.any():
                assert infos["_metrics"][done].all()
            ended += int(done.sum())
        assert ended > 2
    finally:
        envs.close()


def test_ppo_learns_on_it_with_the_multi_input_policy():
    env = gym.make(VDN_ENV_ID, **{**SMALL, "width": 64, "height": 64}, max_steps=20)  # SB3's CNN takes 36 px up
    model = PPO("MultiInputPolicy", env, n_steps=32, batch_size=16, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=64)
    assert model.num_timesteps == 64
    action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
    assert env.action_space.contains(int(action))
    env.close()


def test_evaluate_scores_policies_with_the_evaluations_metrics():
    with VdnEnv(**SMALL, max_steps=30) as e:
        scores, best = evaluate(e, ShortestPathPolicy(e), episodes=3, seed=0)
        assert (best["episodes"], best["success"], best["spl"], best["questions_per_episode"]) == (3, 1.0, 1.0, 0.0)
        again, _ = evaluate(e, ShortestPathPolicy(e), episodes=3, seed=0)
        assert again == scores
        _, floor = evaluate(e, RandomPolicy(e, seed=0), episodes=3, seed=0)
        assert floor["spl"] < 1.0 and floor["questions_per_episode"] > 0


def test_the_seen_evaluation_splits_pose_other_episodes_than_train_on_its_floor_plans():
    def first_episodes(split: str) -> list:
        with VdnEnv(scenes=RoomScenes(("Bathroom",), split=split, seeds=(2, 4)), width=32, height=32) as e:
            return [e.reset(seed=5, options={"episode_index": k})[1]["episode_id"] for k in range(4)]

    train, seen, tests = first_episodes("train"), first_episodes("valid_seen"), first_episodes("tests_seen")
    assert not set(train) & set(seen) and not set(train) & set(tests) and not set(seen) & set(tests)
    assert first_episodes("valid_unseen") != seen  # the unseen split draws as it did (its own style)
    assert train == first_episodes("train")


def test_a_pose_seen_again_is_not_drawn_again_and_its_frame_is_the_same_bytes(monkeypatch):
    from moca_sim.sim import render

    draws = []
    real = render.SceneRenderer.rgb
    monkeypatch.setattr(render.SceneRenderer, "rgb", lambda self, *a, **k: draws.append(1) or real(self, *a, **k))
    left, down = MOVES.index("RotateLeft"), MOVES.index("LookDown")
    with VdnEnv(**SMALL) as env:
        env.reset(seed=4)
        start = env.sim.pose
        assert len(draws) == 1   # the start's frame alone: building, drawing the episode and standing rendered none
        frames = [step[0]["rgb"] for step in walk(env, [left] * 4)]
        assert env.sim.pose == start and len(draws) == 4   # the fourth turn is back at the start: remembered
        sim = env.sim
        assert all(f.flags.writeable for f in frames) and not env.frame_at().flags.writeable  # observations: copies
        fresh = sim.renderer.rgb(sim.data, start.view(sim.config.eye_height))   # (the fifth draw)
        np.testing.assert_array_equal(frames[-1], fresh)
        below = start.after("LookDown")
        elsewhere = env.frame_at(below)   # another pose's frame: drawn there, and the agent put back
        assert env.sim.pose == start and len(draws) == 6
        obs = env.step(down)[0]
        assert env.sim.pose == below and len(draws) == 6   # looked there: the frame was drawn already
        np.testing.assert_array_equal(obs["rgb"], elsewhere)
        env.reset(seed=4)   # the same scene and episode again: every frame it shows was drawn before
        before = len(draws)
        walk(env, [left] * 3)
        assert len(draws) == before
