"""The navigation policy inside stable-baselines3 / sb3-contrib: a history wrapper, a features extractor and
the weight transfer both ways.

SB3's A2C and sb3-contrib's TRPO train feed-forward policies (only RecurrentPPO is recurrent, and it is
PPO). So the observation carries the history the LSTM needs: :class:`HistoryWrapper` (over MocaSim/VDN-v0,
unchanged) adds the last ``window`` frames and previous actions (:class:`~agents.nav.policy.History`), and
:class:`NavExtractor` runs the shared :class:`~agents.nav.policy.NavCore` from a zero state over that
window; SB3's ``action_net`` and ``value_net`` (``net_arch=[]``: linear, straight on the feature) are the
policy's action and value heads. The weights are those of :class:`~agents.nav.policy.NavPolicy`, so an
imitation checkpoint starts RL whole (:func:`load_into`) and an RL run's policy is saved back as a
NavPolicy (:func:`policy_state`).
"""

from __future__ import annotations

import functools

import gymnasium
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from agents.nav.env import EnvConfig
from agents.nav.policy import History, NavCore, NavPolicyConfig


class HistoryWrapper(gymnasium.Wrapper):
    """VDN-v0's observation with the last ``window`` steps: ``rgb`` (K, H, W, 3), ``prev_action`` and ``valid``
    (K,), and the current ``instruction`` and ``dialog`` (actions, rewards and info unchanged)."""

    def __init__(self, env: gymnasium.Env, window: int):
        super().__init__(env)
        inner = env.observation_space
        n = int(env.action_space.n)
        h, w, _ = inner["rgb"].shape
        self.history = History(window, n)
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (window, h, w, 3), np.uint8),
            "prev_action": spaces.Box(0, n + 1, (window,), np.int64),
            "valid": spaces.Box(0.0, 1.0, (window,), np.float32),
            "instruction": inner["instruction"],
            "dialog": inner["dialog"],
        })

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.history.reset(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.history.push(int(np.asarray(action).item()), obs), reward, terminated, truncated, info


def make_env(env_config: EnvConfig, window: int, data: str | None = None) -> gymnasium.Env:
    """One wrapped environment (a top-level function, so that subprocess workers can pickle it); with ``data``,
    posing that navigation dataset's episodes (:class:`~agents.nav.env.DatasetEpisodes`)."""
    return HistoryWrapper(env_config.make(data), window)


def make_venv(env_config: EnvConfig, window: int, n_envs: int, vec: str = "dummy", data: str | None = None):
    """``n_envs`` wrapped environments as an SB3 VecEnv: ``dummy`` (in this process) or ``subproc`` (one worker
    process each, started by ``forkserver`` so that no worker inherits a rendering context); ``data``: a
    navigation dataset whose ``env_config.split`` episodes they pose instead of their sampler's."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [functools.partial(make_env, env_config, window, data) for _ in range(n_envs)]
    if vec == "subproc" and n_envs > 1:
        return SubprocVecEnv(fns, start_method="forkserver")
    return DummyVecEnv(fns)


class NavExtractor(BaseFeaturesExtractor):
    """SB3 features extractor: :meth:`NavCore.window` over a :class:`HistoryWrapper` observation."""

    def __init__(self, observation_space: spaces.Dict, config: dict):
        policy_config = NavPolicyConfig(**config)
        super().__init__(observation_space, features_dim=policy_config.hidden)
        self.core = NavCore(policy_config)

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.core.window(observations)


def policy_kwargs(config: NavPolicyConfig) -> dict:
    """SB3 ``policy_kwargs``: the extractor, linear heads on its feature, PyTorch's own initialisation."""
    return {"features_extractor_class": NavExtractor, "features_extractor_kwargs": {"config": config.to_dict()},
            "net_arch": {"pi": [], "vf": []}, "ortho_init": False, "share_features_extractor": True}


def load_into(sb3_policy, state: dict) -> None:
    """Put a :class:`~agents.nav.policy.NavPolicy` state dict into an SB3 policy built by :func:`policy_kwargs`."""
    def part(prefix: str) -> dict:
        return {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}

    sb3_policy.features_extractor.core.load_state_dict(part("core."))
    sb3_policy.action_net.load_state_dict(part("action_head."))
    sb3_policy.value_net.load_state_dict(part("value_head."))


def policy_state(sb3_policy) -> dict:
    """The SB3 policy's weights as a :class:`~agents.nav.policy.NavPolicy` state dict."""
    out = {f"core.{k}": v.detach().clone() for k, v in sb3_policy.features_extractor.core.state_dict().items()}
    out |= {f"action_head.{k}": v.detach().clone() for k, v in sb3_policy.action_net.state_dict().items()}
    out |= {f"value_head.{k}": v.detach().clone() for k, v in sb3_policy.value_net.state_dict().items()}
    return out


class SliceableObservations(dict):
    """A batch of dict observations that a slice indexes row-wise (``obs[::4]``: every 4th sample of each key);
    a key indexes it as a dict."""

    def __getitem__(self, key):
        if isinstance(key, slice):
            return SliceableObservations({k: v[key] for k, v in self.items()})
        return super().__getitem__(key)


class SliceableDictRolloutBuffer(DictRolloutBuffer):
    """SB3's DictRolloutBuffer whose samples' observations are :class:`SliceableObservations`.

    sb3-contrib's TRPO takes its policy step on ``rollout_data.observations[::sub_sampling_factor]``, which a
    plain dict cannot answer (``TypeError: unhashable type: 'slice'``); with this buffer ``sub_sampling_factor``
    works on dict observations, the samples otherwise unchanged."""

    def _get_samples(self, batch_inds, env=None):
        samples = super()._get_samples(batch_inds, env)
        return samples._replace(observations=SliceableObservations(samples.observations))
