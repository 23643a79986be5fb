"""A CVDN-like dialog start for a navigation episode: a target hint and a question/answer history
recorded from the oracle at poses along the episode's reference path.

CVDN's navigator starts with a hint naming the target ("The goal room contains a plant.") and
the dialog that went before. Here the hint names the episode's ``hint_object_id`` (the goal
object, or a thing in the goal region), and the history is ``turns`` exchanges: at poses drawn
along the reference path (the start first), the agent is stood there and one question drawn from
:data:`HISTORY_QUESTIONS` is put to the :class:`~moca_sim.dialog.oracle.Oracle`, whose answer comes
from the simulator's state and the shortest path to the goal pose. The simulator's pose is put back
afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moca_sim.dialog.oracle import LocationAnswer, Oracle
from moca_sim.dialog.questions import DIRECTIONS, Question, noun
from moca_sim.errors import InvalidValueError
from moca_sim.language.route import RouteInstruction
from moca_sim.language.templates import article, display_name
from moca_sim.sim.simulator import Simulator
from moca_sim.tasks.navigation import NavigationEpisode, RoomLookup, cell_point, room_at

#: The kinds of question a recorded history asks (the oracle's other kinds need no path).
HISTORY_QUESTIONS = ("direction", "yes_no", "location")


@dataclass(frozen=True)
class Exchange:
    """One recorded question and answer: where on the reference path it was asked (the index of the pose in
    :attr:`NavigationEpisode.reference_poses`, and its cell), the question and the oracle's answer text."""

    pose_index: int
    cell: tuple[int, int]
    question: Question
    question_text: str
    answer_text: str


@dataclass(frozen=True)
class DialogStart:
    """A dialog's start: the target hint (a ``"cvdn"`` :class:`RouteInstruction`, whose ``mentions`` include
    what the answers name) and the recorded exchanges, in path order."""

    hint: RouteInstruction
    history: tuple[Exchange, ...]


def _hint_text(episode: NavigationEpisode, hint_class: str | None, elsewhere: bool, rng: np.random.Generator) -> str:
    """The target hint; the goal room is spoken of only where it is another room than the start's."""
    room = display_name(episode.goal_room)
    if hint_class is None:
        return f"The goal is the {room}."
    thing = article(noun(hint_class))
    if episode.goal_object_id is None:
        options = (f"The goal room contains {thing}.", f"Go to the {room}; it has {thing}.")
    elif elsewhere:
        options = (f"The goal room contains {thing}; find it.", f"Find {thing} in the {room}.")
    else:
        options = (f"The target is {thing}.", f"Find {thing}.")
    return options[int(rng.integers(len(options)))]


def dialog_start(sim: Simulator, episode: NavigationEpisode, seed: int, turns: int = 2,
                 rooms: RoomLookup = room_at) -> DialogStart:
    """A CVDN-like start for ``episode`` in ``sim`` (reset on the episode's scene): its hint and ``turns``
    exchanges (fewer on a path with fewer poses), drawn from ``numpy.random.default_rng((seed, 2))``;
    ``rooms`` says which room the start is in."""
    if sim.spec is None or sim.spec.scene_id != episode.scene_id:
        raise InvalidValueError(f"the simulator is not in episode {episode.episode_id}'s scene {episode.scene_id}")
    if isinstance(turns, bool) or not isinstance(turns, int) or turns < 0:
        raise InvalidValueError(f"turns must be a non-negative integer, got {turns!r}")
    rng = np.random.default_rng((seed, 2))
    hint_id = episode.hint_object_id
    hint_class = sim.built.type_of(hint_id) if hint_id else None
    elsewhere = rooms(sim.spec, cell_point(episode.start_cell, episode.grid_step)) != episode.goal_room
    text = _hint_text(episode, hint_class, elsewhere, rng)
    if hint_id is None or turns == 0:
        return DialogStart(RouteInstruction("cvdn", text, (hint_id,) if hint_id else ()), ())
    poses = episode.reference_poses
    oracle = Oracle(sim, hint_id, goal_pose=poses[-1])
    n = min(turns, len(poses) - 1)
    later = sorted(int(k) for k in rng.choice(np.arange(1, len(poses) - 1), size=n - 1, replace=False)) if n > 1 else []
    before = sim.pose
    mentions = {hint_id}
    history = []
    with sim.without_frames():  # the teleports draw nothing: the oracle answers from the state
        try:
            for k in [0, *later]:
                sim.teleport(poses[k])
                kind = HISTORY_QUESTIONS[int(rng.integers(len(HISTORY_QUESTIONS)))]
                if kind == "direction":
                    question = Question("direction")
                elif kind == "yes_no":
                    question = Question("yes_no", hint_class, DIRECTIONS[int(rng.integers(len(DIRECTIONS)))])
                else:
                    question = Question("location", hint_class)
                answer = oracle.answer(question)
                if isinstance(answer, LocationAnswer) and answer.receptacle:
                    mentions.add(answer.receptacle)
                history.append(Exchange(k, poses[k].cell, question, question.text, answer.text))
        finally:
            sim.teleport(before)
    return DialogStart(RouteInstruction("cvdn", text, tuple(sorted(mentions))), tuple(history))
