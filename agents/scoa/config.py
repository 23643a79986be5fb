"""SCoA's training settings, their presets (``cpu``, ``paper``, ``tiny``) and reading a saved config back."""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

import gymnasium

from agents.nav.env import EnvConfig
from agents.nav.il import FORCING
from agents.scoa.baselines import GATES, Gate
from agents.scoa.candidates import DetectorConfig
from agents.scoa.policy import NO, YES, ScoaPolicyConfig
from moca_sim.errors import InvalidValueError, check_choice
from moca_sim.language.vocab import tokenize

#: SCoA's environment: 4-room houses, the REVERIE-like goal description ("Find the figurine on the side table.")
#: and no recorded dialog: SCoA learns to ask instead of reading annotated exchanges.
SCOA_ENV = EnvConfig(rooms=4, instruction_style="goal")


@dataclass(frozen=True)
class ScoaSizes:
    """The network's sizes (:class:`~agents.scoa.policy.ScoaPolicyConfig` less what the environment and the
    detector fix)."""

    word_dim: int = 32
    hidden: int = 64
    frame_dim: int = 64
    question_dim: int = 64
    patches: tuple[int, int] = (2, 3)
    action_dim: int = 16
    candidates: int = 12
    tau: float = 1.0

    def for_env(self, env: gymnasium.Env, feature_channels: int) -> ScoaPolicyConfig:
        """The full policy config for ``env`` and a detector of ``feature_channels`` (its backbone's last stage): the
        environment's vocabulary, the moves and ``Stop``, the self-answers' words."""
        from moca_sim.envs.vdn import MOVES

        vocab = env.unwrapped.vocab
        return ScoaPolicyConfig(vocab_size=len(vocab), n_actions=len(MOVES), yes_ids=tuple(vocab.encode(tokenize(YES))),
                                no_ids=tuple(vocab.encode(tokenize(NO))), feature_channels=int(feature_channels),
                                **dataclasses.asdict(self))


def _number(what: str, value: object, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or not (
            low <= value <= high):
        raise InvalidValueError(f"{what} must be a number in [{low}, {high}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class ScoaConfig:
    """SCoA's training (eqs. 10–12): ``updates`` optimiser updates of ``batch_episodes`` episodes each, the first
    ``il_updates`` imitation only (``L_IL``; ``forcing`` ``student`` samples the walk's actions from the policy,
    ``teacher`` walks the teacher's), the rest with actions sampled from the policy and ``L_IL + rl_weight · L_RL``
    at learning rate ``rl_lr`` (None: ``lr``; the paper's is 1e-4), with the advantages normalised per episode
    (``normalize_advantage``) (``max_updates``: stop a run sooner; a later run with more continues). The cpu
    preset's RL phase had degraded its imitation policy at ``lr`` 1e-3 with raw advantages: 100 RL updates in, the
    greedy walk of the no-L_WeTA ablation was one fixed turn-turn-move loop whatever it saw, and both runs'
    oracle-free validation goal progress fell to 0.00 from +0.30 and −0.35 (their actor and critic gradients were as
    large as the imitation's, and every update's norm was clipped). Student forcing is every preset's: on these
    houses the teacher-forced Seq2Seq does not beat random on valid_unseen goal progress and the student-forced one
    does (``tools/results_nav.py``), and a teacher-forced SCoA's greedy validation walk had gone backwards (goal
    progress −0.45 m after its 300 imitation updates).

    The joint reward is the paper's: ``progress_reward`` (+) when an action shortens the shortest path to the goal
    (in actions) and (−) otherwise (``Stop``: + on success), plus ``question_penalty`` per question. ``epsilon`` is
    eq. 2's entropy threshold (normalised entropy), ``gamma`` the discount, ``critic_weight`` λ_RL. ``weta_loss`` /
    ``wata_loss`` False train without ``L_WeTA`` / ``L_WaTA`` (the ablations); ``train_gate`` is the gate the
    rollouts ask with (SCoA's: ``learned``). ``oracle_answer_share`` is the share of the training's questions whose
    answer in the state is the oracle's; the rest get the self-answer the agent will have at test. (With the
    oracle's answer at every question, the cpu run's greedy walk at update 350 turned in place after two moves on 3
    of 3 valid_seen episodes with self-answers, while with the never-ask gate it walked, goal progress +1.00, −0.50,
    +0.25, and with the oracle's answers +3.00, +0.75, 0.00: self-answers were states it had never learned to act
    from.) ``epsilon`` 0.75 asks unless one of the six actions has about 0.6 of the probability: at 0.5 (about 0.8)
    the label never said "do not ask" on the cpu run's policy, whose normalised entropies at update 350 lay between
    0.69 and 0.77 (5th–95th percentile, 240 valid_seen steps; median 0.75), so the gate learned to ask at 97–98 % of
    training steps and at every validation step, which is the always-ask baseline. ``ask_share`` (None: eq. 2's
    fixed ``epsilon``) labels instead the most uncertain share of each episode's steps
    (:func:`~agents.scoa.weta.relative_label`); the cpu preset's is 0.3. With ε = 0.75 the entropy of the run with
    the detector's features drifted below it as the policy learned (0.646–0.701 at update 300, 5th–95th percentile),
    the label said "do not ask" almost everywhere, and the gate asked at 6 % of training steps and at none in
    validation: the never-ask baseline. The imitation phase is 600 updates (1,200 episodes): after 300 (and 50 of
    RL), that run's greedy walk was one RotateRight ×3, MoveAhead loop on 4 of 4 valid_seen episodes. Every
    ``valid_every`` updates the greedy policy is validated oracle-free; the checkpoint of the best goal progress so
    far is kept beside the last (``best.pt``)."""

    sizes: ScoaSizes = field(default_factory=ScoaSizes)
    env: EnvConfig = SCOA_ENV
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    updates: int = 1500
    il_updates: int = 600
    forcing: str = "student"
    max_updates: int | None = None
    batch_episodes: int = 2
    lr: float = 1e-3
    rl_lr: float | None = 1e-4
    normalize_advantage: bool = True
    oracle_answer_share: float = 0.5
    grad_clip: float = 5.0
    gamma: float = 0.95
    critic_weight: float = 0.5
    rl_weight: float = 1.0
    epsilon: float = 0.75
    ask_share: float | None = None
    progress_reward: float = 2.0
    question_penalty: float = -1.0
    weta_loss: bool = True
    wata_loss: bool = True
    train_gate: str = "learned"
    valid_split: str | None = "valid_seen"
    valid_every: int = 100
    valid_episodes: int = 10
    save_every: int = 25
    seed: int = 0

    def __post_init__(self) -> None:
        check_choice("training gate", self.train_gate, GATES)
        check_choice("forcing", self.forcing, FORCING)
        _number("epsilon", self.epsilon, 0.0, 1.0)
        if self.ask_share is not None:
            _number("ask_share", self.ask_share, 0.0, 1.0)
        _number("gamma", self.gamma, 0.0, 1.0)
        _number("progress_reward", self.progress_reward, 0.0, math.inf)
        _number("question_penalty (a cost, added to the reward)", self.question_penalty, -math.inf, 0.0)
        _number("rl_weight", self.rl_weight, 0.0, math.inf)
        _number("oracle_answer_share", self.oracle_answer_share, 0.0, 1.0)
        for name in ("lr", "rl_lr"):
            if getattr(self, name) is not None:
                _number(name, getattr(self, name), 1e-12, 10.0)
        for name in ("updates", "batch_episodes", "save_every", "valid_every", "valid_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidValueError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.il_updates, bool) or not isinstance(self.il_updates, int) or self.il_updates < 0:
            raise InvalidValueError(f"il_updates must be an integer >= 0, got {self.il_updates!r}")

    @property
    def gate(self) -> Gate:
        return Gate(self.train_gate, seed=self.seed)


#: Sized for a 2-core CPU: 64×64 frames of 4-room houses, 1,500 updates of 2 episodes (600 of imitation first), the mask
#: generator of ``moca-sim train maskgen`` as detector (the committed reference checkpoint), validated every 50.
CPU = ScoaConfig(valid_every=50, ask_share=0.3)
#: Nearer the paper's sizes (d_l 512, N = 36 candidates), meant for a GPU.
PAPER = ScoaConfig(sizes=ScoaSizes(word_dim=300, hidden=512, frame_dim=512, question_dim=512,
                                   patches=(3, 6), action_dim=32, candidates=36),
                   env=dataclasses.replace(SCOA_ENV, size=128, max_steps=100), updates=20000, il_updates=2000,
                   batch_episodes=8, lr=1e-4, valid_every=500, valid_episodes=100, save_every=100)
#: A few updates in one kitchen at 40×40 with an untrained, seeded detector (the tests).
TINY = ScoaConfig(sizes=ScoaSizes(word_dim=8, hidden=16, frame_dim=16, question_dim=16,
                                  action_dim=4, candidates=6),
                  env=EnvConfig(room_types=("Kitchen",), scene_seeds=(0, 1), size=40, max_steps=12,
                                instruction_style="goal"),
                  detector=DetectorConfig(checkpoint=None), updates=4, il_updates=2, batch_episodes=1, lr=3e-3,
                  valid_every=4, valid_episodes=1, save_every=2)
CONFIGS = {"cpu": CPU, "paper": PAPER, "tiny": TINY}
#: Fields a resumed run may change.
FREE = ("updates", "max_updates", "valid_split", "valid_every", "valid_episodes", "save_every")


def config_from_dict(data: dict) -> ScoaConfig:
    """A :class:`ScoaConfig` from its ``asdict`` form (as a checkpoint stores it)."""
    kwargs = dict(data)
    kwargs["env"] = EnvConfig(**kwargs["env"])
    kwargs["sizes"] = ScoaSizes(**kwargs["sizes"])
    kwargs["detector"] = DetectorConfig(**kwargs["detector"])
    return ScoaConfig(**kwargs)
