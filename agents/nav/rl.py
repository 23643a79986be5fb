"""RL on MocaSim/VDN-v0 with the libraries: stable-baselines3's A2C and sb3-contrib's TRPO, vectorised, with the
navigation policy as the features extractor (:mod:`agents.nav.sb3`), optionally started from an imitation
checkpoint (IL pre-training, then RL fine-tuning): ``moca-sim train nav-a2c|nav-trpo``.

The environment is VDN-v0 unchanged (its reward: geodesic progress, the success bonus, the question cost),
``n_envs`` copies (``vec``: in this process or one worker process each), the first resetting to episodes
0, 1, ... of ``seed``, the next of ``seed + 1``, ... (SB3 seeds worker i with seed + i). With ``data``, a navigation
dataset folder, each worker poses the dataset's ``env.split`` episodes instead of the sampler's, in an order
fixed by its seed (:class:`~agents.nav.env.DatasetEpisodes`), and validation uses the dataset's
``valid_split`` episodes where it has that split. The policy acts in the whole action space, questions included.

A run folder: ``log.csv`` and ``tensorboard/`` (:class:`agents.runs.TrainingLog`, one row per update:
``step`` (environment steps so far, all workers), ``updates``, ``episodes``, the means over the episodes
that ended since the last row of ``return``, ``length``, ``success``, ``spl``, ``goal_progress``, the
update's losses (A2C: ``policy_loss``, ``value_loss``, ``entropy_loss``; TRPO: ``policy_objective``,
``value_loss``, ``kl``), ``fps`` and ``seconds``); ``checkpoint.pt`` (kind ``nav-a2c`` / ``nav-trpo``: the
policy as a :class:`~agents.nav.policy.NavPolicy`, every ``save_every`` updates and at the end,
atomically) beside ``sb3.zip`` (the library's own save: optimiser and step count, which a run started
again resumes from) and ``metrics.json`` (with the greedy policy's summary on ``valid_episodes`` episodes of
``valid_split``). A resumed run continues from the saved step with its workers re-seeded at
``seed + step``: it does not repeat the stopped run's episodes, nor retrace them exactly (the library
does not save its environments' state).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from agents import runs
from agents.nav.agent import IL_KIND, WindowAgent
from agents.nav.config import TINY_ENV, TINY_POLICY, PolicySizes, check_resumable, named
from agents.nav.env import DatasetEpisodes, EnvConfig, check_dataset_split, valid_env
from agents.nav.policy import NavPolicy, NavPolicyConfig
from moca_sim.errors import InvalidValueError, UnknownNameError

ALGOS = ("a2c", "trpo")
SB3_FILE = "sb3.zip"
LOG_COLUMNS = ("step", "updates", "episodes", "return", "length", "success", "spl", "goal_progress", "policy_loss",
               "value_loss", "entropy_loss", "policy_objective", "kl", "fps", "seconds")
#: The library's logger keys of each log column.
_TRAIN_KEYS = {"policy_loss": "train/policy_loss", "value_loss": "train/value_loss",
               "entropy_loss": "train/entropy_loss", "policy_objective": "train/policy_objective",
               "kl": "train/kl_divergence_loss"}


@dataclass(frozen=True)
class RLConfig:
    """RL settings: ``timesteps`` environment steps in all (``max_steps``: stop a run sooner), ``n_envs`` workers
    of ``n_steps`` steps per update, the algorithm's coefficients (``target_kl``, ``critic_updates``,
    ``batch_size``, ``cg_steps`` (conjugate-gradient iterations) and ``sub_sampling`` (the policy step's share
    of the rollout: every ``sub_sampling``-th sample) are TRPO's; ``ent_coef`` A2C's), ``lr`` (A2C: RMSprop on
    everything; TRPO: the critic's Adam), ``init`` (a ``nav-il`` checkpoint to start from, or None)."""

    sizes: PolicySizes = field(default_factory=PolicySizes)
    env: EnvConfig = field(default_factory=EnvConfig)
    n_envs: int = 2
    vec: str = "subproc"
    n_steps: int = 16
    timesteps: int = 40_000
    max_steps: int | None = None
    lr: float = 7e-4
    gamma: float = 0.99
    gae_lambda: float = 1.0
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    target_kl: float = 0.01
    critic_updates: int = 10
    batch_size: int = 128
    cg_steps: int = 15
    sub_sampling: int = 1
    init: str | None = None
    save_every: int = 20
    valid_split: str | None = "valid_seen"
    valid_episodes: int = 20
    seed: int = 0
    data: str | None = None

    def __post_init__(self) -> None:
        if self.vec not in ("dummy", "subproc"):
            raise UnknownNameError("vectorisation", self.vec, ("dummy", "subproc"))


_TINY = dict(sizes=TINY_POLICY, env=TINY_ENV, n_envs=2, vec="dummy", timesteps=200, save_every=2,
             valid_episodes=2, seed=0)
#: Per algorithm: ``cpu`` (a 2-core machine, 40,000 steps: about an hour with another training beside it),
#: ``paper`` (8 workers, 2 M steps, the larger policy) and ``tiny`` (the tests).
CONFIGS = {
    "a2c": {
        "cpu": RLConfig(),
        "paper": RLConfig(sizes=PolicySizes(word_dim=256, hidden=512, channels=(32, 64, 64), frame_dim=256,
                                            action_dim=32), env=EnvConfig(size=128, max_steps=100), n_envs=8,
                          n_steps=20, timesteps=2_000_000, save_every=200, valid_episodes=100),
        "tiny": RLConfig(n_steps=10, lr=1e-3, **_TINY),
    },
    "trpo": {
        # The policy step on a quarter of the rollout, 10 CG iterations and 3 critic epochs: with sb3-contrib's
        # defaults (15 Hessian-vector products, each re-encoding every sample's 8 frames, then 10 critic epochs)
        # 512 steps took 611 s beside two other trainings, with these 115-120 s.
        "cpu": RLConfig(n_steps=256, lr=1e-3, gae_lambda=0.95, save_every=2, cg_steps=10, sub_sampling=4,
                        critic_updates=3),
        "paper": RLConfig(sizes=PolicySizes(word_dim=256, hidden=512, channels=(32, 64, 64), frame_dim=256,
                                            action_dim=32), env=EnvConfig(size=128, max_steps=100), n_envs=8,
                          n_steps=512, timesteps=2_000_000, lr=1e-3, gae_lambda=0.95, save_every=20,
                          valid_episodes=100),
        "tiny": RLConfig(n_steps=50, lr=1e-3, gae_lambda=0.95, batch_size=50, critic_updates=2, cg_steps=5,
                         sub_sampling=2, **_TINY),
    },
}
#: Fields a resumed run may change.
FREE = ("timesteps", "max_steps", "save_every", "valid_split", "valid_episodes", "vec")


def kind_of(algo: str) -> str:
    if algo not in ALGOS:
        raise UnknownNameError("RL algorithm", algo, ALGOS)
    return f"nav-{algo}"


def _algorithm(algo: str, config: RLConfig, venv, policy_config: NavPolicyConfig):
    """A fresh SB3 A2C or sb3-contrib TRPO model on ``venv``."""
    from agents.nav.sb3 import policy_kwargs

    common = dict(policy_kwargs=policy_kwargs(policy_config), n_steps=config.n_steps, gamma=config.gamma,
                  gae_lambda=config.gae_lambda, learning_rate=config.lr, seed=config.seed, device="cpu", verbose=0)
    if algo == "a2c":
        from stable_baselines3 import A2C

        return A2C("MultiInputPolicy", venv, ent_coef=config.ent_coef, vf_coef=config.vf_coef, **common)
    from sb3_contrib import TRPO

    from agents.nav.sb3 import SliceableDictRolloutBuffer

    return TRPO("MultiInputPolicy", venv, target_kl=config.target_kl, n_critic_updates=config.critic_updates,
                batch_size=config.batch_size, cg_max_steps=config.cg_steps, sub_sampling_factor=config.sub_sampling,
                rollout_buffer_class=SliceableDictRolloutBuffer, **common)


def _algorithm_class(algo: str):
    if algo == "a2c":
        from stable_baselines3 import A2C

        return A2C
    from sb3_contrib import TRPO

    return TRPO


def _callback(algo: str, config: RLConfig, out: Path, log, bar, state: dict, save):
    """The SB3 callback that logs each update's row, drives the progress bar and saves every ``save_every``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class NavCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self.returns = np.zeros(self.training_env.num_envs)
            self.lengths = np.zeros(self.training_env.num_envs, dtype=np.int64)
            self.ended: list[dict] = []
            self.rollouts = 0
            self.t0 = time.perf_counter()
            self.steps0 = self.num_timesteps

        def _on_step(self) -> bool:
            self.returns += self.locals["rewards"]
            self.lengths += 1
            for i, done in enumerate(self.locals["dones"]):
                if done:
                    m = self.locals["infos"][i].get("metrics") or {}
                    self.ended.append({"return": float(self.returns[i]), "length": int(self.lengths[i]),
                                       **{k: float(m[k]) for k in ("success", "spl", "goal_progress") if k in m}})
                    self.returns[i], self.lengths[i] = 0.0, 0
            bar.update(self.training_env.num_envs)
            return True

        def _on_rollout_start(self) -> None:
            if self.rollouts:
                self.row()

        def _on_rollout_end(self) -> None:
            self.rollouts += 1

        def _on_training_end(self) -> None:
            if self.rollouts:
                self.row()

        def row(self) -> None:
            now = time.perf_counter()
            state["seconds"] += now - self.t0
            fps = (self.num_timesteps - self.steps0) / max(now - self.t0, 1e-9)
            self.t0, self.steps0 = now, self.num_timesteps
            state["updates"] += 1
            state["timesteps"] = int(self.num_timesteps)
            state["episodes"] += len(self.ended)
            row = {"step": state["timesteps"], "updates": state["updates"], "episodes": state["episodes"],
                   "fps": f"{fps:.1f}", "seconds": f"{state['seconds']:.2f}"}
            for key in ("return", "length", "success", "spl", "goal_progress"):
                values = [e[key] for e in self.ended if key in e]
                if values:
                    row[key] = f"{np.mean(values):.4f}"
                    state["last"][key] = float(np.mean(values))
            logged = self.model.logger.name_to_value
            for column, key in _TRAIN_KEYS.items():
                if key in logged:
                    row[column] = f"{float(logged[key]):.6f}"
            self.ended = []
            log.write(row)
            if state["updates"] % config.save_every == 0:
                save(self.model)

    return NavCallback()


def _read_init(path: str, policy_config: NavPolicyConfig) -> dict:
    """The NavPolicy state of an imitation checkpoint for a policy of ``policy_config``, or a clear error."""
    ckpt = runs.read_checkpoint(path, IL_KIND)
    theirs = NavPolicyConfig(**ckpt["policy"])
    if theirs != policy_config:
        diff = {k: (v, getattr(policy_config, k)) for k, v in asdict(theirs).items()
                if _plain(v) != _plain(getattr(policy_config, k))}
        raise InvalidValueError(f"--init {path}: its policy differs from this config's in {diff} (theirs, ours); "
                                "train both with the same --config and --modality")
    return ckpt["model"]


def _plain(value):
    return list(value) if isinstance(value, (list, tuple)) else value


def train_rl(algo: str, out_dir: str | Path, config: RLConfig | str = "cpu", resume: bool = True,
             progress: bool = True) -> dict:
    """Train the navigation policy with ``algo`` (``a2c``: SB3's A2C; ``trpo``: sb3-contrib's TRPO) into
    ``out_dir`` (see the module doc); its final metrics. ``config`` is an :class:`RLConfig` or a name of
    ``CONFIGS[algo]``."""
    from stable_baselines3.common.logger import Logger
    from tqdm import tqdm

    from moca_sim.envs.vdn import navigation_vocab

    kind = kind_of(algo)
    config = named(CONFIGS[algo], config, kind)
    if config.data is not None:
        check_dataset_split(config.data, config.env.split)  # before anything is written
        config = replace(config, data=str(Path(config.data).resolve()))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path, zip_path = out / runs.CHECKPOINT, out / SB3_FILE
    resuming = resume and ckpt_path.exists()
    previous = runs.read_checkpoint(ckpt_path, kind) if resuming else None
    if previous:
        check_resumable(previous["config"], config, FREE, ckpt_path)
        if not zip_path.exists():
            raise InvalidValueError(f"{ckpt_path} has no {SB3_FILE} beside it to resume from; use --restart")
    venv = _venv(config)
    policy_config = NavPolicyConfig(n_actions=int(venv.action_space.n), vocab_size=len(navigation_vocab()),
                                    **asdict(config.sizes))
    state = {"timesteps": 0, "updates": 0, "episodes": 0, "seconds": 0.0, "last": {}}
    try:
        init_state = _read_init(config.init, policy_config) if config.init and not previous else None
        if previous:
            model = _algorithm_class(algo).load(zip_path, env=venv, device="cpu")
            state = dict(previous["state"])
            model.set_random_seed(config.seed + state["timesteps"])
        else:
            model = _algorithm(algo, config, venv, policy_config)
            if init_state is not None:
                from agents.nav.sb3 import load_into

                load_into(model.policy, init_state)
        model.set_logger(Logger(folder=None, output_formats=[]))

        def save(m) -> None:
            from agents.nav.sb3 import policy_state

            tmp = out / "sb3.tmp.zip"
            m.save(tmp)
            os.replace(tmp, zip_path)
            state["timesteps"] = int(m.num_timesteps)
            runs.save_atomic({"kind": kind, "model": policy_state(m.policy), "policy": policy_config.to_dict(),
                              "config": asdict(config), "state": state}, ckpt_path)

        total = config.timesteps if config.max_steps is None else min(config.timesteps, config.max_steps)
        done = int(model.num_timesteps)
        with (runs.TrainingLog(out, LOG_COLUMNS, state["timesteps"] if resuming else None) as log,
              tqdm(total=total, initial=min(done, total), disable=not progress, desc=kind, unit="step") as bar):
            if done < total:
                callback = _callback(algo, config, out, log, bar, state, save)
                model.learn(total - done, callback=callback, log_interval=None, reset_num_timesteps=not previous)
            save(model)
    finally:
        venv.close()
    policy = NavPolicy(policy_config)
    from agents.nav.sb3 import policy_state

    policy.load_state_dict(policy_state(model.policy))
    metrics = {"kind": kind, "timesteps": state["timesteps"], "updates": state["updates"],
               "episodes": state["episodes"], "train_seconds": round(state["seconds"], 1),
               "parameters": sum(p.numel() for p in policy.parameters()), "init": config.init,
               **{f"train_{k}": v for k, v in state["last"].items()}}
    if config.data is not None:
        metrics |= {"data": config.data, "data_split": config.env.split}
    if config.valid_split:
        summary = evaluate_policy(policy, config.env.with_split(config.valid_split), config.valid_episodes,
                                  config.seed, window=True, data=config.data)
        metrics |= {f"valid_{k}": summary[k] for k in ("success", "spl", "goal_progress")}
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def _venv(config: RLConfig):
    from agents.nav.sb3 import make_venv

    return make_venv(config.env, config.sizes.window, config.n_envs, config.vec, config.data)


def evaluate_policy(policy: NavPolicy, env_config: EnvConfig, episodes: int, seed: int, window: bool,
                    data: str | None = None) -> dict:
    """The greedy policy's summary on ``episodes`` episodes (``moca_sim.envs.vdn.evaluate``; with ``data``, the
    dataset's episodes of ``env_config.split``, at most as many as it has, where it has that split)."""
    from agents.nav.agent import RecurrentAgent
    from moca_sim.envs.vdn import evaluate

    env = valid_env(env_config, env_config.split, data)
    episodes = min(episodes, len(env)) if isinstance(env, DatasetEpisodes) else episodes
    try:
        _, summary = evaluate(env, WindowAgent(policy) if window else RecurrentAgent(policy), episodes, seed)
    finally:
        env.close()
    return summary


def with_overrides(config: RLConfig, **changes) -> RLConfig:
    """``config`` with the given fields changed (None: unchanged); ``modality`` goes to its sizes, ``split``
    to its environment."""
    changes = {k: v for k, v in changes.items() if v is not None}
    if "modality" in changes:
        config = replace(config, sizes=replace(config.sizes, modality=changes.pop("modality")))
    if "split" in changes:
        config = replace(config, env=config.env.with_split(changes.pop("split")))
    return replace(config, **changes)

