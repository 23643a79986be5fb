"""One SCoA episode on ``MocaSim/VDN-v0``: the step of :mod:`agents.scoa.policy` with its candidates, its gate, the
oracle's or its own answers, and, when learning, every term the losses need.

:class:`EpisodeMode` says how the episode runs: the :class:`~agents.scoa.baselines.Gate`; ``answers``
``oracle`` (the oracle answers the chosen question) or ``self`` (the self-answer stands in, as the paper
evaluates SCoA), with ``oracle_share`` < 1 only that share of the asked steps' states getting the oracle's
answer (the rest the self-answer, drawn from the episode's noise: how SCoA trains, so that it learns to act on
both; the self-answer reads the question score without its gradient, so that the question score learns from
eq. 6 alone: with the gradient, the navigation loss raised the chosen question's score, which kept it chosen, and
by update 225 of the cpu run the best question was "Should I go back to the <target>?" at 128 or more of 139
teacher-walked train steps, and the question score's top pick was confirmed at 2 % of them, the answer score's
at 96 %);
``oracle`` False removes the oracle altogether (then ``answers='oracle'``, the teacher and
learning, which all need it, are errors); ``actions`` ``teacher`` (walk the shortest-path teacher,
:func:`agents.nav.env.teacher_action`), ``sample`` (from ``p^a``) or ``greedy`` (its argmax); ``learn`` keeps
the graph and the loss terms; ``obstruction`` passes each greedy action through MOCA's obstruction detection
(:class:`~agents.nav.agent.GreedyAction`: a ``MoveAhead`` repeated on an unchanged view becomes the likelier
rotation), which the policy lacks: it does not see whether its last move was blocked, and on an
unchanged frame after the same action its greedy walk can repeat a blocked ``MoveAhead`` to the episode's end
(SCoA's ``best.pt`` did on 2 of the first 10 valid_unseen episodes, for 43 and 59 of their 60 steps).

:func:`run_episode` returns the walk's metrics (the environment's, with SCoA's questions:
:func:`~agents.scoa.env.walk_metrics`, plus ``decisions`` and ``asking_rate``), a :class:`StepTrace` per step
(what ``moca-sim viz --nav-trace`` draws) and, when learning, the per-step terms.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import gymnasium
import numpy as np
import torch

from agents.nav.agent import GreedyAction
from agents.nav.env import teacher_action
from agents.scoa.baselines import Gate
from agents.scoa.candidates import DetectorViews, candidates, encode_texts
from agents.scoa.env import (
    OracleLink,
    actions_to_goal,
    confirmed_directions,
    goal_distances,
    optimal_view,
    target_class,
    walk_metrics,
)
from agents.scoa.policy import ScoaPolicy, yes_probability
from agents.scoa.wata import best_question
from agents.scoa.weta import ASK, normalised_entropy
from moca_sim.errors import InvalidValueError, check_choice

ANSWERS = ("oracle", "self")
ACTIONS = ("teacher", "sample", "greedy")


@dataclass(frozen=True)
class EpisodeMode:
    """How an episode runs (see the module doc)."""

    gate: Gate = field(default_factory=Gate)
    answers: str = "self"
    oracle: bool = False
    actions: str = "greedy"
    learn: bool = False
    oracle_share: float = 1.0
    obstruction: bool = False

    def __post_init__(self) -> None:
        check_choice("answers", self.answers, ANSWERS)
        check_choice("actions", self.actions, ACTIONS)
        if self.obstruction and self.actions != "greedy":
            raise InvalidValueError(f"obstruction detection restricts greedy actions; got actions={self.actions!r}")
        share = self.oracle_share
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
            raise InvalidValueError(f"oracle_share must be a number in [0, 1], got {share!r}")
        if share < 1.0 and self.answers != "oracle":
            raise InvalidValueError(f"oracle_share {share} needs the oracle's answers (answers='oracle'), "
                                    f"got answers={self.answers!r}")
        if not self.oracle:
            needs = [what for what, on in (("answers='oracle'", self.answers == "oracle"),
                                           ("actions='teacher'", self.actions == "teacher"),
                                           ("learning", self.learn)) if on]
            if needs:
                raise InvalidValueError(f"an oracle-free run (oracle=False) cannot use {', '.join(needs)}: "
                                        "they need the oracle; use answers='self' and actions 'greedy' or 'sample', "
                                        "or oracle=True")


@dataclass(frozen=True)
class Rewards:
    """The joint reward's coefficients: ± ``progress`` per action, ``question`` (<= 0) per question."""

    progress: float = 2.0
    question: float = -1.0


@dataclass(frozen=True)
class StepTrace:
    """One step as the agent lived it: the action, the WeTA gate's ask probability, whether it asked, the question
    (text), the answer (the oracle's text, or the self-answer ``Yes.``/``No.`` with its probability of yes) and
    how many candidates it chose from."""

    action: int
    gate_probability: float
    asked: bool
    question: str | None
    answer: str | None
    self_answer: bool
    yes_probability: float | None
    candidates: int


@dataclass
class EpisodeResult:
    """An episode's metrics, its steps and (learning) its per-step loss terms."""

    metrics: dict
    trace: list[StepTrace]
    steps: list[dict] = field(default_factory=list)
    terminated: bool = False
    last_value: torch.Tensor | None = None

    def trace_dicts(self) -> list[dict]:
        return [asdict(s) for s in self.trace]


def run_episode(env: gymnasium.Env, policy: ScoaPolicy, views: DetectorViews, seed: int, index: int,
                mode: EpisodeMode, noise: torch.Generator | None = None,
                rewards: Rewards = Rewards()) -> EpisodeResult:
    """Run episode ``index`` of ``seed`` (see the module doc), the view features and the candidates from ``views``
    (what the detector reads in each frame); ``noise`` draws the sampled actions, the mixed answers and, when
    learning, the gate's Gumbel noise (None: sampling is refused; outside learning the gate draws its noise from
    :meth:`~agents.scoa.baselines.Gate.episode_noise`)."""
    from moca_sim.envs.vdn import MOVES

    if (mode.actions == "sample" or mode.oracle_share < 1.0) and noise is None:
        raise InvalidValueError("sampled actions and a mixed oracle_share need a generator (noise=)")
    base = env.unwrapped
    vocab = base.vocab
    n_slots = policy.config.candidates
    obs, info = env.reset(seed=seed, options={"episode_index": int(index)})
    link = OracleLink(env, mode.oracle)
    distances = goal_distances(env) if mode.learn else None
    target = target_class(env)
    rng = mode.gate.episode_rng(index)
    gate_noise = noise if mode.learn else mode.gate.episode_noise(index)
    grad = torch.enable_grad() if mode.learn else torch.no_grad()
    trace: list[StepTrace] = []
    steps: list[dict] = []
    asked_at: list[int] = []
    greedy = GreedyAction(mode.obstruction)
    with grad:
        t = policy.target(torch.as_tensor(obs["instruction"])[None])
        state = policy.initial_state(t)
        prev = torch.tensor([policy.start])
        done = terminated = False
        while not done:
            view = views(obs["rgb"])
            teacher = teacher_action(env) if (mode.learn or mode.actions == "teacher") else None
            x = policy.patches(view.features[None])
            cands = candidates(target, list(view.questions), n_slots)
            gate_logits = policy.weta(state[0])
            with torch.no_grad():
                plain_probs = policy.advance(state, x, prev)[0].softmax(-1)
            step: dict = {"gate_logits": gate_logits, "entropy": normalised_entropy(plain_probs.detach())}
            h = state[0]
            ask_value, question, answer, self_answered, yes_p = 0.0, None, None, False, None
            if cands:
                ids, valid = encode_texts([c.question.text for c in cands], vocab, n_slots)
                valid_t = torch.as_tensor(valid)[None]
                d = policy.questions(torch.as_tensor(ids)[None])
                alpha_q = policy.wata.question_scores(d, valid_t, t, x)
                i = int(best_question(alpha_q)[0])
                ask = mode.gate.decide(gate_logits, plain_probs, policy.config.tau, gate_noise, rng)
                ask_value = float(ask[0].detach())
                if ask_value > 0.5 and mode.answers == "oracle" and (
                        mode.oracle_share >= 1.0 or float(torch.rand((), generator=noise)) < mode.oracle_share):
                    answer, yes = link.answer(cands, i)
                    s = policy.answer_embedding(torch.tensor([float(yes)]))
                else:
                    s = policy.self_answer(alpha_q[:, i].detach(), len(cands))
                    if ask_value > 0.5:
                        yes_p, self_answered = yes_probability(float(alpha_q[0, i].detach()), len(cands)), True
                        answer = "Yes." if yes_p >= 0.5 else "No."
                h = policy.ask_with(h, ask, d[:, i], s)
                if ask_value > 0.5:
                    question = cands[i].question.text
                step |= {"alpha_q": alpha_q, "valid": valid_t, "ask": ask}
                if mode.learn:
                    x_opt = policy.patches(views(optimal_view(env, MOVES[teacher])).features[None])
                    step["alpha_a"] = policy.wata.answer_scores(d, valid_t, x_opt, torch.tensor([teacher]))
                    good = confirmed_directions(env, distances)
                    confirmed = np.zeros(n_slots, bool)
                    confirmed[:len(cands)] = [c.direction in good for c in cands]
                    step["confirmed"] = torch.as_tensor(confirmed)[None]
            logits, value, state = policy.advance((h, state[1]), x, prev)
            if mode.actions == "teacher":
                action = teacher
            elif mode.actions == "sample":
                action = int(torch.multinomial(logits.softmax(-1)[0].detach(), 1, generator=noise))
            else:
                action = greedy(logits, obs["rgb"])
            asked = ask_value > 0.5
            if asked:
                asked_at.append(len(base.cells) - 1)
            before = actions_to_goal(env) if mode.learn else None
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if mode.learn:
                if MOVES[action] == "Stop":
                    progress = rewards.progress if info["success"] else -rewards.progress
                else:
                    progress = rewards.progress if actions_to_goal(env) < before else -rewards.progress
                step |= {"logits": logits, "value": value[0], "action": action, "teacher": teacher,
                         "progress": progress, "penalty": rewards.question if asked else 0.0}
                steps.append(step)
            trace.append(StepTrace(action, float(gate_logits.detach().softmax(-1)[0, ASK]), asked, question,
                                   answer if asked else None, self_answered, yes_p, len(cands)))
            prev = torch.tensor([action])
        last_value = policy.advance(state, policy.patches(views(obs["rgb"]).features[None]), prev)[1][0].detach() \
            if mode.learn and not terminated else None
    metrics = walk_metrics(env, asked_at)
    decisions = len(trace)
    metrics |= {"decisions": decisions, "asking_rate": len(asked_at) / decisions}
    return EpisodeResult(metrics, trace, steps, terminated, last_value)
