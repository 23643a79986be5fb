"""SCoA's training, IL + A2C (eqs. 9–12), resumably: ``moca-sim train scoa``.

Update ``u`` runs ``batch_episodes`` episodes (episode ``u × batch_episodes + b`` of ``seed``, from the
environment's own sampler on the ``env`` split's scenes) with the oracle present and the graph kept
(:func:`agents.scoa.episode.run_episode`). The first ``il_updates`` minimise ``L_IL`` (eq. 10) alone, on walks
whose actions are sampled from the policy (``forcing="student"``; ``teacher``: the shortest-path teacher's);
later ones sample them and minimise ``L_IL + rl_weight · L_RL`` (eq. 12) on the same steps, at ``rl_lr`` (the
Gumbel noise and the samples are drawn from ``agents.runs.seeded_generator(seed, 0, u)``).
``L_IL = L_WeTA + L_WaTA + L_Nav`` per step: the gate's cross-entropy against the entropy pseudo-label (eq. 3),
the KL of the question scores from the answer scores (eq. 6) plus the answer scores' oracle target
(:func:`agents.scoa.wata.confirm_loss`), and the action cross-entropy against the teacher (eq. 9), each averaged
over the steps. ``L_RL`` is :func:`a2c_loss`.

A run folder as :mod:`agents.nav.il`'s: ``log.csv`` and ``tensorboard/`` (one row per update: ``update``,
``episodes``, the losses, the shares of steps whose top candidate by the answer and by the question score the
oracle confirms (:func:`top_confirmed`), the mean joint return, the asking rate, and every ``valid_every``
updates the greedy policy's oracle-free ``valid_goal_progress``, ``valid_success``, ``valid_questions`` on
``valid_episodes`` episodes of ``valid_split``), ``checkpoint.pt`` (kind ``scoa``, with its detector: the
committed reference named by its sha256, any other embedded; every ``save_every`` updates and at the end,
atomically), ``best.pt`` (the same, at the validation of the best goal progress so far: what the results
evaluate) and ``metrics.json``.
A run started again continues from its checkpoint exactly.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, replace
from pathlib import Path

import torch
import torch.nn.functional as F

from agents import runs
from agents.nav.config import check_resumable, named
from agents.scoa.candidates import DetectorViews, build_detector, detector_from_state, detector_state
from agents.scoa.config import CONFIGS, FREE, ScoaConfig
from agents.scoa.episode import EpisodeMode, EpisodeResult, Rewards, run_episode
from agents.scoa.policy import ScoaPolicy, ScoaPolicyConfig
from agents.scoa.wata import confirm_loss, wata_kl
from agents.scoa.weta import ASK, NO_ASK, pseudo_label, relative_label, weta_loss
from moca_sim.errors import InvalidValueError

KIND = "scoa"
#: The checkpoint of the best validation goal progress so far, beside ``checkpoint.pt`` (the last).
BEST = "best.pt"
LOG_COLUMNS = ("step", "episodes", "loss", "nav_loss", "weta_loss", "wata_loss", "confirm_loss", "answer_confirmed",
               "question_confirmed", "actor_loss", "critic_loss", "return", "asking_rate", "seconds",
               "valid_goal_progress", "valid_success", "valid_questions")
#: Random streams of :func:`agents.runs.seeded_generator`: an update's Gumbel noise and sampled actions.
_NOISE = 0


def returns(rewards: list[float], gamma: float, bootstrap: float) -> torch.Tensor:
    """``R_t = Σ_{i≥t} γ^{i−t} r_i + γ^{T−t+1} V(h_{T+1})``, ``bootstrap`` the last value (0 after ``Stop``)."""
    out, running = [], float(bootstrap)
    for r in reversed(rewards):
        running = r + gamma * running
        out.append(running)
    return torch.tensor(out[::-1], dtype=torch.float32)


def a2c_loss(log_probs: torch.Tensor, values: torch.Tensor, targets: torch.Tensor, critic_weight: float,
             gate_log_probs: torch.Tensor | None = None, penalties: torch.Tensor | None = None,
             normalize: bool = False, value_scale: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 11 with the rewards assigned as the paper assigns them (section 3.4: the progress reward to the
    navigation and question policies, the asking penalty to the whether-to-ask policy π_φ): the actor
    ``−mean_t [log π(a_t) A_t + log π_φ(b_t) (A_t + r^a_t)]`` with ``A_t = R^p_t − V(h_t)`` the progress advantage
    (no gradient) and ``r^a_t`` the step's own asking penalty, and the critic ``critic_weight × mean_t A_t²``
    in units of ``value_scale``: ``values`` estimate ``R^p_t / value_scale`` (:func:`value_scale`).
    ``normalize``: both advantages less ``mean_t A_t`` and over ``std_t A_t`` (the penalty keeps its weight
    against the progress it competes with; one step, or equal advantages: over 1).

    Each gate decision pays for its own question and shares in the progress that followed; the moves are not
    charged for the questions. (Charging every step's return with every later question, the joint reward's
    plain return, made stopping at once the best a weak policy could do while the gate asked at every step:
    the first cpu run's policy stopped on its first step after 100 RL updates.) ``gate_log_probs`` None: no
    gate term (a fixed gate, or none to learn).

    Written here rather than run through stable-baselines3's A2C (as :mod:`agents.nav.rl` does): SB3 optimises
    its own rollout buffer's actor-critic loss alone, while SCoA's update is one loss over the same steps that
    adds the imitation terms (teacher labels, the entropy pseudo-labels, the oracle's answer scores from the
    next optimal view), backpropagates through a recurrent state and through the Gumbel-softmax gate inside
    each step, and acts on a joint (ask, move) decision: none of it fits SB3's feed-forward policy and fixed
    loss."""
    advantage = (targets - value_scale * values).detach()
    gate_advantage = advantage if penalties is None else advantage + penalties
    if normalize:
        centre, scale = advantage.mean(), advantage.std() if len(advantage) > 1 else torch.ones(())
        scale = scale if float(scale) > 1e-8 else torch.ones(())
        advantage, gate_advantage = (advantage - centre) / scale, (gate_advantage - centre) / scale
    actor = -(log_probs * advantage).mean()
    if gate_log_probs is not None:
        actor = actor - (gate_log_probs * gate_advantage).mean()
    return actor, critic_weight * ((targets / value_scale - values) ** 2).mean()


def value_scale(config: ScoaConfig) -> float:
    """The largest progress return an episode can have, ``progress_reward × Σ_{k<T} γ^k`` (T the environment's
    ``max_steps``): the unit of the critic's estimate. In raw returns (up to ±38 in ``cpu``), most of which no
    critic can predict from a sampled walk, the critic's loss was 5–14 against the imitation loss's ~1.2 in the
    first RL updates of the ``cpu`` run, and its gradient through the shared state took most of each clipped
    update: the greedy validation goal progress fell from +0.30 to −0.10 within 50 RL updates."""
    return config.progress_reward * sum(config.gamma ** k for k in range(config.env.max_steps))


def episode_losses(result: EpisodeResult, config: ScoaConfig, rl: bool, learned_gate: bool) -> dict:
    """The loss terms of one learning episode (see the module doc); ``rl`` adds eq. 11's."""
    steps = result.steps
    logits = torch.cat([s["logits"] for s in steps])
    teacher = torch.tensor([s["teacher"] for s in steps])
    out = {"nav_loss": F.cross_entropy(logits, teacher)}
    zero = logits.sum() * 0.0
    gates = torch.cat([s["gate_logits"] for s in steps])
    entropies = torch.cat([s["entropy"] for s in steps])
    labels = (pseudo_label(entropies, config.epsilon) if config.ask_share is None
              else relative_label(entropies, config.ask_share))
    out["weta_loss"] = weta_loss(gates, labels) if config.weta_loss else zero
    asked = [s for s in steps if "alpha_q" in s]
    kl, confirm = zero, zero
    if asked and config.wata_loss:
        aq, aa, valid = (torch.cat([s[k] for s in asked]) for k in ("alpha_q", "alpha_a", "valid"))
        kl = wata_kl(aq, aa, valid)
        c = confirm_loss(aa, torch.cat([s["confirmed"] for s in asked]), valid)
        confirm = zero if c is None else c
    out["wata_loss"], out["confirm_loss"] = kl, confirm
    out["answer_confirmed"], out["question_confirmed"] = top_confirmed(asked)
    progress = [s["progress"] for s in steps]
    penalties = torch.tensor([s["penalty"] for s in steps])
    out["return"] = float(sum(progress) + penalties.sum())
    if rl:
        log_probs = logits.log_softmax(-1)[torch.arange(len(steps)), torch.tensor([s["action"] for s in steps])]
        gate_log_probs = None
        if learned_gate:  # the gate's choice where it had one to make
            chosen = [ASK if "ask" in s and float(s["ask"][0].detach()) > 0.5 else NO_ASK for s in steps]
            gate_log_probs = torch.stack([s["gate_logits"].log_softmax(-1)[0, k] if "ask" in s else zero
                                          for s, k in zip(steps, chosen)])
        scale = value_scale(config)
        bootstrap = 0.0 if result.last_value is None else scale * float(result.last_value)
        targets = returns(progress, config.gamma, bootstrap)
        out["actor_loss"], out["critic_loss"] = a2c_loss(log_probs, torch.stack([s["value"] for s in steps]), targets,
                                                         config.critic_weight, gate_log_probs, penalties,
                                                         config.normalize_advantage, scale)
    else:
        out["actor_loss"] = out["critic_loss"] = zero
    return out


def top_confirmed(steps: list[dict]) -> tuple[float, float]:
    """The share of ``steps`` whose top candidate by the answer score, and by the question score, is one the oracle
    confirms (0 without steps): what WaTA has learned, logged beside its losses."""
    if not steps:
        return 0.0, 0.0
    hits = [(bool(s["confirmed"][0, int(s["alpha_a"][0].argmax())]),
             bool(s["confirmed"][0, int(s["alpha_q"][0].argmax())])) for s in steps]
    return sum(a for a, _ in hits) / len(hits), sum(q for _, q in hits) / len(hits)


def validate(policy: ScoaPolicy, views: DetectorViews, config: ScoaConfig) -> dict:
    """The greedy policy's oracle-free summary (self-answers) on ``valid_episodes`` episodes of ``valid_split``."""
    from agents.scoa.agent import evaluate_policy

    return evaluate_policy(policy, views, config.env.with_split(config.valid_split), config.valid_episodes,
                           config.seed, EpisodeMode(gate=config.gate))[1]


def train_scoa(out_dir: str | Path, config: ScoaConfig | str = "cpu", resume: bool = True,
               progress: bool = True) -> dict:
    """Train SCoA into ``out_dir`` (see the module doc); its final metrics. ``config``: a :class:`ScoaConfig` or a
    name of :data:`~agents.scoa.config.CONFIGS`."""
    from tqdm import tqdm

    config = named(CONFIGS, config, "scoa")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / runs.CHECKPOINT
    resuming = resume and ckpt_path.exists()
    previous = runs.read_checkpoint(ckpt_path, KIND) if resuming else None
    if previous:
        check_resumable(previous["config"], config, FREE, ckpt_path)
    detector = detector_from_state(previous["detector"]) if previous else build_detector(config.detector)
    views = DetectorViews(detector, config.detector.min_pixels, config.sizes.patches)
    torch.manual_seed(config.seed)
    env = config.env.make()
    policy_config = config.sizes.for_env(env, views.channels)
    policy = ScoaPolicy(policy_config)
    optimizer = torch.optim.Adam(policy.parameters(), lr=config.lr)
    state = {"step": 0, "episodes": 0, "seconds": 0.0, "last": {}}
    if previous:
        if ScoaPolicyConfig(**previous["policy"]) != policy_config:
            raise InvalidValueError(f"{ckpt_path} holds a policy for another environment or size; use another --out")
        policy.load_state_dict(previous["model"])
        optimizer.load_state_dict(previous["optimizer"])
        state = dict(previous["state"])
    total = config.updates if config.max_updates is None else min(config.updates, config.max_updates)
    last_valid: dict = dict(previous.get("valid", {})) if previous else {}
    rewards = Rewards(config.progress_reward, config.question_penalty)

    def save(path: Path = ckpt_path) -> None:
        runs.save_atomic({"kind": KIND, "model": policy.state_dict(), "optimizer": optimizer.state_dict(),
                          "config": asdict(config), "policy": policy_config.to_dict(), "state": state,
                          "valid": last_valid, "detector": detector_state(detector, config.detector)}, path)

    policy.train()
    try:
        with (runs.TrainingLog(out, LOG_COLUMNS, state["step"] if resuming else None) as log,
              tqdm(total=total, initial=min(state["step"], total), disable=not progress, desc="scoa",
                   unit="update") as bar):
            while state["step"] < total:
                t0 = time.perf_counter()
                u = state["step"]
                rl = u >= config.il_updates and config.rl_weight > 0
                for group in optimizer.param_groups:
                    group["lr"] = config.rl_lr if rl and config.rl_lr is not None else config.lr
                mode = EpisodeMode(gate=config.gate, answers="oracle", oracle=True,
                                   actions="sample" if rl or config.forcing == "student" else "teacher", learn=True,
                                   oracle_share=config.oracle_answer_share)
                noise = runs.seeded_generator(config.seed, _NOISE, u)
                totals: dict[str, float] = {}
                loss = torch.zeros(())
                asked = decisions = 0
                for b in range(config.batch_episodes):
                    result = run_episode(env, policy, views, config.seed, u * config.batch_episodes + b, mode,
                                         noise, rewards)
                    terms = episode_losses(result, config, rl, config.train_gate == "learned")
                    episode_loss = (terms["nav_loss"] + terms["weta_loss"] + terms["wata_loss"]
                                    + terms["confirm_loss"] + config.rl_weight * (terms["actor_loss"]
                                                                                  + terms["critic_loss"]))
                    loss = loss + episode_loss / config.batch_episodes
                    for k, v in terms.items():
                        totals[k] = totals.get(k, 0.0) + float(torch.as_tensor(v).detach()) / config.batch_episodes
                    asked += sum(s.asked for s in result.trace)
                    decisions += len(result.trace)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), config.grad_clip)
                optimizer.step()
                state["step"] += 1
                state["episodes"] += config.batch_episodes
                state["seconds"] += time.perf_counter() - t0
                state["last"] = totals | {"loss": loss.item(), "asking_rate": asked / decisions}
                row = {"step": state["step"], "episodes": state["episodes"], "seconds": f"{state['seconds']:.2f}"}
                row |= {k: f"{v:.5f}" for k, v in state["last"].items()}
                if config.valid_split and (state["step"] % config.valid_every == 0 or state["step"] == total):
                    summary = validate(policy, views, config)
                    policy.train()
                    last_valid = {"goal_progress": summary["goal_progress"], "success": summary["success"],
                                  "questions": summary["questions_per_episode"]}
                    row |= {f"valid_{k}": f"{v:.4f}" for k, v in last_valid.items()}
                    if last_valid["goal_progress"] > state.get("best_goal_progress", -math.inf):
                        state["best_goal_progress"], state["best_step"] = last_valid["goal_progress"], state["step"]
                        save(out / BEST)
                log.write(row)
                bar.update(1)
                bar.set_postfix(loss=f"{state['last']['loss']:.3f}", ask=f"{asked / decisions:.2f}")
                if state["step"] % config.save_every == 0:
                    save()
            save()
    finally:
        env.close()
    metrics = {"kind": KIND, "updates": state["step"], "episodes": state["episodes"],
               "train_seconds": round(state["seconds"], 1), "parameters": sum(p.numel() for p in policy.parameters()),
               "weta_loss": config.weta_loss, "wata_loss": config.wata_loss, "train_gate": config.train_gate,
               **{f"train_{k}": v for k, v in state["last"].items()},
               **{f"valid_{k}": v for k, v in last_valid.items()},
               "best_step": state.get("best_step"), "best_valid_goal_progress": state.get("best_goal_progress")}
    (out / runs.METRICS).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def with_overrides(config: ScoaConfig, **changes) -> ScoaConfig:
    """``config`` with the given fields changed (None: unchanged); ``split`` goes to its environment, ``detector``
    (a checkpoint path) to its detector."""
    changes = {k: v for k, v in changes.items() if v is not None}
    if "split" in changes:
        config = replace(config, env=config.env.with_split(changes.pop("split")))
    if "detector" in changes:
        config = replace(config, detector=replace(config.detector, checkpoint=changes.pop("detector")))
    return replace(config, **changes)
