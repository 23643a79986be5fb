"""The Gymnasium and dm_env adapters: API checkers, seeding, episode ends, reward and errors."""

import warnings

import dm_env
import gymnasium as gym
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env

from moca_sim.envs import ENV_ID, MAX_EPISODE_STEPS
from moca_sim.envs.dm_env_adapter import AlfredDmEnv
from moca_sim.envs.gym_env import AlfredEnv
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.scene import generate_scene
from moca_sim.sim.actions import ACTIONS
from moca_sim.sim.simulator import EpisodeFinishedError

SMALL = {"room_types": ("Bathroom",), "width": 64, "height": 64}
NO_MASK = np.zeros((64, 64), dtype=bool)


def act(name: str, mask: np.ndarray = NO_MASK) -> dict:
    """The action dict for action ``name``."""
    return {"action": ACTIONS.index(name), "mask": mask}


@pytest.fixture
def env():
    with AlfredEnv(**SMALL, step_penalty=-0.01, failure_penalty=-0.1) as e:
        yield e


def test_check_env_passes_without_warnings():
    made = gym.make(ENV_ID, **SMALL, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(made.unwrapped)
    made.close()
    assert [str(w.message) for w in caught] == []


def test_make_applies_the_step_limit():
    assert gym.spec(ENV_ID).max_episode_steps == MAX_EPISODE_STEPS == 1000
    made = gym.make(ENV_ID, **SMALL, max_episode_steps=3, step_penalty=-0.5)
    made.reset(seed=0)
    results = [made.step(act("RotateLeft")) for _ in range(3)]
    assert [r[3] for r in results] == [False, False, True]  # truncated by TimeLimit
    assert all(r[1] == -0.5 for r in results) and not any(r[2] for r in results)
    made.close()


def test_seeds_pick_the_episode_deterministically(env):
    first, info = env.reset(seed=7)
    again, info_again = env.reset(seed=7)
    other, info_other = env.reset(seed=8)
    np.testing.assert_array_equal(first["rgb"], again["rgb"])
    assert info == info_again and info["scene_id"].startswith("Bathroom_")
    assert info_other["scene_id"] != info["scene_id"] and not np.array_equal(first["rgb"], other["rgb"])
    assert info["pose"].horizon == 30 and info["last_action_success"] and info["error_message"] == ""


def test_reset_options_choose_the_scene(env):
    _, info = env.reset(seed=1, options={"room_type": "Bathroom", "scene_seed": 5})
    assert info["scene_id"] == "Bathroom_5_seen"
    spec = generate_scene("Bathroom", 6, "unseen")
    obs, info = env.reset(seed=1, options={"scene": spec})
    assert info["scene_id"] == spec.scene_id and obs["rgb"].shape == (64, 64, 3)
    with pytest.raises(UnknownNameError, match="'scene_id'.*room_type, scene, scene_seed"):
        env.reset(options={"scene_id": "Bathroom_5_seen"})
    with pytest.raises(InvalidValueError, match="not both"):
        env.reset(options={"scene": spec, "scene_seed": 3})


def test_stop_terminates_and_ends_the_episode(env):
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(act("Stop"))
    assert terminated and not truncated and reward == -0.01 and info["last_action"] == "Stop"
    assert obs in env.observation_space
    with pytest.raises(EpisodeFinishedError):
        env.step(act("RotateLeft"))


def test_ten_failed_actions_truncate(env):
    env.reset(seed=0)
    assert env.step(act("RotateRight"))[1] == -0.01
    for k in range(1, 11):
        _, reward, terminated, truncated, info = env.step(act("PickupObject"))  # an empty mask
        assert not info["last_action_success"] and info["error_message"].startswith("Bad interact mask")
        assert reward == pytest.approx(-0.11) and info["failures"] == k and not terminated
        assert truncated == (k == 10)


def test_bad_actions_name_the_problem(env):
    env.reset(seed=0)
    with pytest.raises(InvalidValueError, match="13"):
        env.step({"action": 13, "mask": NO_MASK})
    with pytest.raises(InvalidValueError, match=r"\(64, 64\).*\(3, 3\)"):
        env.step({"action": 0, "mask": np.zeros((3, 3), bool)})
    with pytest.raises(InvalidValueError, match="keys"):
        env.step({"action": 0})


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"room_types": ("Garage",)}, "'Garage'"),
        ({"room_types": "Bathroom"}, "'Bathroom'"),
        ({"room_types": ()}, "()"),
        ({"style_split": "novel"}, "'novel'"),
        ({"width": 0}, "0"),
        ({"height": 5000}, "5000"),
        ({"max_failures": 0}, "0"),
        ({"step_penalty": float("nan")}, "nan"),
        ({"failure_penalty": 0.5}, "0.5"),
        ({"render_mode": "human"}, "'human'"),
    ],
)
def test_bad_constructor_values_are_named(kwargs, named):
    with pytest.raises((ValueError, KeyError)) as caught:
        AlfredEnv(**kwargs)
    assert named in str(caught.value)


def test_dm_env_step_types_and_discounts():
    with AlfredDmEnv(seed=3, **SMALL, max_failures=2, max_steps=3) as env:
        step = env.reset()
        assert step.first() and step.reward is None and step.discount is None
        env.observation_spec()["rgb"].validate(step.observation["rgb"])
        steps = [env.step(act("RotateLeft")) for _ in range(3)]  # max_steps: truncation
        assert [s.step_type for s in steps] == [dm_env.StepType.MID] * 2 + [dm_env.StepType.LAST]
        assert [s.discount for s in steps] == [1.0, 1.0, 1.0]
        assert env.step(act("Stop")).first()  # the action after LAST is ignored
        stop = env.step(act("Stop"))
        assert stop.last() and stop.discount == 0.0 and env.last_info["last_action"] == "Stop"
        env.reset()
        fails = [env.step(act("OpenObject")) for _ in range(2)]  # failure limit: truncation
        assert fails[0].mid() and fails[1].last() and fails[1].discount == 1.0
        assert "Bad interact mask" in env.last_info["error_message"]
    with pytest.raises(InvalidValueError, match="-1"):
        AlfredDmEnv(seed=-1)


class AlfredDmEnvContractTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own interface checks, with an action sequence that ends an episode."""

    def make_object_under_test(self):
        return AlfredDmEnv(seed=0, **SMALL)

    def make_action_sequence(self):
        for name in ("RotateLeft", "MoveAhead", "PickupObject", "Stop", "LookDown"):
            yield act(name)
