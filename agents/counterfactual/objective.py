"""The factual + counterfactual objective of seed 003 inside ``moca-sim train nav-il`` (``--counterfactual``).

Per optimiser step, on the batch of episodes imitation rolled out (:func:`agents.nav.il.rollout`):

- ``interp`` (feature interpolation, the paper's): each episode's partner is an episode in *another* training
  scene (the next of the batch that is in another scene, else one drawn from a partner stream, episodes
  ``k`` of seed ``seed + 1``, walked by the teacher); its frame features ``z'`` are aligned to the episode's
  (:func:`~agents.counterfactual.interpolation.align`); ``u`` is drawn from Beta(0.75, 0.75) and moved by
  the minimal intervention (eq. 11); the counterfactual features ``u ⊙ z + (1 − u) ⊙ z'`` are unrolled with
  the episode's own instruction, dialog and previous actions and scored against the teacher's labels.
- ``rerender`` (beyond the paper): the same episode, the same actions, rendered in the house restyled from
  the counterfactual pool (:func:`moca_sim.scene.restyle.restyle`, a fresh look per episode and step): a true
  counterfactual observation of the same layout and path, scored against the same labels.

The loss is ``L_IL + w L_IL~`` with ``w = α / (1 − α)`` (``cf_weight``; the paper's α ≈ 0.83, w = 5). With
``rl_weight`` λ > 0 (IL+RL) each step also samples the batch's episodes from the policy (factual) and, with
a counterfactual, again under the intervention (interp: the episode's ``u`` and partner; rerender: in the
restyled house), and adds λ times the A2C loss of each, the counterfactual one weighted by ``w``
(Algorithm 1's ``g_RL + α/(1−α) g̃_RL``). Every random choice is a pure function of (seed, step).
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
import torch

from agents import runs
from agents.counterfactual.interpolation import (PAPER, align, draw_prior, frame_features, interpolate,
                                                 minimal_intervention, nav_logits, sequence_from_frames)
from agents.nav.policy import NavPolicy, as_tensors
from moca_sim.errors import InvalidValueError, UnknownNameError

MODES = ("interp", "rerender")
#: The paper's α / (1 − α).
CF_WEIGHT = 5.0
#: Discount and entropy bonus of the A2C term.
GAMMA, ENTROPY = 0.95, 0.01
#: Partner episodes tried (per episode) before concluding the partner stream poses no other scene.
PARTNER_TRIES = 16
#: Random streams (distinct from :mod:`agents.nav.il`'s).
_PRIOR, _RESTYLE, _SAMPLE, _SAMPLE_CF = 11, 12, 13, 14


class ResetLog(gymnasium.Wrapper):
    """The environment, remembering the scene and episode of each reset (``history``; ``scene``: the latest's)."""

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        self.history: list[tuple] = []

    def __len__(self) -> int:
        return len(self.env)

    @property
    def scene(self):
        return self.history[-1][0]

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        base = self.env.unwrapped
        self.history.append((base.sim.spec, base.episode))
        return obs, info


def training_scenes(env_config, data: str | None) -> int:
    """How many distinct scenes the training episodes come from (a dataset's split, or the sampler's scenes)."""
    if data is not None:
        from moca_sim.data.navigation import navigation_records

        return len({r["scan"] for r in navigation_records(data, env_config.split)})
    from moca_sim.catalog.classes import ROOM_TYPES
    from moca_sim.data.splits import SCENE_SEEDS

    start, stop = env_config.scene_seeds or SCENE_SEEDS[env_config.split]
    kinds = 1 if env_config.rooms is not None else len(env_config.room_types or ROOM_TYPES)
    return kinds * max(stop - start, 0)


def check_mode(mode: str, env_config, data: str | None) -> str:
    """``mode`` if it is one of :data:`MODES` and the training set can pose it; interpolation needs a second
    training scene to draw ``z'`` from, and one scene is an error naming the count."""
    if mode not in MODES:
        raise UnknownNameError("counterfactual", mode, MODES)
    if mode == "interp":
        n = training_scenes(env_config, data)
        if n < 2:
            where = f"dataset {data} split {env_config.split!r}" if data else (
                f"split {env_config.split!r} (scene seeds {env_config.scene_seeds}, "
                f"room types {env_config.room_types})")
            raise InvalidValueError(f"--counterfactual interp needs at least 2 training scenes to draw z' from another "
                                    f"environment, but {where} has {n}; train on more scenes, or use "
                                    "--counterfactual rerender (the same house restyled)")
    return mode


class Counterfactuals:
    """The counterfactual and RL terms of one imitation run (see the module doc)."""

    def __init__(self, mode: str | None, env_config, seed: int, cf_weight: float = CF_WEIGHT, rl_weight: float = 0.0,
                 data: str | None = None):
        self.mode = None if mode is None else check_mode(mode, env_config, data)
        self.seed, self.cf_weight, self.rl_weight = seed, float(cf_weight), float(rl_weight)
        self.cf_env = env_config.make() if self.mode == "rerender" else None

    def close(self) -> None:
        if self.cf_env is not None:
            self.cf_env.close()

    def loss(self, policy: NavPolicy, env: ResetLog, batch: dict, indices: list[int], step: int,
             scenes: list, episodes: list) -> tuple[torch.Tensor, dict]:
        """The terms to add to the factual imitation loss at ``step`` and their values for the log."""
        total = torch.zeros(())
        logged: dict = {}
        plan = None
        if self.mode is not None:
            plan = self._plan(policy, env, batch, scenes, episodes, step)
            cf_loss = _cross_entropy(plan["logits"](policy), batch)
            total = total + self.cf_weight * cf_loss
            logged["cf_loss"] = cf_loss.item()
        if self.rl_weight > 0:
            rl = a2c_loss(policy, sample_batch(env, policy, indices, self.seed, step, _SAMPLE))
            total = total + self.rl_weight * rl
            logged["rl_loss"] = rl.item()
            if plan is not None:
                rl_cf = a2c_loss(policy, plan["sample"](policy, indices))
                total = total + self.rl_weight * self.cf_weight * rl_cf
                logged["rl_cf_loss"] = rl_cf.item()
        return total, logged

    # --- the counterfactual of a batch ------------------------------------------------------------
    def _plan(self, policy, env, batch, scenes, episodes, step) -> dict:
        if self.mode == "rerender":
            specs = [self._restyled(scene, step, b) for b, scene in enumerate(scenes)]
            actions = [batch["prev_action"][b, 1:int(batch["valid"][b].sum())].tolist() for b in range(len(scenes))]
            rgb = torch.as_tensor(np.stack([_pad_frames(self._replay(spec, e, a), batch["rgb"].shape[1])
                                            for spec, e, a in zip(specs, episodes, actions)]))

            def logits(p):
                return p.unroll(rgb, batch["prev_action"], batch["instruction"], batch["dialog"], batch["valid"])[0]

            def sample(p, indices):
                resets = [lambda spec=spec, e=e: self.cf_env.reset(options={"episode": _in(e, spec), "scene": spec})
                          for spec, e in zip(specs, episodes)]
                return sample_batch(self.cf_env, p, indices, self.seed, step, _SAMPLE_CF, resets=resets)

            return {"logits": logits, "sample": sample}
        partner_rgb, partner_valid = self._partners(policy, env, batch, scenes, step)
        t = batch["rgb"].shape[1]
        rng = np.random.default_rng([self.seed, _PRIOR, step])
        u0 = draw_prior((len(scenes), policy.config.frame_dim), rng)
        with torch.no_grad():
            z_prime0 = align(frame_features(policy, partner_rgb), partner_valid, t)
            z0 = frame_features(policy, batch["rgb"])
        u = minimal_intervention(nav_logits(policy, batch), z0, z_prime0, batch["target"], batch["valid"], u0, PAPER)

        def logits(p):
            z_prime = align(frame_features(p, partner_rgb), partner_valid, t)
            return nav_logits(p, batch)(interpolate(frame_features(p, batch["rgb"]), z_prime, u))

        def sample(p, indices):
            with torch.no_grad():
                z_prime = frame_features(p, partner_rgb)
            last = partner_valid.sum(1).long() - 1

            def hook(b: int, k: int, z: torch.Tensor) -> torch.Tensor:
                return interpolate(z.unsqueeze(1), z_prime[b:b + 1, min(k, int(last[b]))].unsqueeze(1),
                                   u[b:b + 1]).squeeze(1)

            def features(p_, sampled):
                zp = align(frame_features(p_, partner_rgb), partner_valid, sampled["rgb"].shape[1])
                return interpolate(frame_features(p_, sampled["rgb"]), zp, u)

            return sample_batch(env, p, indices, self.seed, step, _SAMPLE_CF, hook=hook) | {"features": features}

        return {"logits": logits, "sample": sample}

    def _restyled(self, scene, step: int, b: int):
        from moca_sim.scene.restyle import restyle

        seed = int(np.random.default_rng([self.seed, _RESTYLE, step, b]).integers(2**31))
        return restyle(scene, seed)

    def _replay(self, spec, episode, actions: list[int]) -> np.ndarray:
        """The frames of ``actions`` walked from the episode's start in ``spec`` (the restyled scene)."""
        obs, _ = self.cf_env.reset(options={"episode": _in(episode, spec), "scene": spec})
        frames = [obs["rgb"]]
        for a in actions:
            obs, *_ = self.cf_env.step(int(a))
            frames.append(obs["rgb"])
        return np.stack(frames)

    def _partners(self, policy, env, batch, scenes, step) -> tuple[torch.Tensor, torch.Tensor]:
        """Each episode's partner frames (B, T', H, W, 3) and valid steps, from another scene (see the module doc)."""
        from agents.nav.il import rollout

        ids = [s.scene_id for s in scenes]
        chosen: list[tuple[np.ndarray, int]] = []
        for b, scene_id in enumerate(ids):
            other = next((j for j in (*range(b + 1, len(ids)), *range(b)) if ids[j] != scene_id), None)
            if other is not None:
                n = int(batch["valid"][other].sum())
                chosen.append((batch["rgb"][other, :n].numpy(), n))
                continue
            for k in range(PARTNER_TRIES):
                drawn = rollout(env, policy, [step * PARTNER_TRIES + k], self.seed + 1, "teacher")
                if env.scene.scene_id != scene_id:
                    n = int(drawn["valid"][0].sum())
                    chosen.append((drawn["rgb"][0, :n].numpy(), n))
                    break
            else:
                raise InvalidValueError(f"no partner episode in another scene than {scene_id} in {PARTNER_TRIES} "
                                        "draws: --counterfactual interp needs training episodes in several scenes")
        t = max(n for _, n in chosen)
        rgb = np.stack([_pad_frames(f, t) for f, _ in chosen])
        valid = torch.zeros(len(chosen), t)
        for b, (_, n) in enumerate(chosen):
            valid[b, :n] = 1.0
        return torch.as_tensor(rgb), valid


def _in(episode, spec):
    """The episode posed in another rendering of its scene (the same cells, another scene id and hash)."""
    return dataclasses.replace(episode, scene_id=spec.scene_id, scene_hash=spec.hash())


def _pad_frames(frames: np.ndarray, length: int) -> np.ndarray:
    out = np.zeros((length, *frames.shape[1:]), np.uint8)
    out[:len(frames)] = frames[:length]
    return out


def _cross_entropy(logits: torch.Tensor, batch: dict) -> torch.Tensor:
    valid = batch["valid"].bool()
    return torch.nn.functional.cross_entropy(logits[valid], batch["target"][valid])


# --- the RL term ---------------------------------------------------------------------------------
def sample_batch(env, policy: NavPolicy, indices: list[int], seed: int, step: int, stream: int, resets=None,
                 hook=None) -> dict:
    """Episodes ``indices`` of ``seed`` (or the given ``resets``) sampled from the policy, padded into a batch:
    ``rgb``, ``prev_action``, ``action``, ``reward``, ``valid``, ``instruction``, ``dialog``. ``hook(b, t, z)``
    replaces the frame feature the policy acts on at step ``t`` of episode ``b`` (an intervention)."""
    generator = runs.seeded_generator(seed, stream, step)
    core, episodes = policy.core, []
    for b, k in enumerate(indices):
        obs, _ = resets[b]() if resets else env.reset(seed=seed, options={"episode_index": int(k)})
        rec: dict[str, list] = {"rgb": [], "prev_action": [], "action": [], "reward": [], "dialog": []}
        prev, state, done, instruction = policy.config.start, core.initial_state(1), False, obs["instruction"]
        while not done:
            with torch.no_grad():
                o = as_tensors(obs)
                z = core.frames(o["rgb"])
                z = hook(b, len(rec["action"]), z) if hook else z
                keys, mask = core.tokens(o["instruction"], o["dialog"])
                feature, state = core.step(z, torch.tensor([prev]), keys, mask, state)
                action = int(torch.multinomial(policy.action_head(feature).softmax(-1)[0], 1, generator=generator))
            rec["rgb"].append(obs["rgb"])
            rec["prev_action"].append(prev)
            rec["action"].append(action)
            rec["dialog"].append(obs["dialog"])
            obs, reward, terminated, truncated, _ = env.step(action)
            rec["reward"].append(float(reward))
            prev, done = action, terminated or truncated
        episodes.append((rec, instruction))
    t = max(len(r["action"]) for r, _ in episodes)
    b = len(episodes)
    out = {"rgb": np.zeros((b, t, *episodes[0][0]["rgb"][0].shape), np.uint8),
           "prev_action": np.full((b, t), policy.config.pad, np.int64), "action": np.zeros((b, t), np.int64),
           "reward": np.zeros((b, t), np.float32), "valid": np.zeros((b, t), np.float32),
           "dialog": np.zeros((b, t, len(episodes[0][0]["dialog"][0])), np.int64),
           "instruction": np.stack([i for _, i in episodes])}
    for i, (r, _) in enumerate(episodes):
        n = len(r["action"])
        out["rgb"][i, :n] = np.stack(r["rgb"])
        for key in ("prev_action", "action", "reward"):
            out[key][i, :n] = r[key]
        out["valid"][i, :n] = 1.0
        out["dialog"][i, :n] = np.stack(r["dialog"])
    return {k: torch.as_tensor(v) for k, v in out.items()}


def a2c_loss(policy: NavPolicy, sampled: dict) -> torch.Tensor:
    """Advantage actor-critic on sampled episodes: the policy-gradient term with discounted returns less the
    value, half the value's squared error, less :data:`ENTROPY` times the entropy, over the valid steps.
    ``sampled["features"]`` (if given) maps the policy to the frame features it acted on (an intervention)."""
    frames = sampled["features"](policy, sampled) if "features" in sampled else frame_features(policy, sampled["rgb"])
    features = sequence_from_frames(policy.core, frames, sampled)
    logits, values = policy.action_head(features), policy.value_head(features).squeeze(-1)
    returns = torch.zeros_like(sampled["reward"])
    running = torch.zeros(returns.shape[0])
    for t in reversed(range(returns.shape[1])):
        running = sampled["reward"][:, t] + GAMMA * running * sampled["valid"][:, t]
        returns[:, t] = running
    valid = sampled["valid"].bool()
    logp = torch.log_softmax(logits, -1)
    taken = logp.gather(-1, sampled["action"].unsqueeze(-1)).squeeze(-1)
    advantage = (returns - values).detach()
    entropy = -(logp.exp() * logp).sum(-1)
    return (-(taken * advantage)[valid].mean() + 0.5 * ((returns - values) ** 2)[valid].mean()
            - ENTROPY * entropy[valid].mean())
