"""What the navigation trainers' configs share: the policy's sizes, the environment, and reading a config back."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields

import gymnasium

from agents.nav.env import EnvConfig
from agents.nav.policy import NavPolicyConfig
from moca_sim.errors import InvalidValueError, UnknownNameError


@dataclass(frozen=True)
class PolicySizes:
    """The policy's variant and sizes (:class:`~agents.nav.policy.NavPolicyConfig` less what the environment
    fixes: its action count and vocabulary)."""

    modality: str = "both"
    word_dim: int = 32
    hidden: int = 64
    channels: tuple[int, int, int] = (16, 32, 32)
    frame_dim: int = 64
    action_dim: int = 16
    window: int = 8

    def for_env(self, env: gymnasium.Env) -> NavPolicyConfig:
        """The full policy config for ``env`` (its Discrete size and its vocabulary's)."""
        return NavPolicyConfig(n_actions=int(env.action_space.n), vocab_size=len(env.unwrapped.vocab),
                               **dataclasses.asdict(self))


#: The tiny policy tests use.
TINY_POLICY = PolicySizes(word_dim=8, hidden=16, channels=(4, 8, 8), frame_dim=16, action_dim=4, window=3)
#: The tiny environment tests use: two kitchen floor plans (so that counterfactual interpolation has a second scene to
#: draw from), 40×40 frames, episodes of at most 30 actions.
TINY_ENV = EnvConfig(room_types=("Kitchen",), scene_seeds=(0, 2), size=40, max_steps=30)


def from_dict(cls: type, data: dict):
    """A config dataclass ``cls`` from its ``asdict`` form (nested ``env`` and ``sizes`` included)."""
    kwargs = dict(data)
    if "env" in kwargs:
        kwargs["env"] = EnvConfig(**kwargs["env"])
    if "sizes" in kwargs:
        kwargs["sizes"] = PolicySizes(**kwargs["sizes"])
    return cls(**kwargs)


def named(configs: dict, name: object, what: str):
    """``configs[name]`` (a config by name, e.g. ``cpu``), or an error listing the names."""
    if isinstance(name, str) and name in configs:
        return configs[name]
    if dataclasses.is_dataclass(name):
        return name
    raise UnknownNameError(f"{what} config", str(name), tuple(configs))


def check_resumable(previous: dict, config, free: tuple[str, ...], path) -> None:
    """A resumed run must have been trained with ``config`` but for the ``free`` fields (schedule lengths)."""
    current = dataclasses.asdict(config)
    for f in fields(config):
        if f.name in free:
            continue
        if _plain(previous.get(f.name)) != _plain(current[f.name]):
            raise InvalidValueError(f"{path} was trained with {f.name}={previous.get(f.name)!r}, not "
                                    f"{current[f.name]!r}; use the same settings, --restart, or another --out")


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
