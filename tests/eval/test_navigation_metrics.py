"""The navigation task family's metrics against hand-computed values on a hand-built grid, and the
baselines in a real room: the shortest-path agent at the ceiling, a random walker far below it."""

import math

import pytest

from moca_sim.eval.metrics import (
    AskedQuestion,
    NavigationRecord,
    question_metrics,
    questions_from_path,
    score_navigation_episode,
    summarize_navigation_episodes,
)
from moca_sim.eval.navigation import RandomWalkAgent, ShortestPathAgent, evaluate_navigation, rollout
from moca_sim.scene import generate_scene
from moca_sim.scene.navgrid import NavGrid
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import sample_navigation_episodes

#: A corridor of 9 cells along x (0.25 m apart) with a side cell above its middle.
GRID = NavGrid(0.25, tuple((i, 0) for i in range(9)) + ((4, 1),))
GOAL = ((8, 0),)
REFERENCE = tuple((i, 0) for i in range(9))


def record(cells, questions=(), radius=1.0):
    return NavigationRecord("e", "navigate_to_object", tuple(cells), GOAL, REFERENCE, radius, len(cells) - 1,
                            tuple(questions))


def test_a_walk_that_stops_short_by_hand():
    # walks (0,0) → (4,0), detours to (4,1) and back, walks on to (6,0): 8 moves, 2 m walked
    cells = [(i, 0) for i in range(5)] + [(4, 1), (4, 0), (5, 0), (6, 0)]
    s = score_navigation_episode(record(cells), GRID)
    assert s["geodesic_distance"] == 2.0
    assert s["navigation_error"] == 0.5  # (6,0) is 2 steps from (8,0)
    assert s["success"] and s["oracle_success"]  # 0.5 < 1.0
    assert s["spl"] == 1.0  # S·l / max(p, l): l = 2.0, p = 8 moves × 0.25 = 2.0 (the detour cost what
    # stopping short saved)
    assert s["goal_progress"] == 1.5
    # nDTW: (4,1) is 0.25 from (4,0); (5,0)->(5,0), (6,0)->(6,0); the reference's (7,0), (8,0) are matched to (6,0):
    # DTW = 0.25 (the detour) + 0.25 + 0.5 = 1.0, over |R| = 9 and the 1 m threshold
    assert s["ndtw"] == pytest.approx(math.exp(-1.0 / 9))
    assert s["sdtw"] == pytest.approx(s["ndtw"])  # it ends within 1 m of the reference's end
    tight = score_navigation_episode(record(cells, radius=0.5), GRID)
    assert not tight["success"] and tight["oracle_success"] is False and tight["spl"] == 0.0


def test_spl_divides_by_the_longer_of_walked_and_shortest():
    cells = [(i, 0) for i in range(5)] + [(4, 1), (4, 0)] + [(i, 0) for i in range(5, 9)]
    s = score_navigation_episode(record(cells), GRID)
    assert s["navigation_error"] == 0.0 and s["success"]
    assert s["spl"] == pytest.approx(2.0 / 2.5)  # 10 moves walked, 8 needed
    assert s["goal_progress"] == 2.0


def test_questions_by_hand():
    asked = [AskedQuestion(2.0, 1.5), AskedQuestion(1.5, 1.75), (1.0, 0.5)]
    assert question_metrics(asked) == {"questions": 3, "answers_closer": 2, "closer_share": pytest.approx(2 / 3)}
    assert question_metrics([]) == {"questions": 0, "answers_closer": 0, "closer_share": None}
    cells = [(0, 0), (1, 0), (2, 0), (1, 0), (2, 0), (3, 0)]
    qs = questions_from_path(cells, [0, 2, 3], GOAL, GRID)
    assert qs == [AskedQuestion(2.0, 1.5), AskedQuestion(1.5, 1.75), AskedQuestion(1.75, 1.25)]
    with pytest.raises(ValueError, match="ascending"):
        questions_from_path(cells, [3, 1], GOAL, GRID)


def test_the_summary_pools_questions_and_round_trips_records():
    a = score_navigation_episode(record(REFERENCE, [(2.0, 1.0)]), GRID)
    b = score_navigation_episode(record([(0, 0), (1, 0)], [(2.0, 1.75), (1.75, 2.0), (2.0, 2.0)]), GRID)
    summary = summarize_navigation_episodes([a, b])
    assert summary["episodes"] == 2 and summary["success"] == 0.5 and summary["spl"] == 0.5
    assert summary["navigation_error"] == pytest.approx((0.0 + 1.75) / 2)
    assert summary["questions_per_episode"] == 2.0
    assert summary["closer_share"] == pytest.approx(2 / 4)  # pooled over the 4 questions, not a mean of shares
    assert summary["per_task_type"]["navigate_to_object"]["episodes"] == 2
    low, high = summary["success_ci"]
    assert low < 0.5 < high
    r = record(REFERENCE, [(2.0, 1.0)])
    assert NavigationRecord.from_record(r.to_dict()) == r
    with pytest.raises(ValueError):
        summarize_navigation_episodes([])


@pytest.fixture(scope="module")
def rooms():
    out = []
    for room_type, seed in (("LivingRoom", 0), ("Kitchen", 1)):
        spec = generate_scene(room_type, seed)
        out.append((spec, sample_navigation_episodes(spec, range(6))))
    return out


def test_the_shortest_path_agent_is_the_ceiling_and_random_far_below(rooms):
    with Simulator(SimConfig(width=32, height=32)) as sim:
        scores, best = evaluate_navigation(rooms, ShortestPathAgent(), sim)
        _, random = evaluate_navigation(rooms, RandomWalkAgent(seed=0), sim)
        spec, episodes = rooms[0]
        walked = rollout(sim, spec, episodes[0], ShortestPathAgent())
    assert best["episodes"] == 12
    assert best["success"] == 1.0 and best["spl"] == 1.0 and best["ndtw"] == 1.0 and best["navigation_error"] == 0.0
    assert best["oracle_success"] == 1.0 and best["sdtw"] == 1.0
    assert all(s["goal_progress"] == pytest.approx(s["geodesic_distance"]) for s in scores)
    assert walked.cells[0] == episodes[0].start_cell and walked.cells[-1] == episodes[0].path[-1]
    assert random["success"] <= 0.5 and random["spl"] < 0.3 and random["ndtw"] < 0.7
    assert random["navigation_error"] > 1.0
