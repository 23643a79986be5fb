"""ALFRED's metrics, implemented once, as pure functions on plain records.

Episodes (``models/eval/eval_task.py``, ``leaderboard.py``): success, goal-condition success and
their path-length-weighted forms, with the weight ``min(1, L*/t)`` for an expert of ``L*`` low
actions and an agent that took ``t`` steps. Over a split, success is a mean, goal-condition success
is pooled (Σ satisfied / Σ total) and the weighted rates are weighted by ``L*``
(``Σ s·L* / Σ L*``). Subgoal evaluation (``eval_subgoals.py``) uses the same weighting per subgoal.

Navigation (R2R, CVDN): geodesic distances on the navigation grid give the navigation error, success
and oracle success within a radius, SPL and goal progress, and how closely a path follows the
reference path (nDTW, SDTW).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from numbers import Integral, Real
from typing import TYPE_CHECKING, TypedDict

from moca_sim.errors import InvalidValueError
from moca_sim.tasks.navigation import geodesic_hops

if TYPE_CHECKING:
    from moca_sim.scene.navgrid import NavGrid

Cell = tuple[int, int]


def paired_difference(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """The mean of ``a[k] − b[k]`` over episodes evaluated by two agents on the same episodes, with its Student-t
    interval at ``level``: ``(mean, low, high)``. Pairing removes what the episodes share (an easy house is easy
    for both), so it separates two agents that unpaired intervals would not. Sequences of different or fewer
    than two lengths, and a ``level`` outside (0, 1), raise :class:`InvalidValueError` naming the value."""
    from scipy.stats import t as student_t

    if len(a) != len(b):
        raise InvalidValueError(f"paired values need the same episodes, got {len(a)} and {len(b)} values")
    if len(a) < 2:
        raise InvalidValueError(f"an interval needs at least 2 paired episodes, got {len(a)}")
    if not 0.0 < level < 1.0:
        raise InvalidValueError(f"level must be in (0, 1), got {level!r}")
    d = [float(x) - float(y) for x, y in zip(a, b)]
    mean = sum(d) / len(d)
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (len(d) - 1))
    half = float(student_t.ppf(0.5 + level / 2, len(d) - 1)) * sd / math.sqrt(len(d))
    return mean, mean - half, mean + half


def path_weight(expert_length: int, steps: int) -> float:
    """ALFRED's path-length weight ``min(1, L*/t)`` (``t`` taken as at least 1)."""
    return min(1.0, expert_length / max(steps, 1))


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate of ``successes`` out of ``n`` (95 % for ``z`` = 1.96).

    With p = successes / n it is ``(p + z²/2n ± z·sqrt(p(1−p)/n + z²/4n²)) / (1 + z²/n)``, clipped to
    [0, 1] (exactly 0 at 0 successes, 1 at n); unlike p ± z·sqrt(p(1−p)/n) it is not empty at 0 or n
    successes (0/100 gives (0, 0.037)). ``n`` = 0 has no interval and raises :class:`InvalidValueError`,
    as do counts that are not integers, ``successes`` outside 0..n and ``z`` ≤ 0; each message names
    the bad value.
    """
    for name, value in (("successes", successes), ("n", n)):
        if isinstance(value, bool) or not isinstance(value, Integral):
            raise InvalidValueError(f"{name} must be an integer, got {value!r}")
    if n < 1:
        raise InvalidValueError(f"n must be at least 1 (no episodes have no interval), got {n}")
    if not 0 <= successes <= n:
        raise InvalidValueError(f"successes must be between 0 and n={n}, got {successes}")
    if isinstance(z, bool) or not isinstance(z, Real) or not (math.isfinite(z) and z > 0):
        raise InvalidValueError(f"z must be a positive number, got {z!r}")
    p, z2 = successes / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends, where rounding
    high = 1.0 if successes == n else min(1.0, centre + half)  # would leave 1e-17 off
    return low, high


def _weighted_rate(values: Sequence[float], lengths: Sequence[int]) -> float:
    """ALFRED's split-level weighting of per-episode values: ``Σ v·L* / Σ L*``."""
    return sum(v * n for v, n in zip(values, lengths)) / sum(lengths)


def _check_lengths(expert_length: int, steps: int) -> None:
    if expert_length < 1:
        raise ValueError(f"expert_length must be at least 1, got {expert_length}")
    if steps < 0:
        raise ValueError(f"steps must be non-negative, got {steps}")


@dataclass(frozen=True)
class EpisodeScore:
    """One evaluated episode: task type, success, goal conditions met of all, L* and agent steps t."""

    task_type: str
    success: bool
    goal_satisfied: int
    goal_total: int
    expert_length: int
    steps: int

    def __post_init__(self) -> None:
        if not 0 <= self.goal_satisfied <= self.goal_total or self.goal_total < 1:
            raise ValueError(f"goal conditions {self.goal_satisfied}/{self.goal_total} are not a valid count")
        _check_lengths(self.expert_length, self.steps)

    @classmethod
    def from_record(cls, record: Mapping) -> EpisodeScore:
        """Read an episode record (e.g. a JSONL line) with keys named as the fields."""
        keys = ("task_type", "success", "goal_satisfied", "goal_total", "expert_length", "steps")
        missing = [k for k in keys if k not in record]
        if missing:
            raise ValueError(f"episode record lacks {missing}")
        return cls(
            task_type=str(record["task_type"]),
            success=bool(record["success"]),
            goal_satisfied=int(record["goal_satisfied"]),
            goal_total=int(record["goal_total"]),
            expert_length=int(record["expert_length"]),
            steps=int(record["steps"]),
        )

    @property
    def goal_condition_ratio(self) -> float:
        """Goal-condition success of the episode: satisfied / total."""
        return self.goal_satisfied / self.goal_total

    @property
    def path_weight(self) -> float:
        """``min(1, L*/t)``."""
        return path_weight(self.expert_length, self.steps)

    @property
    def plw_success(self) -> float:
        """ALFRED's ``s = success × min(1, L*/t)``."""
        return float(self.success) * self.path_weight

    @property
    def plw_goal_condition(self) -> float:
        """ALFRED's ``gc = goal_condition_ratio × min(1, L*/t)``."""
        return self.goal_condition_ratio * self.path_weight


def _episode_rates(scores: Sequence[EpisodeScore]) -> dict:
    lengths = [s.expert_length for s in scores]
    successes = sum(s.success for s in scores)
    return {
        "episodes": len(scores),
        "success_rate": successes / len(scores),
        "success_rate_ci": list(wilson_interval(successes, len(scores))),
        "goal_condition_rate": sum(s.goal_satisfied for s in scores) / sum(s.goal_total for s in scores),
        "plw_success_rate": _weighted_rate([s.plw_success for s in scores], lengths),
        "plw_goal_condition_rate": _weighted_rate([s.plw_goal_condition for s in scores], lengths),
    }


def summarize(scores: Sequence[EpisodeScore]) -> dict:
    """A split's metrics as ALFRED's leaderboard computes them, overall and per task type.

    ``success_rate`` = mean success, with ``success_rate_ci`` its Wilson 95 % interval ``[low, high]``
    (:func:`wilson_interval`; a list, as JSON gives it back; the other rates have none);
    ``goal_condition_rate`` = Σ satisfied / Σ total (pooled, not a mean of ratios); ``plw_success_rate``
    = Σ s·L* / Σ L*; ``plw_goal_condition_rate`` = Σ gc·L* / Σ L*; ``episodes``; and ``per_task_type``
    mapping each task type (sorted) to the same rates.
    """
    if not scores:
        raise ValueError("summarize needs at least one episode score")
    by_type: dict[str, list[EpisodeScore]] = {}
    for s in scores:
        by_type.setdefault(s.task_type, []).append(s)
    out = _episode_rates(scores)
    out["per_task_type"] = {t: _episode_rates(by_type[t]) for t in sorted(by_type)}
    return out


@dataclass(frozen=True)
class SubgoalScore:
    """One subgoal-evaluation attempt: subgoal type, success, the subgoal's expert low actions and agent steps."""

    subgoal: str
    success: bool
    expert_length: int
    steps: int

    def __post_init__(self) -> None:
        _check_lengths(self.expert_length, self.steps)

    @property
    def plw_success(self) -> float:
        """``success × min(1, L*/t)`` with the subgoal's own L*."""
        return float(self.success) * path_weight(self.expert_length, self.steps)


def summarize_subgoals(scores: Sequence[SubgoalScore]) -> dict[str, dict]:
    """Per subgoal type (sorted): ``episodes``, ``success_rate`` (mean) and ``plw_success_rate`` (Σ s·L* / Σ L*)."""
    if not scores:
        raise ValueError("summarize_subgoals needs at least one subgoal score")
    by_type: dict[str, list[SubgoalScore]] = {}
    for s in scores:
        by_type.setdefault(s.subgoal, []).append(s)
    out = {}
    for name in sorted(by_type):
        group = by_type[name]
        out[name] = {
            "episodes": len(group),
            "success_rate": sum(s.success for s in group) / len(group),
            "plw_success_rate": _weighted_rate([s.plw_success for s in group], [s.expert_length for s in group]),
        }
    return out


def _goal_set(goal_cells: Cell | Iterable[Cell]) -> set[Cell]:
    """One cell ``(i, j)`` or a collection of cells, as a set of cells."""
    if isinstance(goal_cells, tuple) and len(goal_cells) == 2 and all(isinstance(v, Integral) for v in goal_cells):
        return {goal_cells}
    return {tuple(c) for c in goal_cells}


def geodesic_distances(grid: NavGrid, goal_cells: Cell | Iterable[Cell]) -> dict[Cell, float]:
    """Geodesic distance in metres from every grid cell that can reach the goal to the nearest goal cell.

    Multi-source breadth-first search over 4-neighbour grid moves
    (:func:`moca_sim.tasks.navigation.geodesic_hops`); distance = hops × ``grid.step``.
    ``goal_cells`` is one cell or several (any of them counts as the goal).
    """
    goals = _goal_set(goal_cells)
    if not goals:
        raise ValueError("goal_cells is empty")
    return {c: h * grid.step for c, h in geodesic_hops(grid, goals).items()}


class NavigationScore(TypedDict):
    """Navigation metrics of one segment (see :func:`navigation_metrics`)."""

    navigation_error: float
    success: bool
    oracle_success: bool
    spl: float
    goal_progress: float


def navigation_metrics(
    path_cells: Sequence[Cell], goal_cells: Cell | Iterable[Cell], grid: NavGrid, radius: float = 3.0
) -> NavigationScore:
    """R2R / CVDN navigation metrics of one segment that visited ``path_cells`` in order.

    With d the geodesic distance to the goal: NE = d(end); success = NE < ``radius``; oracle success
    = min d over the path < ``radius``; SPL = success · l / max(p, l) with l = d(start) and p the
    travelled length (metres between consecutive cells; rotations cost nothing; 1 if l = p = 0 and
    successful); goal progress = d(start) − d(end). Cells off the grid or unable to reach the goal
    raise ValueError.
    """
    if not path_cells:
        raise ValueError("path_cells is empty")
    dist = geodesic_distances(grid, goal_cells)
    path = [tuple(c) for c in path_cells]
    for c in path:
        if c not in grid:
            raise ValueError(f"path cell {c} is not on the navigation grid")
        if c not in dist:
            raise ValueError(f"path cell {c} cannot reach the goal on the navigation grid")
    d = [dist[c] for c in path]
    travelled = sum(math.dist(a, b) for a, b in pairwise(path)) * grid.step
    shortest = d[0]
    success = d[-1] < radius
    longest = max(travelled, shortest)
    spl = float(success) * (shortest / longest if longest > 0 else 1.0)
    return NavigationScore(
        navigation_error=d[-1],
        success=success,
        oracle_success=min(d) < radius,
        spl=spl,
        goal_progress=d[0] - d[-1],
    )


#: nDTW's distance threshold (m): R2R's success radius, as Ilharco et al. (2019) use it.
NDTW_THRESHOLD = 3.0


def path_fidelity(path_cells: Sequence[Cell], reference_cells: Sequence[Cell], grid: NavGrid,
                  threshold: float = NDTW_THRESHOLD) -> dict[str, float]:
    """How closely a path follows a reference path: nDTW and SDTW (Ilharco et al., 2019).

    nDTW = exp(−DTW(P, R) / (|R| · ``threshold``)), where DTW is the least total geodesic distance
    (metres on the grid) over the monotone alignments of the path's cells to the reference's; SDTW
    is nDTW if the path ends within ``threshold`` of the reference's end, else 0. A cell repeated
    in a row (a rotation or a look in place) counts once in either path. 1.0 for a path that is
    its reference; cells off the grid or unable to reach a reference cell raise ValueError.

    The grid's moves go both ways, so the distances come from one breadth-first search per distinct cell of
    whichever of the two paths has fewer (a reference path crosses a house in about 30 cells; a walk that turns
    in place stands on a few).
    """
    path, reference = _dedupe(path_cells), _dedupe(reference_cells)
    if not path or not reference:
        raise ValueError("path_cells and reference_cells must not be empty")
    for r in reference:
        if r not in grid:
            raise InvalidValueError(f"goal cell {r} is not on the navigation grid")
    dist = _pair_hops(grid, {c for c in path if c in grid}, set(reference))
    for c in path:
        if (c, reference[0]) not in dist:
            raise ValueError(f"path cell {c} is not on the navigation grid or cannot reach the reference path")
    step = grid.step
    inf = math.inf
    cost = [[inf] * (len(reference) + 1) for _ in range(len(path) + 1)]
    cost[0][0] = 0.0
    for i, c in enumerate(path, 1):
        for j, r in enumerate(reference, 1):
            cost[i][j] = dist[c, r] * step + min(cost[i - 1][j], cost[i][j - 1], cost[i - 1][j - 1])
    ndtw = math.exp(-cost[-1][-1] / (len(reference) * threshold))
    return {"ndtw": ndtw, "sdtw": ndtw if dist[path[-1], reference[-1]] * step <= threshold else 0.0}


def _pair_hops(grid: NavGrid, path: set[Cell], reference: set[Cell]) -> dict[tuple[Cell, Cell], int]:
    """Grid moves between each (path cell, reference cell) pair that are joined, searched from the smaller set."""
    if len(path) < len(reference):
        return {(c, r): hops[r] for c in path for hops in (geodesic_hops(grid, (c,)),) for r in reference
                if r in hops}
    return {(c, r): hops[c] for r in reference for hops in (geodesic_hops(grid, (r,)),) for c in path if c in hops}


def _dedupe(cells: Sequence[Cell]) -> list[Cell]:
    """The cells of a path with each run of one cell kept once."""
    out: list[Cell] = []
    for c in (tuple(c) for c in cells):
        if not out or out[-1] != c:
            out.append(c)
    return out


def summarize_navigation(scores: Sequence[Mapping]) -> dict:
    """Means of :func:`navigation_metrics` over segments (success and oracle success become rates), and ``episodes``."""
    if not scores:
        raise ValueError("summarize_navigation needs at least one navigation score")
    out: dict = {"episodes": len(scores)}
    for key in NavigationScore.__annotations__:
        out[key] = sum(float(s[key]) for s in scores) / len(scores)
    return out


#: nDTW's threshold (m) for the navigation task family's episodes: the object goals' success radius
#: (``tasks.navigation.OBJECT_SUCCESS_RADIUS``), as Ilharco et al. tie it to the success threshold;
#: R2R's 3 m would make any walk in a 5 m room look faithful.
NAV_NDTW_THRESHOLD = 1.0


@dataclass(frozen=True)
class AskedQuestion:
    """One question an agent asked: its geodesic distance (m) to the goal when it asked, and after it acted on
    the answer (when it asked its next question, or at the end)."""

    before: float
    after: float

    @property
    def closer(self) -> bool:
        """Whether acting on the answer brought the agent closer to the goal."""
        return self.after < self.before


def question_metrics(asked: Sequence[AskedQuestion | Sequence[float]]) -> dict:
    """SCoA's measure of its questions (Fig. 4): ``questions`` asked, ``answers_closer`` (how many answers
    moved the agent closer to the goal: distance after < before) and ``closer_share`` (their share; None
    when no question was asked). Each question is an :class:`AskedQuestion` or a ``(before, after)`` pair."""
    items = [q if isinstance(q, AskedQuestion) else AskedQuestion(*map(float, q)) for q in asked]
    closer = sum(q.closer for q in items)
    return {"questions": len(items), "answers_closer": closer, "closer_share": closer / len(items) if items else None}


def questions_from_path(cells: Sequence[Cell], asked_at: Sequence[int], goal_cells: Cell | Iterable[Cell],
                        grid: NavGrid) -> list[AskedQuestion]:
    """The questions of a walk that visited ``cells``, asked when it was at ``cells[k]`` for each ``k`` in
    ``asked_at`` (ascending): the distance then, and when the next question was asked (the last: at the end)."""
    dist = geodesic_distances(grid, goal_cells)
    ks = list(asked_at)
    if any(not 0 <= k < len(cells) for k in ks) or ks != sorted(ks):
        raise ValueError(f"asked_at must be ascending indices into the {len(cells)} cells, got {ks}")
    ends = ks[1:] + [len(cells) - 1]
    return [AskedQuestion(dist[tuple(cells[k])], dist[tuple(cells[e])]) for k, e in zip(ks, ends)]


@dataclass(frozen=True)
class NavigationRecord:
    """One navigation episode as walked: the cells visited in order (the start first, one per step; a
    rotation repeats the cell), the goal cells, the reference path, the success radius (m), the steps
    taken and the questions asked (:class:`AskedQuestion`, or ``(before, after)`` pairs)."""

    episode_id: str
    task_type: str
    cells: tuple[Cell, ...]
    goal_cells: tuple[Cell, ...]
    reference: tuple[Cell, ...]
    success_radius: float
    steps: int
    questions: tuple[AskedQuestion, ...] = ()

    def __post_init__(self) -> None:  # (before, after) pairs are accepted as questions
        asked = tuple(q if isinstance(q, AskedQuestion) else AskedQuestion(*map(float, q)) for q in self.questions)
        object.__setattr__(self, "questions", asked)

    def to_dict(self) -> dict:
        """Plain data for a JSON line."""
        return {"episode_id": self.episode_id, "task_type": self.task_type, "cells": [list(c) for c in self.cells],
                "goal_cells": [list(c) for c in self.goal_cells], "reference": [list(c) for c in self.reference],
                "success_radius": self.success_radius, "steps": self.steps,
                "questions": [[q.before, q.after] for q in self.questions]}

    @classmethod
    def from_record(cls, record: Mapping) -> NavigationRecord:
        """Read :meth:`to_dict`'s plain data back."""
        cells = lambda v: tuple(tuple(int(x) for x in c) for c in v)  # noqa: E731
        return cls(str(record["episode_id"]), str(record["task_type"]), cells(record["cells"]),
                   cells(record["goal_cells"]), cells(record["reference"]), float(record["success_radius"]),
                   int(record["steps"]),
                   tuple(AskedQuestion(float(a), float(b)) for a, b in record.get("questions", ())))


def score_navigation_episode(record: NavigationRecord, grid: NavGrid,
                             ndtw_threshold: float = NAV_NDTW_THRESHOLD) -> dict:
    """Every navigation metric of one walked episode: :func:`navigation_metrics` with the record's success
    radius (navigation error, success, oracle success, SPL, goal progress), :func:`path_fidelity` against the
    reference path (nDTW, SDTW, with ``ndtw_threshold``) and :func:`question_metrics`; plus ``task_type``,
    ``steps`` and the shortest distance ``geodesic_distance`` (m)."""
    nav = navigation_metrics(record.cells, record.goal_cells, grid, record.success_radius)
    fidelity = path_fidelity(record.cells, record.reference, grid, ndtw_threshold)
    shortest = geodesic_distances(grid, record.goal_cells)[tuple(record.cells[0])]
    return {"episode_id": record.episode_id, "task_type": record.task_type, "steps": record.steps,
            "geodesic_distance": shortest, **nav, **fidelity, **question_metrics(record.questions)}


#: The per-episode figures :func:`summarize_navigation_episodes` averages.
NAVIGATION_MEANS = ("navigation_error", "success", "oracle_success", "spl", "goal_progress", "ndtw", "sdtw", "steps")


def summarize_navigation_episodes(scores: Sequence[Mapping]) -> dict:
    """A split's navigation metrics from :func:`score_navigation_episode`'s scores: ``episodes``; the mean
    of each of :data:`NAVIGATION_MEANS` (success and oracle success as rates ``success`` and
    ``oracle_success``) with ``success_ci`` (Wilson 95 %); ``questions_per_episode`` (mean); and
    ``closer_share`` pooled over all questions (Σ closer / Σ asked; None if none was asked); the same per
    task type under ``per_task_type``."""
    if not scores:
        raise ValueError("summarize_navigation_episodes needs at least one episode score")

    def rates(group: Sequence[Mapping]) -> dict:
        out: dict = {"episodes": len(group)}
        for key in NAVIGATION_MEANS:
            out[key] = sum(float(s[key]) for s in group) / len(group)
        out["success_ci"] = list(wilson_interval(sum(bool(s["success"]) for s in group), len(group)))
        asked = sum(int(s["questions"]) for s in group)
        out["questions_per_episode"] = asked / len(group)
        out["closer_share"] = sum(int(s["answers_closer"]) for s in group) / asked if asked else None
        return out

    by_type: dict[str, list[Mapping]] = {}
    for s in scores:
        by_type.setdefault(str(s["task_type"]), []).append(s)
    return {**rates(scores), "per_task_type": {t: rates(by_type[t]) for t in sorted(by_type)}}
