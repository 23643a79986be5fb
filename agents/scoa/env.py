"""What SCoA reads from ``MocaSim/VDN-v0`` beside its observations: the oracle's answers, what the oracle knows of
the next optimal step, the progress reward, and the metrics of a walk with SCoA's own questions.

SCoA asks *within* a navigation step (the paper's eq. 7 updates the state, then the same step acts), about
questions the environment's ``Ask`` actions cannot name (classes the detector saw). So the agent puts them to
the environment's :class:`~moca_sim.dialog.oracle.Oracle` itself (:class:`OracleLink`) and keeps the steps it
asked at; :func:`walk_metrics` scores the walk with them exactly as the environment scores its own ``Ask``
(:func:`moca_sim.eval.metrics.score_navigation_episode`). The environment is unchanged.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from moca_sim.dialog.oracle import UnreachableGoalError
from moca_sim.dialog.questions import DIRECTIONS
from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.eval.metrics import NavigationRecord, geodesic_distances, questions_from_path, score_navigation_episode
from moca_sim.sim.agent import HORIZON_STEP, ROTATE

from agents.scoa.candidates import Candidate

#: What a question about a class the scene lacks (a false detection) or cannot reach gets back: the oracle cannot
#: confirm it.
NO_ANSWER = "No."
#: The turn (degrees) of each direction of a yes/no question.
_TURN = {"ahead": 0, "left": -ROTATE, "right": ROTATE, "back": 2 * ROTATE}


def target_class(env: gymnasium.Env) -> str | None:
    """The class of the episode's target (what the environment's own questions name); None where it has none."""
    base = env.unwrapped
    return None if base.oracle is None else base.sim.built.type_of(base.oracle.goal)


class OracleLink:
    """The oracle of the environment's current episode, as SCoA asks it; ``available`` False makes a run
    oracle-free (the test-time setting): then asking it is an error."""

    def __init__(self, env: gymnasium.Env, available: bool = True):
        self.env, self.available = env.unwrapped, available

    def answer(self, cands: list[Candidate], index: int) -> tuple[str, bool]:
        """The oracle's answer to candidate ``index`` of ``cands``: its text ("Yes.", "No, go left.") and whether
        it confirms the question (yes); an index outside them, or an oracle-free run, is an error saying so."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < len(cands):
            raise InvalidValueError(f"question index must be an integer in 0..{len(cands) - 1} (this step's "
                                    f"{len(cands)} candidates), got {index!r}")
        if not self.available:
            raise InvalidValueError("this run is oracle-free (oracle=False): there is no oracle to answer; use "
                                    "self-answers (answers='self')")
        oracle = self.env.oracle
        if oracle is None:
            return NO_ANSWER, False
        try:
            answer = oracle.answer(cands[int(index)].question)
        except (UnknownNameError, UnreachableGoalError):
            return NO_ANSWER, False
        return answer.text, bool(answer.yes)


def goal_distances(env: gymnasium.Env) -> dict:
    """Geodesic distance (m) of every grid cell to the episode's goal cells."""
    base = env.unwrapped
    return geodesic_distances(base.sim.grid, base.episode.goal_cells)


def confirmed_directions(env: gymnasium.Env, distances: dict) -> frozenset[str]:
    """The oracle's knowledge of the next optimal step: the directions of :data:`DIRECTIONS` whose first step
    (turn that way, move one cell ahead) shortens the geodesic distance to the goal; none at the goal."""
    pose, grid = env.unwrapped.sim.pose, env.unwrapped.sim.grid
    here = distances.get(tuple(pose.cell))
    out = set()
    for d in DIRECTIONS:
        ahead = tuple(pose.turned(_TURN[d]).ahead())
        if here and ahead in grid and distances.get(ahead, np.inf) < here:
            out.add(d)
    return frozenset(out)


def optimal_view(env: gymnasium.Env, action: str) -> np.ndarray:
    """The frame the agent would see after the oracle's next optimal action ``action`` (a navigation action name;
    ``Stop`` and any action leading off the grid: the current frame), from the environment's frames by pose
    (``VdnEnv.frame_at``: drawn only if that pose has not been seen); the agent stays where it stands."""
    base = env.unwrapped
    after = base.sim.pose.after(action)
    if tuple(after.cell) not in base.sim.grid:
        return base.frame_at().copy()
    return base.frame_at(after).copy()


def actions_to_goal(env: gymnasium.Env) -> int:
    """The number of navigation actions of a shortest path from the agent's pose to the goal (tilts back to the
    start's horizon included): what the progress reward asks to shrink."""
    from moca_sim.tasks.navigation import path_actions, shortest_path

    base = env.unwrapped
    pose, episode = base.sim.pose, base.episode
    tilts = abs(pose.horizon - episode.start.horizon) // HORIZON_STEP
    path = shortest_path(base.sim.grid, pose.cell, pose.rotation, episode.goal_cells)
    return int(tilts + len(path_actions(path, pose.rotation)))


def walk_metrics(env: gymnasium.Env, asked_at: list[int]) -> dict:
    """The environment's navigation metrics of the walk so far with SCoA's questions (asked when the agent stood at
    ``cells[k]`` for each ``k`` of ``asked_at``, ascending, repeats allowed), as ``info["metrics"]`` scores the
    environment's own ``Ask``."""
    base = env.unwrapped
    e, grid = base.episode, base.sim.grid
    record = NavigationRecord(e.episode_id, e.task_type, tuple(base.cells), e.goal_cells, e.path, e.success_radius,
                              len(base.cells) - 1,
                              tuple(questions_from_path(base.cells, asked_at, e.goal_cells, grid)))
    return score_navigation_episode(record, grid)
