"""Seq2Seq imitation of the shortest-path teacher (R2R's baselines), resumably: ``moca-sim train nav-il``.

Each optimiser step rolls out ``batch_episodes`` episodes of the environment's own sampler (MocaSim/VDN-v0 on
the ``env`` split's scenes: episode ``step × batch_episodes + b`` of ``seed``, so a step's episodes are a pure
function of (seed, step); with ``data``, a navigation dataset folder, episode ``k`` of ``seed`` is instead a
record of the dataset's ``env.split`` split, every record once per pass in an order fixed by (seed, pass):
:class:`~agents.nav.env.DatasetEpisodes`) and labels every state with :func:`~agents.nav.env.teacher_action`,
the first action of a shortest path from there. ``forcing``: ``teacher`` walks the teacher's actions (the
previous-action input is the teacher's), ``student`` samples each action from the policy (R2R's student
forcing: the states are the policy's own, the labels still the teacher's; the sampling of step s is a pure
function of (seed, s)). The loss is the cross-entropy of the action logits at every step, over the
environment's whole action space (the teacher never asks, so the questions are pushed down; RL may learn them
back). Adam, gradients clipped at ``grad_clip``.

A run folder: ``log.csv`` and ``tensorboard/`` (:class:`agents.runs.TrainingLog`: ``step, episodes, loss,
accuracy, lr, seconds``; every ``valid_every`` steps ``valid_success``, ``valid_spl``, ``valid_goal_progress``
of the greedy policy on ``valid_episodes`` episodes of ``valid_split``, through
``moca_sim.envs.vdn.evaluate``; with ``data``, on the dataset's ``valid_split`` episodes, at most
``valid_episodes`` of them, where it has that split, else on the sampler's), ``checkpoint.pt`` (kind
``nav-il``, every ``save_every`` steps and at the end, atomically) and ``metrics.json``. A run started again
continues from its checkpoint exactly.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from agents import runs
from agents.nav.agent import IL_KIND, RecurrentAgent
from agents.nav.config import TINY_ENV, TINY_POLICY, PolicySizes, check_resumable, named
from agents.nav.env import DatasetEpisodes, EnvConfig, check_dataset_split, teacher_action, valid_env
from agents.nav.policy import NavPolicy, NavPolicyConfig, as_tensors
from moca_sim.errors import InvalidValueError, UnknownNameError

FORCING = ("teacher", "student")
LOG_COLUMNS = ("step", "episodes", "loss", "accuracy", "lr", "seconds", "valid_success", "valid_spl",
               "valid_goal_progress")
#: Random streams: the student's sampling.
_STUDENT = 0


@dataclass(frozen=True)
class ILConfig:
    """Imitation settings; ``steps`` optimiser steps of ``batch_episodes`` episodes each (``max_steps``, None or
    fewer, stops a run early: a later run with more continues)."""

    sizes: PolicySizes = field(default_factory=PolicySizes)
    env: EnvConfig = field(default_factory=EnvConfig)
    forcing: str = "teacher"
    batch_episodes: int = 4
    lr: float = 1e-3
    grad_clip: float = 5.0
    steps: int = 1000
    max_steps: int | None = None
    valid_split: str | None = "valid_seen"
    valid_every: int = 100
    valid_episodes: int = 20
    save_every: int = 25
    seed: int = 0
    data: str | None = None
    #: A ``speaker`` checkpoint: add ``augment_episodes`` speaker-labelled episodes to each batch
    #: (:mod:`agents.speaker.augment`; None: ``batch_episodes``).
    augment: str | None = None
    augment_episodes: int | None = None
    #: ``interp`` or ``rerender``: add the counterfactual term, weighted ``cf_weight`` (α/(1−α); None: 5), and with
    #: ``rl_weight`` λ (None: 0) the A2C terms (IL+RL) of :mod:`agents.counterfactual.objective`.
    counterfactual: str | None = None
    cf_weight: float | None = None
    rl_weight: float | None = None

    def __post_init__(self) -> None:
        if self.forcing not in FORCING:
            raise UnknownNameError("forcing", self.forcing, FORCING)


#: Sized for a 2-core CPU: the small policy, batches of 4 episodes, 1,000 steps (about 30 minutes with another
#: training beside it).
CPU = ILConfig()
#: R2R's Seq2Seq settings: hidden 512, word embedding 256, batches of 100 episodes, 20,000 steps, student forcing,
#: Adam 1e-4 (meant for a GPU and many environment workers).
PAPER = ILConfig(sizes=PolicySizes(word_dim=256, hidden=512, channels=(32, 64, 64), frame_dim=256, action_dim=32),
                 env=EnvConfig(size=128, max_steps=100), forcing="student", batch_episodes=100, lr=1e-4,
                 steps=20000, valid_every=500, valid_episodes=100, save_every=100)
#: A few steps in two kitchen floor plans at 40×40 (the tests).
TINY = ILConfig(sizes=TINY_POLICY, env=TINY_ENV, batch_episodes=2, lr=3e-3, steps=40, valid_every=20,
                valid_episodes=2, save_every=10)
CONFIGS = {"cpu": CPU, "paper": PAPER, "tiny": TINY}
#: Fields a resumed run may change.
FREE = ("steps", "max_steps", "valid_split", "valid_every", "valid_episodes", "save_every")
#: The log's further columns with a counterfactual or RL term.
CF_COLUMNS = ("cf_loss", "rl_loss", "rl_cf_loss")


def rollout(env, policy: NavPolicy, indices: list[int], seed: int, forcing: str,
            generator: torch.Generator | None = None) -> dict:
    """Episodes ``indices`` of ``seed`` walked by the teacher or sampled from ``policy`` (see the module doc),
    padded into a batch: ``rgb`` (B, T, H, W, 3), ``prev_action``, ``target``, ``valid`` (B, T), ``instruction``
    (B, L), ``dialog`` (B, T, D), and ``metrics`` (each episode's)."""
    episodes, metrics = [], []
    for k in indices:
        obs, info = env.reset(seed=seed, options={"episode_index": int(k)})
        steps: dict[str, list] = {"rgb": [], "prev_action": [], "target": [], "dialog": []}
        prev, state, done = policy.config.start, policy.core.initial_state(1), False
        while not done:
            target = teacher_action(env)
            steps["rgb"].append(obs["rgb"])
            steps["prev_action"].append(prev)
            steps["target"].append(target)
            steps["dialog"].append(obs["dialog"])
            if forcing == "teacher":
                action = target
            else:
                with torch.no_grad():
                    o = as_tensors(obs)
                    keys, mask = policy.core.tokens(o["instruction"], o["dialog"])
                    feature, state = policy.core.step(policy.core.frames(o["rgb"]), torch.tensor([prev]), keys, mask,
                                                      state)
                    probs = policy.action_head(feature).softmax(-1)
                action = int(torch.multinomial(probs[0], 1, generator=generator))
            instruction = obs["instruction"]
            obs, _, terminated, truncated, info = env.step(action)
            prev, done = action, terminated or truncated
        episodes.append((steps, instruction))
        metrics.append(info["metrics"])
    t = max(len(s["target"]) for s, _ in episodes)
    b = len(episodes)
    frame = episodes[0][0]["rgb"][0]
    batch = {"rgb": np.zeros((b, t, *frame.shape), np.uint8), "prev_action": np.zeros((b, t), np.int64),
             "target": np.zeros((b, t), np.int64), "valid": np.zeros((b, t), np.float32),
             "dialog": np.zeros((b, t, len(episodes[0][0]["dialog"][0])), np.int64),
             "instruction": np.stack([i for _, i in episodes])}
    for i, (s, _) in enumerate(episodes):
        n = len(s["target"])
        batch["rgb"][i, :n] = np.stack(s["rgb"])
        batch["prev_action"][i, :n] = s["prev_action"]
        batch["prev_action"][i, n:] = policy.config.pad
        batch["target"][i, :n] = s["target"]
        batch["valid"][i, :n] = 1.0
        batch["dialog"][i, :n] = np.stack(s["dialog"])
    out = {k: torch.as_tensor(v) for k, v in batch.items()}
    out["metrics"] = metrics
    return out


def imitation_loss(policy: NavPolicy, batch: dict) -> tuple[torch.Tensor, float]:
    """The mean cross-entropy over the batch's real steps, and the action accuracy there."""
    logits, _, _ = policy.unroll(batch["rgb"], batch["prev_action"], batch["instruction"], batch["dialog"],
                                 batch["valid"])
    valid = batch["valid"].bool()
    loss = torch.nn.functional.cross_entropy(logits[valid], batch["target"][valid])
    accuracy = float((logits[valid].argmax(-1) == batch["target"][valid]).float().mean())
    return loss, accuracy


def validate(policy: NavPolicy, env_config: EnvConfig, split: str, episodes: int, seed: int,
             data: str | None = None) -> dict:
    """The greedy recurrent policy's summary on ``episodes`` episodes of ``split`` (``moca_sim.envs.vdn.evaluate``;
    with ``data``, the dataset's episodes of ``split``, at most as many as it has, where it has that split)."""
    from moca_sim.envs.vdn import evaluate

    env = valid_env(env_config, split, data)
    episodes = min(episodes, len(env)) if isinstance(env, DatasetEpisodes) else episodes
    try:
        was = policy.training
        _, summary = evaluate(env, RecurrentAgent(policy), episodes, seed)
        policy.train(was)
    finally:
        env.close()
    return summary


def train_il(out_dir: str | Path, config: ILConfig | str = "cpu", resume: bool = True, progress: bool = True) -> dict:
    """Train the navigation policy by imitation into ``out_dir`` (see the module doc); its final metrics.
    ``config`` is an :class:`ILConfig` or a name of :data:`CONFIGS`."""
    from tqdm import tqdm

    config = named(CONFIGS, config, "nav-il")
    if config.data is not None:
        check_dataset_split(config.data, config.env.split)  # before anything is written
        config = replace(config, data=str(Path(config.data).resolve()))
    extended = config.counterfactual is not None or bool(config.rl_weight)
    if config.counterfactual is not None:
        from agents.counterfactual.objective import check_mode

        check_mode(config.counterfactual, config.env, config.data)  # before anything is written
    if config.augment is not None:
        runs.read_checkpoint(config.augment, "speaker")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / runs.CHECKPOINT
    resuming = resume and ckpt_path.exists()
    previous = runs.read_checkpoint(ckpt_path, IL_KIND) if resuming else None
    if previous:
        check_resumable(previous["config"], config, FREE, ckpt_path)
    torch.manual_seed(config.seed)
    env = config.env.make(config.data)
    extra = augmenter = None
    if extended:
        from agents.counterfactual.objective import CF_WEIGHT, Counterfactuals, ResetLog

        env = ResetLog(env)
        extra = Counterfactuals(config.counterfactual, config.env, config.seed,
                                CF_WEIGHT if config.cf_weight is None else config.cf_weight, config.rl_weight or 0.0,
                                config.data)
    if config.augment is not None:
        from agents.speaker.augment import Augmenter

        augmenter = Augmenter(config.augment, config.env, config.seed,
                              config.augment_episodes or config.batch_episodes)
    policy_config = config.sizes.for_env(env)
    policy = NavPolicy(policy_config)
    optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr)
    state = {"step": 0, "episodes": 0, "seconds": 0.0, "loss": None, "accuracy": None}
    if previous:
        if NavPolicyConfig(**previous["policy"]) != policy_config:
            raise InvalidValueError(f"{ckpt_path} holds a policy for another environment or size "
                                    f"({previous['policy']}); use another --out")
        policy.load_state_dict(previous["model"])
        optimizer.load_state_dict(previous["optimizer"])
        state = dict(previous["state"])
    total = config.steps if config.max_steps is None else min(config.steps, config.max_steps)
    last_valid: dict = dict(previous.get("valid", {})) if previous else {}

    def save() -> None:
        runs.save_atomic({"kind": IL_KIND, "model": policy.state_dict(), "optimizer": optimizer.state_dict(),
                          "config": asdict(config), "policy": policy_config.to_dict(), "state": state,
                          "valid": last_valid}, ckpt_path)

    policy.train()
    try:
        with (runs.TrainingLog(out, LOG_COLUMNS + CF_COLUMNS * extended, state["step"] if resuming else None) as log,
              tqdm(total=total, initial=min(state["step"], total), disable=not progress, desc="nav-il",
                   unit="step") as bar):
            while state["step"] < total:
                t0 = time.perf_counter()
                step = state["step"]
                indices = [step * config.batch_episodes + b for b in range(config.batch_episodes)]
                generator = runs.seeded_generator(config.seed, _STUDENT, step)
                if extra is not None:
                    env.history.clear()
                batch = rollout(env, policy, indices, config.seed, config.forcing, generator)
                factual = batch
                if augmenter is not None:
                    from agents.speaker.augment import concat

                    batch = concat(batch, augmenter.batch(policy, step), policy_config.pad)
                loss, accuracy = imitation_loss(policy, batch)
                logged: dict = {}
                if extra is not None:
                    scenes, episodes = zip(*env.history[:len(indices)], strict=True)
                    term, logged = extra.loss(policy, env, factual, indices, step, list(scenes), list(episodes))
                    loss = loss + term
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
                optimizer.step()
                state["step"] += 1
                state["episodes"] += config.batch_episodes
                state["loss"], state["accuracy"] = loss.item(), accuracy
                state["seconds"] += time.perf_counter() - t0
                row = {"step": state["step"], "episodes": state["episodes"], "loss": f"{state['loss']:.6f}",
                       "accuracy": f"{accuracy:.4f}", "lr": f"{config.lr:.3g}", "seconds": f"{state['seconds']:.2f}"}
                row |= {k: f"{v:.6f}" for k, v in logged.items()}
                if config.valid_split and (state["step"] % config.valid_every == 0 or state["step"] == total):
                    summary = validate(policy, config.env, config.valid_split, config.valid_episodes, config.seed,
                                       config.data)
                    last_valid = {k: summary[k] for k in ("success", "spl", "goal_progress")}
                    row |= {f"valid_{k}": f"{v:.4f}" for k, v in last_valid.items()}
                log.write(row)
                bar.update(1)
                bar.set_postfix(loss=f"{state['loss']:.3f}", acc=f"{accuracy:.2f}")
                if state["step"] % config.save_every == 0:
                    save()
            save()
    finally:
        env.close()
        for part in (extra, augmenter):
            if part is not None:
                part.close()
    metrics = {"kind": IL_KIND, "step": state["step"], "episodes": state["episodes"], "loss": state["loss"],
               "accuracy": state["accuracy"], "train_seconds": round(state["seconds"], 1),
               "parameters": sum(p.numel() for p in policy.parameters()), "modality": config.sizes.modality,
               "forcing": config.forcing, **{f"valid_{k}": v for k, v in last_valid.items()}}
    if config.data is not None:
        metrics |= {"data": config.data, "data_split": config.env.split, "data_episodes": len(env)}
    metrics |= {k: getattr(config, k) for k in ("augment", "counterfactual", "cf_weight", "rl_weight")
                if getattr(config, k) is not None}
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def with_overrides(config: ILConfig, **changes) -> ILConfig:
    """``config`` with the given fields changed (None: unchanged); ``modality`` goes to its sizes."""
    changes = {k: v for k, v in changes.items() if v is not None}
    if "modality" in changes:
        config = replace(config, sizes=replace(config.sizes, modality=changes.pop("modality")))
    if "split" in changes:
        config = replace(config, env=config.env.with_split(changes.pop("split")))
    if "instruction_style" in changes:
        config = replace(config, env=replace(config.env, instruction_style=changes.pop("instruction_style")))
    return replace(config, **changes)
