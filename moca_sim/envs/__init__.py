"""Gymnasium and dm_env adapters of the simulator.

Importing this package has one side effect: it registers two Gymnasium ids, by string entry
points: :data:`ENV_ID` (``MocaSim/ALFRED-v0``), :class:`moca_sim.envs.gym_env.AlfredEnv`, with
ALFRED's episode limit of 1,000 steps as ``max_episode_steps`` (so ``gymnasium.make`` wraps it in
``TimeLimit``), and :data:`VDN_ENV_ID` (``MocaSim/VDN-v0``), navigation with dialog,
:class:`moca_sim.envs.vdn.VdnEnv`, which truncates at its own ``max_steps`` (so that its last
``info`` carries the episode's metrics) and gets no ``TimeLimit``. Nothing else is imported:
MuJoCo loads only when an environment is made::

    import gymnasium as gym
    import moca_sim.envs

    env = gym.make("MocaSim/ALFRED-v0", data="data/small", split="train", width=64, height=64)
    obs, info = env.reset(seed=0)   # obs: rgb, goal and instruction token ids; info: the text, goal conditions

Without ``data`` each reset samples a fresh task and lets the expert solve it (seconds). The
dm_env form is :class:`moca_sim.envs.dm_env_adapter.AlfredDmEnv`; for RL libraries that take only
simple action spaces (stable-baselines3), wrap the environment in
:class:`moca_sim.envs.wrappers.GridTargets`.
"""

from __future__ import annotations

import gymnasium

from moca_sim.catalog.classes import alfred_tables

#: The Gymnasium id of the ALFRED-style environment.
ENV_ID = "MocaSim/ALFRED-v0"
#: The Gymnasium id of the navigation-with-dialog environment.
VDN_ENV_ID = "MocaSim/VDN-v0"
#: ALFRED's limit on the steps of one episode.
MAX_EPISODE_STEPS = int(alfred_tables()["simulator_settings"]["max_episode_length"])

if ENV_ID not in gymnasium.registry:  # importlib.reload must not register it twice
    gymnasium.register(id=ENV_ID, entry_point="moca_sim.envs.gym_env:AlfredEnv", max_episode_steps=MAX_EPISODE_STEPS)
if VDN_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=VDN_ENV_ID, entry_point="moca_sim.envs.vdn:VdnEnv")
