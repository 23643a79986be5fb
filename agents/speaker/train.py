"""Training the speaker on route instructions, resumably: ``moca-sim train speaker``.

The training set is ``train_episodes`` episodes of MocaSim/VDN-v0 with R2R-like route instructions
(``instruction_style="route"``) on the ``env`` split's scenes (episode ``k`` of ``seed``; with ``data``, a
navigation dataset folder, its ``env.split`` records, :class:`~agents.nav.env.DatasetEpisodes`), each walked by
the shortest-path teacher (:func:`~agents.nav.env.teacher_action`) with its frames recorded: the trajectory,
and the instruction the environment gives for it. Each optimiser step takes ``batch`` of them, every one once
per pass in an order fixed by (seed, pass); Adam on the words' cross-entropy, gradients clipped at ``grad_clip``.

At the end (and every ``valid_every`` steps) the speaker writes an instruction greedily for the first
``valid_episodes`` episodes of each of ``valid_splits`` (the dataset's where it has that split) and is scored
against the environment's (:mod:`agents.speaker.metrics`: BLEU-4 and CIDEr-D), on the training set's first
``valid_episodes`` too (``train_bleu4``). A run folder: ``log.csv`` and ``tensorboard/`` (``step, loss, lr,
seconds`` and the metrics), ``checkpoint.pt`` (kind ``speaker``) and ``metrics.json``; a run started again
continues from its checkpoint.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from agents import runs
from agents.nav.config import TINY_ENV, check_resumable, named
from agents.nav.env import EnvConfig, check_dataset_split, teacher_action, valid_env
from agents.speaker.metrics import language_metrics
from agents.speaker.model import Speaker, SpeakerConfig, stop_id
from moca_sim.errors import InvalidValueError

KIND = "speaker"
SPLITS = ("valid_seen", "valid_unseen")
LOG_COLUMNS = ("step", "loss", "lr", "seconds", "train_bleu4",
               *(f"{s}_{m}" for s in SPLITS for m in ("bleu4", "cider")))


@dataclass(frozen=True)
class SpeakerSizes:
    """The speaker's sizes (:class:`~agents.speaker.model.SpeakerConfig` less what the environment fixes)."""

    word_dim: int = 32
    hidden: int = 64
    channels: tuple[int, int, int] = (16, 32, 32)
    frame_dim: int = 64
    action_dim: int = 16
    max_words: int = 96

    def for_env(self, env) -> SpeakerConfig:
        return SpeakerConfig(n_actions=int(env.action_space.n), vocab_size=len(env.unwrapped.vocab), **asdict(self))


@dataclass(frozen=True)
class SpeakerTrainConfig:
    """Speaker training settings (see the module doc)."""

    sizes: SpeakerSizes = field(default_factory=SpeakerSizes)
    env: EnvConfig = field(default_factory=lambda: EnvConfig(instruction_style="route"))
    train_episodes: int = 400
    batch: int = 16
    lr: float = 1e-3
    grad_clip: float = 5.0
    steps: int = 3000
    max_steps: int | None = None
    valid_splits: tuple[str, ...] = SPLITS
    valid_every: int = 500
    valid_episodes: int = 50
    save_every: int = 100
    seed: int = 0
    data: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "valid_splits", tuple(self.valid_splits))
        if self.env.instruction_style != "route":
            raise InvalidValueError(f"the speaker learns route instructions: its env's instruction_style must be "
                                    f"'route', got {self.env.instruction_style!r}")
        if self.train_episodes < 1 or self.batch < 1:
            raise InvalidValueError(f"train_episodes and batch must be >= 1, got {self.train_episodes}, {self.batch}")


#: Sized for a 2-core CPU (about an hour).
CPU = SpeakerTrainConfig()
#: The speaker-follower's sizes (hidden 512, word embedding 256), for a GPU.
PAPER = SpeakerTrainConfig(sizes=SpeakerSizes(word_dim=256, hidden=512, channels=(32, 64, 64), frame_dim=256,
                                              action_dim=32),
                           env=EnvConfig(size=128, max_steps=100, instruction_style="route"), train_episodes=4000,
                           batch=64, lr=1e-4, steps=20000, valid_every=2000, valid_episodes=200, save_every=500)
#: A handful of episodes in one kitchen floor plan at 40×40 (the tests: it must overfit them).
TINY = SpeakerTrainConfig(sizes=SpeakerSizes(word_dim=16, hidden=64, channels=(4, 8, 8), frame_dim=16, action_dim=8,
                                             max_words=60),
                          env=replace(TINY_ENV, scene_seeds=(0, 1), instruction_style="route"), train_episodes=3,
                          batch=3, lr=5e-3, steps=400, valid_every=400, valid_episodes=2, save_every=100)
CONFIGS = {"cpu": CPU, "paper": PAPER, "tiny": TINY}
#: Fields a resumed run may change.
FREE = ("steps", "max_steps", "valid_splits", "valid_every", "valid_episodes", "save_every")


def walk(env, index: int, seed: int) -> dict:
    """Episode ``index`` of ``seed`` walked by the teacher: ``rgb`` (T, H, W, 3), ``actions`` (T,), the
    instruction's ``words`` (ids) and ``text``."""
    obs, info = env.reset(seed=seed, options={"episode_index": int(index)})
    frames, actions, done = [], [], False
    words = [int(w) for w in obs["instruction"] if w != 0]
    while not done:
        action = teacher_action(env)
        frames.append(obs["rgb"])
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    return {"rgb": np.stack(frames), "actions": np.asarray(actions, np.int64), "words": words,
            "text": info["instruction"]}


def pad(trajectories: list[dict]) -> dict[str, torch.Tensor]:
    """Trajectories padded into a batch: ``rgb`` (B, T, H, W, 3), ``actions``, ``valid`` (B, T), ``words`` (B, L)."""
    t = max(len(x["actions"]) for x in trajectories)
    length = max(max(len(x["words"]) for x in trajectories), 1)
    b = len(trajectories)
    rgb = np.zeros((b, t, *trajectories[0]["rgb"].shape[1:]), np.uint8)
    actions, valid = np.zeros((b, t), np.int64), np.zeros((b, t), np.float32)
    words = np.zeros((b, length), np.int64)
    for i, x in enumerate(trajectories):
        n = len(x["actions"])
        rgb[i, :n], actions[i, :n], valid[i, :n] = x["rgb"], x["actions"], 1.0
        words[i, :len(x["words"])] = x["words"]
    return {"rgb": torch.as_tensor(rgb), "actions": torch.as_tensor(actions), "valid": torch.as_tensor(valid),
            "words": torch.as_tensor(words)}


def score(speaker: Speaker, trajectories: list[dict], vocab) -> dict:
    """BLEU-4 and CIDEr-D of the speaker's greedy instructions against the trajectories' own."""
    was = speaker.training
    speaker.eval()
    batch = pad(trajectories)
    written = speaker.generate(batch["rgb"], batch["actions"], batch["valid"])
    speaker.train(was)
    candidates = [vocab.decode(w) for w in written]
    references = [[vocab.decode(x["words"])] for x in trajectories]
    return language_metrics(candidates, references)


def load_speaker(path: str | Path) -> tuple[Speaker, dict]:
    """The speaker of a ``speaker`` checkpoint (eval mode) and the checkpoint."""
    from moca_sim.envs.vdn import navigation_vocab

    ckpt = runs.read_checkpoint(path, KIND)
    speaker = Speaker(SpeakerConfig(**ckpt["speaker"]), stop_id(navigation_vocab()))
    speaker.load_state_dict(ckpt["model"])
    return speaker.eval(), ckpt


def _valid_sets(config: SpeakerTrainConfig) -> dict[str, list[dict]]:
    sets = {}
    for split in config.valid_splits:
        env = valid_env(config.env, split, config.data)
        try:
            n = min(config.valid_episodes, len(env)) if hasattr(env, "records") else config.valid_episodes
            sets[split] = [walk(env, k, config.seed) for k in range(n)]
        finally:
            env.close()
    return sets


def _scores(speaker, train_set: list[dict], valid_sets: dict, vocab, config: SpeakerTrainConfig) -> dict:
    """``train_bleu4`` on the training set's first ``valid_episodes`` and each validation split's metrics."""
    valid = {"train_bleu4": score(speaker, train_set[:config.valid_episodes], vocab)["bleu4"]}
    for split, trajectories in valid_sets.items():
        valid |= {f"{split}_{k}": v for k, v in score(speaker, trajectories, vocab).items()}
    return valid


def train_speaker(out_dir: str | Path, config: SpeakerTrainConfig | str = "cpu", resume: bool = True,
                  progress: bool = True) -> dict:
    """Train the speaker into ``out_dir`` (see the module doc); its final metrics."""
    from tqdm import tqdm

    config = named(CONFIGS, config, KIND)
    if config.data is not None:
        check_dataset_split(config.data, config.env.split)
        config = replace(config, data=str(Path(config.data).resolve()))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / runs.CHECKPOINT
    resuming = resume and ckpt_path.exists()
    previous = runs.read_checkpoint(ckpt_path, KIND) if resuming else None
    if previous:
        check_resumable(previous["config"], config, FREE, ckpt_path)
    torch.manual_seed(config.seed)
    env = config.env.make(config.data)
    try:
        vocab = env.unwrapped.vocab
        speaker_config = config.sizes.for_env(env)
        n_train = min(config.train_episodes, len(env)) if hasattr(env, "records") else config.train_episodes
        train_set = [walk(env, k, config.seed) for k in tqdm(range(n_train), disable=not progress,
                                                              desc="speaker: walking", unit="episode")]
    finally:
        env.close()
    speaker = Speaker(speaker_config, stop_id(vocab))
    optimizer = torch.optim.Adam(speaker.parameters(), lr=config.lr)
    state = {"step": 0, "seconds": 0.0, "loss": None}
    valid: dict = {}
    if previous:
        if SpeakerConfig(**previous["speaker"]) != speaker_config:
            raise InvalidValueError(f"{ckpt_path} holds a speaker of other sizes ({previous['speaker']}); use another "
                                    "--out")
        speaker.load_state_dict(previous["model"])
        optimizer.load_state_dict(previous["optimizer"])
        state, valid = dict(previous["state"]), dict(previous.get("valid", {}))
    total = config.steps if config.max_steps is None else min(config.steps, config.max_steps)
    valid_sets: dict | None = None

    def save() -> None:
        runs.save_atomic({"kind": KIND, "model": speaker.state_dict(), "optimizer": optimizer.state_dict(),
                          "config": asdict(config), "speaker": speaker_config.to_dict(), "state": state,
                          "valid": valid}, ckpt_path)

    speaker.train()
    with (runs.TrainingLog(out, LOG_COLUMNS, state["step"] if resuming else None) as log,
          tqdm(total=total, initial=min(state["step"], total), disable=not progress, desc=KIND, unit="step") as bar):
        while state["step"] < total:
            t0 = time.perf_counter()
            n = len(train_set)
            positions = [divmod(p, n) for p in range(state["step"] * config.batch, (state["step"] + 1) * config.batch)]
            batch = pad([train_set[int(np.random.default_rng([config.seed, 31, e]).permutation(n)[i])]
                         for e, i in positions])
            loss = speaker.loss(batch["rgb"], batch["actions"], batch["valid"], batch["words"])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(speaker.parameters(), config.grad_clip)
            optimizer.step()
            state["step"] += 1
            state["loss"] = loss.item()
            state["seconds"] += time.perf_counter() - t0
            row = {"step": state["step"], "loss": f"{state['loss']:.6f}", "lr": f"{config.lr:.3g}",
                   "seconds": f"{state['seconds']:.2f}"}
            if state["step"] % config.valid_every == 0 or state["step"] == total:
                valid_sets = valid_sets if valid_sets is not None else _valid_sets(config)
                valid = _scores(speaker, train_set, valid_sets, vocab, config)
                row |= {k: f"{v:.4f}" for k, v in valid.items()}
            log.write(row)
            bar.update(1)
            bar.set_postfix(loss=f"{state['loss']:.3f}")
            if state["step"] % config.save_every == 0:
                save()
        if valid_sets is None:  # resumed at its end: score it here, with this code's validation episodes
            valid = _scores(speaker, train_set, _valid_sets(config), vocab, config)
        save()
    metrics = {"kind": KIND, "step": state["step"], "loss": state["loss"], "train_seconds": round(state["seconds"], 1),
               "train_episodes": len(train_set), "parameters": sum(p.numel() for p in speaker.parameters()), **valid}
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
