"""The navigation-with-dialog environment: one navigation episode (:mod:`moca_sim.tasks.navigation`) with an
oracle to ask, as ``VdnEnv`` (Gymnasium id ``MocaSim/VDN-v0``).

**Episode.** ``reset`` poses episode ``k`` of the environment's seed: the first reset after
``reset(seed=s)`` is episode 0 of seed ``s``, each later reset without a seed the next one
(``options={"episode_index": k}`` picks one). Episode ``k`` is a pure function of ``(s, k)`` and the split
(valid_seen and tests_seen, which share train's floor plans, pose other episodes than train's:
:func:`episode_salt`): a generator seeded with them draws the scene from the scene source (``scenes``; by default
:class:`RoomScenes`, a room type of ``room_types`` and a floor plan of the dataset split's scene
seeds, :data:`moca_sim.data.splits.SCENE_SEEDS`, in the split's style) and the seed of
:func:`~moca_sim.tasks.navigation.sample_navigation_episode`. ``options={"episode": e, "scene": spec}``
poses a given :class:`~moca_sim.tasks.navigation.NavigationEpisode` in its scene instead.

**Observation.** ``{"rgb": H×W×3 uint8, ["depth": H×W×1 float32 metres, clipped to DEPTH_MAX,]
"instruction": (instruction_length,) int64, "dialog": (dialog_length,) int64}``: the egocentric frame (and
depth with ``depth=True``), the token ids of the instruction and of the dialog so far (each exchange's
question words, its answer's words, then ``<<seg>>``; the latest ``dialog_length`` tokens are kept),
padded with ``<<pad>>`` (0) and numbered by :func:`navigation_vocab`. The text is in ``info``
(``instruction``, ``dialog``). Token ids are a ``Box`` for the reasons :mod:`moca_sim.envs.gym_env` gives.

**Instruction.** ``instruction_style``: ``"route"`` (R2R-like, :func:`~moca_sim.language.route.route_instruction`),
``"goal"`` (REVERIE-like, :func:`~moca_sim.language.route.goal_description`) or ``"dialog"`` (CVDN-like,
:func:`~moca_sim.dialog.history.dialog_start`: the target hint is the instruction and its ``dialog_turns``
recorded exchanges start the dialog).

**Action.** One ``Discrete(6 + len(asks))``: ``0..4`` the navigation actions (``MoveAhead``, ``RotateLeft``,
``RotateRight``, ``LookUp``, ``LookDown``), ``5`` ``Stop``, ``6 + i`` ``Ask(i)``, question ``i`` of
:attr:`VdnEnv.asks` about the episode's target (its ``hint_object_id``: the goal object, or a thing in the
goal room), a fixed subset of the oracle's question space (:data:`ASKS`: "Which way now?", the yes/no
question for each direction, where the target is and what it looks like; ``questions=`` keeps some question
types). The :class:`~moca_sim.dialog.oracle.Oracle`'s answer is appended to the dialog of the next
observation. An index outside the space is an error naming the valid range.

**Reward.** Per step, with typed constructor coefficients: ``distance_reward × (d before − d after)``, d
the geodesic distance (m) to the goal cells on the grid (:func:`moca_sim.eval.metrics.geodesic_distances`),
``+ question_cost`` for an ``Ask``, ``+ step_penalty``, and ``+ success_reward`` on the last step when the
episode is a success by the metrics (ended less than the success radius from the goal). The shortest-path
agent's rewards therefore sum to ``distance_reward × d(start) + success_reward`` (+ ``step_penalty`` per
action, ``Stop`` included). ``info["reward_terms"]`` splits a step's reward.

**End.** ``terminated`` at ``Stop``; ``truncated`` after ``max_steps`` actions (``Ask`` included). The
last step's ``info["metrics"]`` is :func:`moca_sim.eval.metrics.score_navigation_episode` of the walk (the
cells visited; the questions and the distance before and after each, by
:func:`~moca_sim.eval.metrics.questions_from_path`; ``steps`` counts navigation actions, not questions).
:func:`evaluate` runs a policy on episodes and summarises them with the evaluation's own functions.

**Houses.** The scene source is any callable ``scenes(rng) -> SceneSpec``: :class:`HouseScenes` draws houses of
N rooms from the split's seeds, and ``rooms=`` is the room lookup (:func:`~moca_sim.tasks.navigation.room_at`,
which reads a house SceneSpec's rooms: region goals are the house's rooms); the spaces do not depend on the scene.
Its actions open nothing, so a house's doors stand open here (``Simulator.set_doors``, whatever the SceneSpec
says they start as): the grid is the one with every door open, on which episodes' paths lie, and an episode's
``OpenObject`` steps (:attr:`NavigationEpisode.doors`) are not needed.
"""

from __future__ import annotations

import math
import numbers
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import Any, ClassVar, Protocol

import gymnasium
import numpy as np
from gymnasium import spaces

from moca_sim.catalog.classes import ROOM_TYPES, check_room_type
from moca_sim.data.splits import SCENE_SEEDS, SEEN_SPLITS, SPLITS, is_unseen
from moca_sim.data.splits import check_split as check_dataset_split
from moca_sim.dialog.history import dialog_start
from moca_sim.dialog.oracle import Oracle
from moca_sim.dialog.questions import DIRECTIONS, QUESTION_TYPES, Question
from moca_sim.envs.language import _constant_words, resolve_vocab, template_vocab
from moca_sim.errors import InvalidValueError, MocaSimError, UnknownNameError, check_choice
from moca_sim.eval.metrics import (
    NavigationRecord,
    geodesic_distances,
    questions_from_path,
    score_navigation_episode,
    summarize_navigation_episodes,
)
from moca_sim.eval.navigation import MAX_NAV_STEPS
from moca_sim.language.route import goal_description, route_instruction
from moca_sim.language.templates import display_name
from moca_sim.language.vocab import SEG, Vocab, tokenize
from moca_sim.scene.builder import MAX_FRAME
from moca_sim.scene.generate import generate_scene
from moca_sim.scene.house import check_room_count, generate_house
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import NAVIGATION, STOP
from moca_sim.sim.agent import AgentPose
from moca_sim.sim.simulator import EpisodeFinishedError, SimConfig, Simulator
from moca_sim.tasks.navigation import (
    MIN_DISTANCE,
    NAVIGATION_TYPES,
    NavigationEpisode,
    RoomLookup,
    path_actions,
    room_at,
    sample_navigation_episode,
)

#: The actions before the questions: the navigation actions, then ``Stop`` (index 5).
MOVES = NAVIGATION + (STOP,)
#: The questions ``Ask(i)`` can put, as (question type, direction): a fixed subset of the oracle's space,
#: every question about the episode's target. The yes/no question once per direction of ``DIRECTIONS``.
ASKS: tuple[tuple[str, str | None], ...] = (
    ("direction", None),
    *(("yes_no", d) for d in DIRECTIONS),
    ("location", None),
    ("appearance", None),
)
#: ``instruction_style=`` choices: R2R-like route, REVERIE-like goal description, CVDN-like dialog start.
INSTRUCTION_STYLES = ("route", "goal", "dialog")
#: Depth beyond this (m) is clipped, so that the depth observation has finite bounds.
DEPTH_MAX = 10.0
#: Seeds drawn by ``reset`` lie in ``[0, SEED_BOUND)``.
SEED_BOUND = 2**31
#: How many (scene, episode seed) draws one reset makes before it says the scene source poses no episode.
SCENE_DRAWS = 8
#: How many bytes of frames a VdnEnv keeps by pose (:meth:`VdnEnv.frame_at`): about 21,000 frames at 64×64.
FRAME_MEMO_BYTES = 256 * 2**20
#: Keys ``reset(options=...)`` understands.
RESET_OPTIONS = ("episode_index", "episode", "scene")
#: The names of the reward terms of ``info["reward_terms"]``.
REWARD_TERMS = ("distance", "success", "question", "step")
#: The modules whose string constants word the navigation instructions and the dialog (beside the annotator's).
NAVIGATION_WORDING = ("moca_sim.language.route", "moca_sim.dialog.questions", "moca_sim.dialog.oracle",
                      "moca_sim.dialog.history")


@cache
def navigation_vocab() -> Vocab:
    """The default vocabulary: :func:`~moca_sim.envs.language.template_vocab` with the words of the route
    instructions, the questions, the answers and the hints, and the room names, after it (its indices kept)."""
    base = template_vocab()
    words: set[str] = set()
    for module in NAVIGATION_WORDING:
        words |= _constant_words(module)
    for room in ROOM_TYPES:
        words.update(tokenize(display_name(room)))
    return Vocab(tuple(base.words) + tuple(sorted(words - set(base.words))))


class SceneSource(Protocol):
    """Where episodes' scenes come from: a scene drawn from ``rng`` (the same draws, the same scene)."""

    def __call__(self, rng: np.random.Generator) -> SceneSpec: ...


@lru_cache(maxsize=128)  # the train split's 80 rooms and the valid splits'
def _room_scene(room_type: str, seed: int, style_split: str) -> SceneSpec:
    return generate_scene(room_type, seed, style_split)


@dataclass(frozen=True)
class RoomScenes:
    """The default scene source: a room type of ``room_types`` and a scene seed of ``split``'s floor plans
    (:data:`~moca_sim.data.splits.SCENE_SEEDS`, or ``seeds`` = (start, stop)), drawn uniformly, generated in
    the split's style (unseen for the unseen splits) as ALFRED-v0 and ``moca-sim generate`` do."""

    room_types: tuple[str, ...] = ROOM_TYPES
    split: str = "train"
    seeds: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.room_types, (tuple, list)) or not self.room_types:
            raise InvalidValueError(f"room_types must be a non-empty tuple of room types from {ROOM_TYPES}, "
                                    f"got {self.room_types!r}")
        object.__setattr__(self, "room_types", tuple(check_room_type(r) for r in self.room_types))
        check_dataset_split(self.split)
        if self.seeds is not None:
            object.__setattr__(self, "seeds", _check_seeds(self.seeds))

    @property
    def style_split(self) -> str:
        return "unseen" if is_unseen(self.split) else "seen"

    def __call__(self, rng: np.random.Generator) -> SceneSpec:
        room = self.room_types[int(rng.integers(len(self.room_types)))]
        start, stop = self.seeds or SCENE_SEEDS[self.split]
        return _room_scene(room, int(rng.integers(start, stop)), self.style_split)


@lru_cache(maxsize=64)  # a split's 20 floor plans at each of a few house sizes (16 had the train split's
# 20 generated again and again: 7 of 20 resets in a SCoA run)
def _house_scene(seed: int, rooms: int, style_split: str) -> SceneSpec:
    return generate_house(seed, rooms, style_split)


@dataclass(frozen=True)
class HouseScenes:
    """A scene source of houses (:func:`~moca_sim.scene.house.generate_house`): ``rooms`` rooms (2–8, a hallway
    included from 4 on) and a seed of ``split``'s floor plans (:data:`~moca_sim.data.splits.SCENE_SEEDS`, or
    ``seeds`` = (start, stop)), drawn uniformly, in the split's style, as ``moca-sim generate --task-family
    navigation --rooms N`` draws them. Region goals are then the house's rooms (by their type:
    :func:`~moca_sim.tasks.navigation.room_at`)."""

    rooms: int = 4
    split: str = "train"
    seeds: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        check_room_count(self.rooms)
        check_dataset_split(self.split)
        if self.seeds is not None:
            object.__setattr__(self, "seeds", _check_seeds(self.seeds))

    @property
    def style_split(self) -> str:
        return "unseen" if is_unseen(self.split) else "seen"

    def __call__(self, rng: np.random.Generator) -> SceneSpec:
        start, stop = self.seeds or SCENE_SEEDS[self.split]
        return _house_scene(int(rng.integers(start, stop)), int(self.rooms), self.style_split)


def _check_seeds(seeds: object) -> tuple[int, int]:
    if (not isinstance(seeds, (tuple, list)) or len(seeds) != 2
            or not all(isinstance(s, numbers.Integral) and not isinstance(s, bool) for s in seeds)
            or not 0 <= seeds[0] < seeds[1]):
        raise InvalidValueError(f"seeds must be (start, stop) with 0 <= start < stop, got {seeds!r}")
    return int(seeds[0]), int(seeds[1])


def episode_salt(scenes: object) -> tuple[int, ...]:
    """What the scene source's split adds to an episode's draw: the seen splits other than train (valid_seen,
    tests_seen), which draw the train split's floor plans, add their index in
    :data:`~moca_sim.data.splits.SPLITS`, so that their episode ``k`` of seed ``s`` is not train's (it was, until
    this salt: every valid_seen figure measured training episodes); train, the unseen splits (floor plans of their
    own) and a source without a ``split`` add nothing."""
    split = getattr(scenes, "split", None)
    return (SPLITS.index(split),) if split in SEEN_SPLITS and split != "train" else ()


def check_int(what: str, value: object, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is an integer in ``[low, high]``, else an error naming it (as ALFRED-v0's
    ``gym_env.check_int``, which is not imported: its module loads torch, which a spawned worker need not)."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low or (
            high is not None and value > high):
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    return int(value)


def _check_coefficient(what: str, value: object, sign: int) -> float:
    """A reward coefficient: a finite number >= 0 (``sign`` 1) or <= 0 (``sign`` -1, a cost)."""
    allowed = "a finite number >= 0 (a reward)" if sign > 0 else "a finite number <= 0 (it is added to the reward)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value * sign < 0:
        raise InvalidValueError(f"{what} must be {allowed}, got {value!r}")
    return float(value)


def _fixed(ids: list[int], length: int, keep_last: bool = False) -> tuple[np.ndarray, bool]:
    """``ids`` cut (its first or, ``keep_last``, its last ``length``) or padded with ``<<pad>>``, and whether cut."""
    out = np.zeros(length, dtype=np.int64)
    kept = ids[-length:] if keep_last else ids[:length]
    out[: len(kept)] = kept
    return out, len(ids) > length


class VdnEnv(gymnasium.Env[dict[str, np.ndarray], int]):
    """Navigation with dialog: walk to an episode's goal, asking the oracle on the way (see the module docstring).

    ``info`` holds ``episode_id``, ``task_type``, ``scene_id``, ``goal_room``, ``instruction`` and ``dialog``
    (the text; the dialog as (question, answer) pairs), ``question`` and ``answer`` (this step's, or None),
    ``distance`` (m, geodesic, to the goal now), ``start_distance``, ``questions_asked``, ``steps`` (actions
    so far, ``Ask`` included), ``pose``, ``last_action`` (:meth:`action_meaning`), ``last_action_success``,
    ``error_message``, ``language_truncated``, ``reward_terms``, ``success`` (the metrics' success on the
    last step, False before) and, on the last step, ``metrics``. ``self.episode`` is the current
    :class:`~moca_sim.tasks.navigation.NavigationEpisode`; :meth:`reference_actions` its shortest path as
    actions of this environment.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        split: str | None = None,
        room_types: tuple[str, ...] | None = None,
        scenes: SceneSource | None = None,
        rooms: RoomLookup = room_at,
        task_type: str | None = None,
        min_distance: float = MIN_DISTANCE,
        instruction_style: str = "dialog",
        dialog_turns: int = 2,
        questions: tuple[str, ...] = tuple(QUESTION_TYPES),
        width: int = 300,
        height: int = 300,
        depth: bool = False,
        max_steps: int = MAX_NAV_STEPS,
        distance_reward: float = 1.0,
        success_reward: float = 1.0,
        question_cost: float = -0.1,
        step_penalty: float = 0.0,
        vocab: Vocab | str | None = None,
        instruction_length: int = 96,
        dialog_length: int = 160,
        render_mode: str | None = None,
    ):
        if scenes is None:
            self.scenes: SceneSource = RoomScenes(ROOM_TYPES if room_types is None else room_types,
                                                  "train" if split is None else split)
        elif split is not None or room_types is not None:
            raise InvalidValueError("give a scene source (scenes=) or split=/room_types= for the default one, not both")
        elif not callable(scenes):
            raise InvalidValueError(f"scenes must be a callable rng -> SceneSpec, got {type(scenes).__name__}")
        else:
            self.scenes = scenes
        if not callable(rooms):
            raise InvalidValueError(f"rooms must be a room lookup (spec, point) -> room type, got {rooms!r}")
        self.rooms = rooms
        if task_type is not None:
            check_choice("navigation task type", task_type, NAVIGATION_TYPES)
        self.task_type = task_type
        if (isinstance(min_distance, bool) or not isinstance(min_distance, numbers.Real)
                or not math.isfinite(min_distance) or min_distance < 0):
            raise InvalidValueError(f"min_distance must be a finite number of metres >= 0, got {min_distance!r}")
        self.min_distance = float(min_distance)
        check_choice("instruction style", instruction_style, INSTRUCTION_STYLES)
        self.instruction_style = instruction_style
        self.dialog_turns = check_int("dialog_turns", dialog_turns, 0)
        if isinstance(questions, str) or not isinstance(questions, (tuple, list)) or not questions:
            raise InvalidValueError(f"questions must be a non-empty tuple of question types from "
                                    f"{tuple(QUESTION_TYPES)}, got {questions!r}")
        for kind in questions:
            check_choice("question type", kind, QUESTION_TYPES)
        #: The questions of the ``Ask`` actions, in order: ``Ask(i)`` is action ``len(MOVES) + i``.
        self.asks: tuple[tuple[str, str | None], ...] = tuple(q for q in ASKS if q[0] in questions)
        self.width = check_int("width", width, 16, MAX_FRAME)
        self.height = check_int("height", height, 16, MAX_FRAME)
        if not isinstance(depth, bool):
            raise InvalidValueError(f"depth must be True or False, got {depth!r}")
        self.depth = depth
        self.max_steps = check_int("max_steps", max_steps, 1)
        self.distance_reward = _check_coefficient("distance_reward", distance_reward, 1)
        self.success_reward = _check_coefficient("success_reward", success_reward, 1)
        self.question_cost = _check_coefficient("question_cost", question_cost, -1)
        self.step_penalty = _check_coefficient("step_penalty", step_penalty, -1)
        self.vocab = navigation_vocab() if vocab is None else resolve_vocab(vocab)
        self.instruction_length = check_int("instruction_length", instruction_length, 1)
        self.dialog_length = check_int("dialog_length", dialog_length, 1)
        if render_mode is not None:
            check_choice("render mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode

        words = len(self.vocab) - 1
        observation = {"rgb": spaces.Box(0, 255, (self.height, self.width, 3), np.uint8)}
        if depth:
            observation["depth"] = spaces.Box(0.0, DEPTH_MAX, (self.height, self.width, 1), np.float32)
        observation["instruction"] = spaces.Box(0, words, (self.instruction_length,), np.int64)
        observation["dialog"] = spaces.Box(0, words, (self.dialog_length,), np.int64)
        self.observation_space = spaces.Dict(observation)
        self.action_space = spaces.Discrete(len(MOVES) + len(self.asks))

        self.sim = Simulator(SimConfig(width=self.width, height=self.height))
        #: Frames drawn so far, by (scene, pose) (:meth:`frame_at`), at most :data:`FRAME_MEMO_BYTES` of them.
        self._frames: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._frames_kept = max(1, FRAME_MEMO_BYTES // (self.width * self.height * 3))
        self._scene_key: str | None = None
        self.episode: NavigationEpisode | None = None
        self.oracle: Oracle | None = None
        self._base_seed: int | None = None
        self._next_index = 0
        self.episode_index: int | None = 0
        self._done = True
        self._started = False
        self._scene_ready = False

    # --- the action space ----------------------------------------------------------------------
    def action_meaning(self, action: int) -> str:
        """What a Discrete action does: a navigation action's name, ``Stop``, or ``Ask(type)`` /
        ``Ask(yes_no, direction)``."""
        k = self._index(action)
        if k < len(MOVES):
            return MOVES[k]
        kind, direction = self.asks[k - len(MOVES)]
        return f"Ask({kind})" if direction is None else f"Ask({kind}, {direction})"

    def ask_action(self, kind: str, direction: str | None = None) -> int:
        """The Discrete action that asks question type ``kind`` (with ``direction`` for ``yes_no``); an unknown
        or unaskable question is an error listing the askable ones."""
        check_choice("question type", kind, QUESTION_TYPES)
        if (kind, direction) not in self.asks:
            askable = [self.action_meaning(len(MOVES) + i) for i in range(len(self.asks))]
            asked = f"Ask({kind})" if direction is None else f"Ask({kind}, {direction})"
            raise UnknownNameError("question of this environment", asked, askable)
        return len(MOVES) + self.asks.index((kind, direction))

    def question(self, i: int) -> Question:
        """The question ``Ask(i)`` puts in the current episode (about its target's class)."""
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < len(self.asks):
            raise InvalidValueError(f"Ask index must be an integer in 0..{len(self.asks) - 1} (the questions of "
                                    f"this environment's asks), got {i!r}")
        if self.oracle is None:
            raise InvalidValueError(self._no_target())
        kind, direction = self.asks[int(i)]
        needs_object = "{object}" in QUESTION_TYPES[kind]
        target = self.sim.built.type_of(self.oracle.goal) if needs_object else None
        return Question(kind, target, direction)

    def _index(self, action: Any) -> int:
        """A Discrete action as an int (SB3 passes numpy integers and 0-d arrays), or an error naming the range."""
        if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
            action = action.item()
        n = int(self.action_space.n)
        if isinstance(action, bool) or not isinstance(action, numbers.Integral) or not 0 <= action < n:
            raise InvalidValueError(
                f"action must be an integer in 0..{n - 1}: 0..{len(MOVES) - 1} move or stop ({', '.join(MOVES)}), "
                f"{len(MOVES)}..{n - 1} Ask(0..{len(self.asks) - 1}); got {action!r}")
        return int(action)

    def _no_target(self) -> str:
        return (f"episode {self.episode.episode_id} has no target to ask about (a region goal without a hint "
                "object); the oracle cannot answer")

    # --- episodes --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start the next episode of the seed (see the module docstring); ``seed`` starts seed ``seed``'s
        episodes from 0. ``options``: ``episode_index`` (which episode of the seed), or ``episode`` and
        ``scene`` (a NavigationEpisode to pose, in its SceneSpec)."""
        super().reset(seed=seed)
        options = self._check_options(options)
        if seed is not None:
            self._base_seed, self._next_index = int(seed), 0
        elif self._base_seed is None:
            self._base_seed, self._next_index = int(self.np_random.integers(SEED_BOUND)), 0
        if "episode" in options:
            spec, episode = options["scene"], options["episode"]
            self._check_given(spec, episode)
            self._stand(spec, episode)
            self.episode_index = None
        else:
            if "episode_index" in options:
                self._next_index = check_int("reset option 'episode_index'", options["episode_index"], 0)
            self.episode_index = self._next_index
            self._next_index += 1
            spec, episode = self._draw(self.episode_index)
        self.episode = episode
        self._begin(spec, episode)
        return self._observation(), self._info()

    @staticmethod
    def _check_options(options: object) -> Mapping[str, Any]:
        if options is None:
            return {}
        if not isinstance(options, Mapping):
            raise InvalidValueError(f"reset options must be a dict, got {type(options).__name__}")
        for key in options:
            check_choice("reset option", key, RESET_OPTIONS)
        if ("episode" in options) != ("scene" in options):
            raise InvalidValueError("reset options 'episode' and 'scene' go together: a NavigationEpisode and its "
                                    "SceneSpec")
        if "episode" in options and "episode_index" in options:
            raise InvalidValueError("reset options: give 'episode_index' or a given 'episode', not both")
        return options

    def _draw(self, index: int) -> tuple[SceneSpec, NavigationEpisode]:
        """Episode ``index`` of the seed: the scene and the episode seed drawn from ``(seed, index)`` and, for a seen
        split other than train (:func:`episode_salt`), the split."""
        rng = np.random.default_rng((self._base_seed, index, 17, *episode_salt(self.scenes)))
        why = ""
        for _ in range(SCENE_DRAWS):
            spec = self.scenes(rng)
            if not isinstance(spec, SceneSpec):
                raise InvalidValueError(f"the scene source returned {type(spec).__name__}, not a SceneSpec")
            episode_seed = int(rng.integers(SEED_BOUND))
            self._load(spec)
            try:
                episode = sample_navigation_episode(spec, episode_seed, self.task_type, self.sim.grid, self.rooms,
                                                    self.min_distance, self.sim.door_states())
            except InvalidValueError as error:  # this scene poses no such episode: draw another
                why = str(error)
                continue
            with self.sim.without_frames():
                self.sim.teleport(episode.start)
            return spec, episode
        raise InvalidValueError(f"the scene source posed no {self.task_type or 'navigation'} episode in "
                                f"{SCENE_DRAWS} draws (seed {self._base_seed}, episode {index}): {why}")

    def _load(self, spec: SceneSpec) -> None:
        """Stand the simulator in ``spec`` (built again only if it is another scene: navigation changes nothing)."""
        here = self.sim.spec
        if not self._scene_ready or here is None or not (here is spec or (
                here.scene_id == spec.scene_id and here.hash() == spec.hash())):
            self._scene_ready = False  # until the new scene stands
            with self.sim.without_frames():
                self.sim.reset(spec)
            if self.sim.doors:  # no action here opens a door: a house's doors stand open
                self.sim.set_doors(True)
            self._scene_key = spec.to_json()
            self._scene_ready = True

    def _check_given(self, spec: object, episode: object) -> None:
        """A given episode must be in its scene, its goal on the grid and reachable from its start."""
        if not isinstance(spec, SceneSpec) or not isinstance(episode, NavigationEpisode):
            raise InvalidValueError(f"reset options 'scene' and 'episode' must be a SceneSpec and a NavigationEpisode, "
                                    f"got {type(spec).__name__} and {type(episode).__name__}")
        if spec.scene_id != episode.scene_id or spec.hash() != episode.scene_hash:
            raise InvalidValueError(f"episode {episode.episode_id} is not in scene {spec.scene_id} (or the scene "
                                    "changed since it was drawn)")

    def _stand(self, spec: SceneSpec, episode: NavigationEpisode) -> None:
        self._load(spec)
        grid = self.sim.grid
        off = [c for c in (episode.start_cell, *episode.goal_cells) if tuple(c) not in grid]
        if off:
            raise InvalidValueError(f"episode {episode.episode_id}: cell {off[0]} is not on the navigation grid of "
                                    f"{spec.scene_id}")
        if tuple(episode.start_cell) not in geodesic_distances(grid, episode.goal_cells):
            raise InvalidValueError(f"episode {episode.episode_id}: its goal cannot be reached: no path on the "
                                    f"navigation grid from its start cell {episode.start_cell} to its goal cells")
        with self.sim.without_frames():
            self.sim.teleport(episode.start)

    def _begin(self, spec: SceneSpec, episode: NavigationEpisode) -> None:
        """The episode's state: distances, the oracle, the instruction and the dialog's start."""
        sim = self.sim
        self._dist = geodesic_distances(sim.grid, episode.goal_cells)
        target = episode.hint_object_id
        self.oracle = None if target is None else Oracle(sim, target, goal_pose=episode.reference_poses[-1])
        self.dialog: list[tuple[str, str]] = []
        if self.instruction_style == "route":
            self.instruction = route_instruction(spec, episode, episode.seed, rooms=self.rooms).text
        elif self.instruction_style == "goal":
            self.instruction = goal_description(spec, episode, episode.seed, rooms=self.rooms).text
        else:
            start = dialog_start(sim, episode, episode.seed, self.dialog_turns, self.rooms)
            self.instruction = start.hint.text
            self.dialog = [(e.question_text, e.answer_text) for e in start.history]
        self._instruction_ids, self._instruction_cut = _fixed(
            self.vocab.encode(tokenize(self.instruction)), self.instruction_length)
        self._encode_dialog()
        self.cells = [sim.pose.cell]
        self.asked_at: list[int] = []
        self.steps = 0
        self._last = ("Reset", True, "")
        self._qa: tuple[str | None, str | None] = (None, None)
        self._terms = dict.fromkeys(REWARD_TERMS, 0.0)
        self._metrics: dict | None = None
        self._done = False
        self._started = True

    def _encode_dialog(self) -> None:
        tokens = [w for q, a in self.dialog for w in tokenize(q) + tokenize(a) + [SEG]]
        self._dialog_ids, self._dialog_cut = _fixed(self.vocab.encode(tokens), self.dialog_length, keep_last=True)

    def reference_actions(self) -> list[int]:
        """The episode's reference path (:attr:`NavigationEpisode.reference_actions`) then ``Stop``, as actions
        of this environment: from ``reset`` they reach the goal by a shortest path."""
        if self.episode is None:
            raise MocaSimError("call reset() before reference_actions()")
        return [MOVES.index(a) for a in path_actions(self.episode.path, self.episode.start_rotation)] + \
            [MOVES.index(STOP)]

    # --- stepping ----------------------------------------------------------------------------
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Take one Discrete action; returns ``(observation, reward, terminated, truncated, info)``."""
        if not self._started:
            raise MocaSimError("call reset() before step()")
        k = self._index(action)
        if self._done:
            raise EpisodeFinishedError("the episode has ended (Stop or max_steps); call reset() first")
        before = self._dist[self.sim.pose.cell]
        self.steps += 1
        self._qa = (None, None)
        question_cost = 0.0
        if k < len(NAVIGATION):
            with self.sim.without_frames():  # the observation's frame comes from frame_at
                event = self.sim.step(MOVES[k])
            self.cells.append(self.sim.pose.cell)
            self._last = (MOVES[k], event.last_action_success, event.error_message)
        elif k == len(NAVIGATION):
            self._last = (STOP, True, "")
        else:
            question_cost = self.question_cost
            self._ask(k - len(MOVES))
        after = self._dist[self.sim.pose.cell]
        terminated = k == len(NAVIGATION)
        truncated = not terminated and self.steps >= self.max_steps
        self._done = terminated or truncated
        success = 0.0
        if self._done:
            self._metrics = self.metrics()
            success = self.success_reward if self._metrics["success"] else 0.0
        self._terms = {"distance": self.distance_reward * (before - after), "success": success,
                       "question": question_cost, "step": self.step_penalty}
        return self._observation(), float(sum(self._terms.values())), terminated, truncated, self._info()

    def _ask(self, i: int) -> None:
        label = self.action_meaning(len(MOVES) + i)
        if self.oracle is None:
            self._last = (label, False, self._no_target())
            return
        question = self.question(i)
        answer = self.oracle.answer(question)
        self.dialog.append((question.text, answer.text))
        self._encode_dialog()
        self.asked_at.append(len(self.cells) - 1)
        self._qa = (question.text, answer.text)
        self._last = (label, True, "")

    def metrics(self) -> dict:
        """The navigation metrics of the walk so far (:func:`moca_sim.eval.metrics.score_navigation_episode`)."""
        if self.episode is None:
            raise MocaSimError("call reset() before metrics()")
        e, grid = self.episode, self.sim.grid
        record = NavigationRecord(e.episode_id, e.task_type, tuple(self.cells), e.goal_cells, e.path, e.success_radius,
                                  len(self.cells) - 1, tuple(questions_from_path(self.cells, self.asked_at,
                                                                                 e.goal_cells, grid)))
        return score_navigation_episode(record, grid)

    # --- what comes back ---------------------------------------------------------------------
    def frame_at(self, pose: AgentPose | None = None) -> np.ndarray:
        """The RGB frame (H×W×3 uint8, read-only) the agent sees standing at ``pose`` (None: where it stands; the
        agent is put back where it stood). This world stands still: its actions move only the agent, whose own
        body is not drawn, and step no physics (a move checks collisions by kinematics alone), so a pose's frame
        is the same bytes every time, and the frames drawn so far are kept by (scene, pose), the least recently
        seen dropped past :data:`FRAME_MEMO_BYTES`. A turn back to a pose, a revisited cell, the next episode in
        the same house: no render."""
        if not self._started:
            raise MocaSimError("call reset() before frame_at()")
        sim = self.sim
        here = sim.pose
        pose = here if pose is None else pose
        key = (self._scene_key, pose)
        frame = self._frames.get(key)
        if frame is not None:
            self._frames.move_to_end(key)
            return frame
        if pose == here:
            frame = sim.rgb()
        else:
            with sim.without_frames():
                sim.teleport(pose)
                try:
                    frame = sim.rgb()
                finally:
                    sim.teleport(here)
        self._frames[key] = frame
        if len(self._frames) > self._frames_kept:
            self._frames.popitem(last=False)
        return frame

    def _observation(self) -> dict[str, np.ndarray]:
        obs = {"rgb": self.frame_at().copy()}
        if self.depth:
            obs["depth"] = np.clip(self.sim.depth(), 0.0, DEPTH_MAX).astype(np.float32)[..., None]
        obs["instruction"] = self._instruction_ids.copy()
        obs["dialog"] = self._dialog_ids.copy()
        return obs

    def _info(self) -> dict[str, Any]:
        e = self.episode
        name, ok, error = self._last
        info = {
            "episode_id": e.episode_id,
            "episode_index": self.episode_index,
            "task_type": e.task_type,
            "scene_id": e.scene_id,
            "goal_room": e.goal_room,
            "instruction_style": self.instruction_style,
            "instruction": self.instruction,
            "dialog": tuple(self.dialog),
            "question": self._qa[0],
            "answer": self._qa[1],
            "distance": self._dist[self.sim.pose.cell],
            "start_distance": e.geodesic_distance,
            "questions_asked": len(self.asked_at),
            "steps": self.steps,
            "pose": self.sim.pose,
            "last_action": name,
            "last_action_success": ok,
            "error_message": error,
            "language_truncated": self._instruction_cut or self._dialog_cut,
            "reward_terms": dict(self._terms),
            "success": bool(self._metrics["success"]) if self._metrics else False,
        }
        if self._metrics is not None:
            info["metrics"] = dict(self._metrics)
        return info

    def render(self) -> np.ndarray | None:
        """The current frame (H×W×3 uint8) in ``rgb_array`` mode; None (with a warning) without a mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() needs render_mode='rgb_array' when the environment is made")
            return None
        if not self._started:
            raise MocaSimError("call reset() before render()")
        return self.frame_at().copy()

    def close(self) -> None:
        """Release the simulator's renderer; the environment can be reset again afterwards (it builds the scene
        again)."""
        self.sim.close()
        self._frames.clear()
        self._started = self._scene_ready = False


# --- evaluating policies ---------------------------------------------------------------------
#: A policy: ``policy(observation, info) -> action``, an object with ``predict(observation, deterministic=True)``
#: (stable-baselines3's models), either with an optional ``reset(info)`` called at each episode's start.
Policy = Callable[[dict, dict], int] | Any


class ShortestPathPolicy:
    """The ceiling: the episode's reference actions (:meth:`VdnEnv.reference_actions`), then ``Stop``."""

    def __init__(self, env: gymnasium.Env):
        self.env = env.unwrapped

    def reset(self, info: dict) -> None:
        self.plan = self.env.reference_actions()

    def __call__(self, observation: dict, info: dict) -> int:
        return self.plan.pop(0)


class RandomPolicy:
    """The floor: a uniformly drawn action of the Discrete space, from ``numpy.random.default_rng(seed)``."""

    def __init__(self, env: gymnasium.Env, seed: int = 0):
        self.n, self.rng = int(env.action_space.n), np.random.default_rng(seed)

    def __call__(self, observation: dict, info: dict) -> int:
        return int(self.rng.integers(self.n))


def _act(policy: Policy, observation: dict, info: dict) -> int:
    if hasattr(policy, "predict"):
        action, _ = policy.predict(observation, deterministic=True)
        return int(np.asarray(action).item())
    return policy(observation, info)


def evaluate(env: gymnasium.Env, policy: Policy, episodes: int, seed: int = 0) -> tuple[list[dict], dict]:
    """Run ``policy`` on episodes ``0..episodes-1`` of ``seed`` (each a pure function of ``(seed, k)``): every
    episode's metrics (its last ``info["metrics"]``) and their summary
    (:func:`moca_sim.eval.metrics.summarize_navigation_episodes`)."""
    episodes = check_int("episodes", episodes, 1)
    scores = []
    for k in range(episodes):
        observation, info = env.reset(seed=seed, options={"episode_index": k})
        if hasattr(policy, "reset"):
            policy.reset(info)
        done = False
        while not done:
            observation, _, terminated, truncated, info = env.step(_act(policy, observation, info))
            done = terminated or truncated
        scores.append(info["metrics"])
    return scores, summarize_navigation_episodes(scores)


def policy_table(results: Mapping[str, dict], keys: Sequence[str] = ("episodes", "success", "spl",
                                                                     "navigation_error", "questions_per_episode",
                                                                     "steps")) -> str:
    """A markdown table of :func:`evaluate` summaries, one row per policy."""
    lines = ["| policy | " + " | ".join(keys) + " |", "|---|" + "---:|" * len(keys)]
    for name, summary in results.items():
        lines.append(f"| {name} | " + " | ".join(f"{summary[k]:.3g}" for k in keys) + " |")
    return "\n".join(lines)
