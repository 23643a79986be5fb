"""ALFRED's metrics on hand-built episodes, subgoals and a small hand-made navigation grid."""

import json
import math

import pytest

from moca_sim.eval.metrics import (
    EpisodeScore,
    SubgoalScore,
    geodesic_distances,
    path_fidelity,
    navigation_metrics,
    paired_difference,
    path_weight,
    summarize,
    summarize_navigation,
    summarize_subgoals,
    wilson_interval,
)
from moca_sim.errors import InvalidValueError
from moca_sim.scene.navgrid import NavGrid

SIMPLE, HEAT = "pick_and_place_simple", "pick_heat_then_place_in_recep"

# A: success, 1/1 conditions, L* = 10, t = 20  -> weight 10/20 = 0.5
A = EpisodeScore(SIMPLE, True, 1, 1, expert_length=10, steps=20)
# B: failure, 2/3 conditions, L* = 30, t = 15  -> weight min(1, 30/15) = 1
B = EpisodeScore(HEAT, False, 2, 3, expert_length=30, steps=15)
# C: failure, 0/1 conditions, L* = 20, t = 10  -> weight 1
C = EpisodeScore(SIMPLE, False, 0, 1, expert_length=20, steps=10)


def test_episode_properties():
    assert A.goal_condition_ratio == 1.0
    assert A.path_weight == pytest.approx(0.5)
    assert A.plw_success == pytest.approx(0.5)
    assert A.plw_goal_condition == pytest.approx(0.5)
    assert B.goal_condition_ratio == pytest.approx(2 / 3)
    assert B.path_weight == 1.0  # shorter than the expert: capped at 1
    assert B.plw_success == 0.0
    assert B.plw_goal_condition == pytest.approx(2 / 3)


def test_long_path_is_weighted_down():
    # t ≫ L*: weight 10/1000 = 0.01
    long = EpisodeScore(SIMPLE, True, 1, 1, expert_length=10, steps=1000)
    assert long.plw_success == pytest.approx(0.01)
    assert long.plw_goal_condition == pytest.approx(0.01)
    assert summarize([long])["plw_success_rate"] == pytest.approx(0.01)
    assert summarize([long])["success_rate"] == 1.0


def test_zero_steps_count_as_one():
    assert path_weight(5, 0) == 1.0
    assert EpisodeScore(SIMPLE, True, 1, 1, expert_length=1, steps=0).path_weight == 1.0


def test_summarize_two_episodes():
    out = summarize([A, B])
    assert out["episodes"] == 2
    # SR = (1 + 0) / 2
    assert out["success_rate"] == pytest.approx(0.5)
    # GC pooled = (1 + 2) / (1 + 3) = 0.75; the mean of ratios would be (1 + 2/3) / 2 = 0.8333
    assert out["goal_condition_rate"] == pytest.approx(0.75)
    assert out["goal_condition_rate"] != pytest.approx((A.goal_condition_ratio + B.goal_condition_ratio) / 2)
    # PLW SR = (0.5·10 + 0·30) / 40 = 0.125
    assert out["plw_success_rate"] == pytest.approx(0.125)
    # PLW GC = (0.5·10 + (2/3)·30) / 40 = (5 + 20) / 40 = 0.625
    assert out["plw_goal_condition_rate"] == pytest.approx(0.625)


def test_summarize_per_task_type():
    out = summarize([B, A, C])
    assert list(out["per_task_type"]) == [SIMPLE, HEAT]  # sorted
    simple, heat = out["per_task_type"][SIMPLE], out["per_task_type"][HEAT]
    assert "per_task_type" not in simple
    # each rate's Wilson interval (SR only): simple 1 of 2, heat 0 of 1, all 1 of 3
    assert simple.pop("success_rate_ci") == pytest.approx([0.094529, 0.905471], abs=1e-6)
    assert heat.pop("success_rate_ci") == pytest.approx([0.0, 0.793457], abs=1e-6)
    assert out["success_rate_ci"] == list(wilson_interval(1, 3))
    # simple = A, C: SR 1/2, GC (1 + 0)/(1 + 1), PLW SR = PLW GC = (0.5·10 + 0·20) / 30 = 1/6
    assert simple == pytest.approx(
        {
            "episodes": 2,
            "success_rate": 0.5,
            "goal_condition_rate": 0.5,
            "plw_success_rate": 1 / 6,
            "plw_goal_condition_rate": 1 / 6,
        }
    )
    # heat = B: SR 0, GC 2/3, PLW SR 0, PLW GC (2/3)·30 / 30
    assert heat == pytest.approx(
        {
            "episodes": 1,
            "success_rate": 0.0,
            "goal_condition_rate": 2 / 3,
            "plw_success_rate": 0.0,
            "plw_goal_condition_rate": 2 / 3,
        }
    )
    # overall: SR 1/3, GC 3/5, PLW SR 5/60, PLW GC (5 + 20 + 0) / 60
    assert out["success_rate"] == pytest.approx(1 / 3)
    assert out["goal_condition_rate"] == pytest.approx(3 / 5)
    assert out["plw_success_rate"] == pytest.approx(5 / 60)
    assert out["plw_goal_condition_rate"] == pytest.approx(25 / 60)


# Worked by hand (z = 1.96, z² = 3.8416): with p = k/n, centre = (p + z²/2n) / (1 + z²/n) and
# half width = z / (1 + z²/n) · sqrt(p(1−p)/n + z²/4n²).
#   0/100:  centre = half = 0.019208 / 1.038416 = 0.018498          -> (0, 0.036995)
#  50/100:  centre 0.5, half = 1.887490 · sqrt(0.00259604) = 0.096170 -> (0.403830, 0.596170)
#  10/100:  centre = 0.119208 / 1.038416 = 0.114798,
#           half = 1.887490 · sqrt(0.0009 + 0.00009604) = 0.059569    -> (0.055229, 0.174367)
#   1/1:    (2.9208 ± 1.96 · 0.98) / 4.8416                           -> (1 / 4.8416, 1) = (0.206543, 1)
WILSON = [
    (0, 100, (0.0, 0.036995)),
    (10, 100, (0.055229, 0.174367)),
    (12, 100, (0.069993, 0.198123)),
    (50, 100, (0.403830, 0.596170)),
    (100, 100, (0.963005, 1.0)),
    (3, 10, (0.107789, 0.603227)),
    (1, 1, (0.206543, 1.0)),
    (0, 1, (0.0, 0.793457)),
]


@pytest.mark.parametrize(("successes", "n", "expected"), WILSON)
def test_wilson_interval_matches_hand_computed_values(successes, n, expected):
    low, high = wilson_interval(successes, n)
    assert (low, high) == pytest.approx(expected, abs=1e-4)
    assert (low, high) == pytest.approx(expected, abs=1e-6)  # the hand values are rounded to 6 places
    assert 0.0 <= low <= successes / n <= high <= 1.0


def test_wilson_interval_is_exact_at_the_ends_and_symmetric():
    assert wilson_interval(0, 100)[0] == 0.0 and wilson_interval(100, 100)[1] == 1.0
    for k in range(11):
        low, high = wilson_interval(k, 10)
        mirror_low, mirror_high = wilson_interval(10 - k, 10)
        assert low == pytest.approx(1 - mirror_high) and high == pytest.approx(1 - mirror_low)
    # wider at a higher confidence, narrower with more episodes
    assert wilson_interval(10, 100, z=2.576)[0] < wilson_interval(10, 100)[0]
    width = [hi - lo for lo, hi in (wilson_interval(10, 100), wilson_interval(100, 1000))]
    assert width[1] < width[0] / 2


@pytest.mark.parametrize(
    ("successes", "n", "z", "named"),
    [(5, 4, 1.96, "5"), (-1, 4, 1.96, "-1"), (0, 0, 1.96, "n must be at least 1"), (1, -3, 1.96, "-3"),
     (1.5, 4, 1.96, "1.5"), (1, 4.0, 1.96, "4.0"), (1, 4, 0.0, "z"), (1, 4, float("nan"), "nan")],
)
def test_wilson_interval_refuses_bad_input(successes, n, z, named):
    with pytest.raises(InvalidValueError, match=named):
        wilson_interval(successes, n, z)


def test_the_paired_difference_is_the_mean_difference_with_its_t_interval():
    # d = (2, 0, 1): mean 1, sd 1, t(0.975, 2 dof) = 4.302653, half-width 4.302653 / sqrt(3) = 2.484138
    mean, low, high = paired_difference([3, 1, 2], [1, 1, 1])
    assert (mean, low, high) == pytest.approx((1.0, -1.484138, 3.484138), abs=1e-6)
    # what the episodes share cancels: the same gap on hard and easy episodes is certain
    assert paired_difference([0.5, 3.5, 1.5], [0.0, 3.0, 1.0]) == pytest.approx((0.5, 0.5, 0.5))
    assert paired_difference([3, 1, 2], [1, 1, 1], level=0.5)[2] < high


@pytest.mark.parametrize(("a", "b", "level", "named"), [([1, 2], [1], 0.95, "2 and 1"), ([1], [2], 0.95, "got 1"),
                                                        ([1, 2], [2, 1], 1.0, "level")])
def test_the_paired_difference_refuses_bad_input(a, b, level, named):
    with pytest.raises(InvalidValueError, match=named):
        paired_difference(a, b, level)


def test_summary_interval_survives_json():
    out = summarize([A, B, C])
    assert out["success_rate_ci"] == pytest.approx([0.061490, 0.792345], abs=1e-6)
    assert json.loads(json.dumps(out)) == out  # a list, so a summary read back equals the one written
    assert "goal_condition_rate_ci" not in out


def test_from_record_reads_jsonl_lines():
    line = json.dumps(
        {
            "task_type": HEAT,
            "success": False,
            "goal_satisfied": 2,
            "goal_total": 3,
            "expert_length": 30,
            "steps": 15,
            "seed": 7,
        }
    )
    assert EpisodeScore.from_record(json.loads(line)) == B
    with pytest.raises(ValueError, match="steps"):
        EpisodeScore.from_record(
            {"task_type": SIMPLE, "success": True, "goal_satisfied": 1, "goal_total": 1, "expert_length": 3}
        )


def test_episode_errors():
    with pytest.raises(ValueError, match="at least one"):
        summarize([])
    with pytest.raises(ValueError, match="4/3"):
        EpisodeScore(SIMPLE, True, 4, 3, 10, 10)
    with pytest.raises(ValueError, match="expert_length"):
        EpisodeScore(SIMPLE, True, 1, 1, 0, 10)


def test_summarize_subgoals():
    scores = [
        SubgoalScore("PickupObject", True, expert_length=1, steps=3),  # weight 1/3
        SubgoalScore("GotoLocation", True, expert_length=8, steps=16),  # weight 0.5
        SubgoalScore("GotoLocation", False, expert_length=12, steps=10),  # 0
        SubgoalScore("GotoLocation", True, expert_length=4, steps=2),  # weight 1
    ]
    out = summarize_subgoals(scores)
    assert list(out) == ["GotoLocation", "PickupObject"]
    # Goto: SR 2/3; PLW SR = (0.5·8 + 0·12 + 1·4) / 24 = 1/3
    assert out["GotoLocation"] == pytest.approx({"episodes": 3, "success_rate": 2 / 3, "plw_success_rate": 1 / 3})
    # Pickup: SR 1; PLW SR = (1/3)·1 / 1
    assert out["PickupObject"] == pytest.approx({"episodes": 1, "success_rate": 1.0, "plw_success_rate": 1 / 3})
    with pytest.raises(ValueError, match="at least one"):
        summarize_subgoals([])


# An L-shaped corridor along j = 0 then i = 4, a dead-end spur at i = 2 and an island at (0, 4):
#
#   j=4  I . . . G
#   j=3          #
#   j=2      #   #
#   j=1      #   #
#   j=0  S # # # #
#        0 1 2 3 4  (i)
GRID = NavGrid(
    step=0.25,
    cells=((0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (2, 1), (2, 2), (4, 1), (4, 2), (4, 3), (4, 4), (0, 4)),
)
GOAL = (4, 4)
DIRECT = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (4, 0), (4, 1), (4, 2), (4, 3), (4, 4)]  # (4, 0) twice: a rotation
DETOUR = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (2, 1), (2, 0), (3, 0), (4, 0), (4, 1), (4, 2), (4, 3), (4, 4)]
OVERSHOOT_BACK = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (4, 1), (4, 2), (4, 1), (4, 0)]
SHORT = [(0, 0), (1, 0), (2, 0)]


def test_geodesic_distances_follow_the_corridor():
    d = geodesic_distances(GRID, GOAL)
    # 8 hops from the start: 2.0 m, though the straight line is √32·0.25 ≈ 1.41 m
    assert d[(0, 0)] == pytest.approx(2.0)
    assert math.dist((0, 0), GOAL) * GRID.step == pytest.approx(1.414, abs=1e-3)
    assert d[(2, 2)] == pytest.approx(2.0)  # 2 down the spur, 2 along, 4 up
    assert d[GOAL] == 0.0
    assert (0, 4) not in d  # the island cannot reach the goal
    assert geodesic_distances(GRID, {GOAL}) == d


def test_geodesic_distances_to_several_goal_cells():
    d = geodesic_distances(GRID, {(4, 4), (0, 0)})
    assert d[(2, 0)] == pytest.approx(0.5)  # 2 hops to (0, 0)
    assert d[(4, 0)] == pytest.approx(1.0)  # 4 hops either way
    assert d[(2, 2)] == pytest.approx(1.0)  # 4 hops to (0, 0), 8 to (4, 4)


def test_direct_path():
    m = navigation_metrics(DIRECT, GOAL, GRID, radius=0.75)
    # p = 8 hops = 2.0 m (the rotation costs nothing), l = 2.0 m
    assert m == pytest.approx(
        {"navigation_error": 0.0, "success": True, "oracle_success": True, "spl": 1.0, "goal_progress": 2.0}
    )


def test_detour_lowers_spl():
    m = navigation_metrics(DETOUR, GOAL, GRID, radius=0.75)
    # p = 12 hops = 3.0 m, l = 2.0 m: SPL = 2/3
    assert m["success"] and m["navigation_error"] == 0.0
    assert m["spl"] == pytest.approx(2 / 3)
    assert m["goal_progress"] == pytest.approx(2.0)


def test_failure_with_oracle_success():
    m = navigation_metrics(OVERSHOOT_BACK, GOAL, GRID, radius=0.75)
    # passes (4, 2) at 0.5 m < 0.75, ends at (4, 0), 1.0 m from the goal
    assert m == pytest.approx(
        {"navigation_error": 1.0, "success": False, "oracle_success": True, "spl": 0.0, "goal_progress": 1.0}
    )


def test_stopping_short_depends_on_the_radius():
    # ends at (2, 0): 6 hops = 1.5 m from the goal, travelled 0.5 m
    m = navigation_metrics(SHORT, GOAL, GRID, radius=0.75)
    assert m == pytest.approx(
        {"navigation_error": 1.5, "success": False, "oracle_success": False, "spl": 0.0, "goal_progress": 0.5}
    )
    m = navigation_metrics(SHORT, GOAL, GRID)  # the default 3 m radius: success, SPL = 2.0 / max(0.5, 2.0)
    assert m["success"] and m["spl"] == pytest.approx(1.0)


def test_moving_away_gives_negative_progress():
    m = navigation_metrics([(4, 0), (3, 0), (2, 0), (2, 1), (2, 2)], GOAL, GRID, radius=0.75)
    assert m["goal_progress"] == pytest.approx(1.0 - 2.0)


def test_starting_at_the_goal():
    assert navigation_metrics([GOAL, GOAL], GOAL, GRID)["spl"] == 1.0  # l = p = 0
    assert navigation_metrics([GOAL, (4, 3), GOAL], GOAL, GRID)["spl"] == 0.0  # l = 0, p = 0.5


def test_summarize_navigation():
    out = summarize_navigation(
        [navigation_metrics(p, GOAL, GRID, radius=0.75) for p in (DIRECT, DETOUR, OVERSHOOT_BACK)]
    )
    # NE (0 + 0 + 1)/3, SR 2/3, OSR 1, SPL (1 + 2/3 + 0)/3 = 5/9, GP (2 + 2 + 1)/3
    assert out == pytest.approx(
        {
            "episodes": 3,
            "navigation_error": 1 / 3,
            "success": 2 / 3,
            "oracle_success": 1.0,
            "spl": 5 / 9,
            "goal_progress": 5 / 3,
        }
    )
    with pytest.raises(ValueError, match="at least one"):
        summarize_navigation([])


def test_navigation_errors_name_the_cell():
    with pytest.raises(ValueError, match=r"\(9, 9\).*not on the navigation grid"):
        navigation_metrics([(0, 0), (9, 9)], GOAL, GRID)
    with pytest.raises(ValueError, match=r"\(0, 4\).*cannot reach"):
        navigation_metrics([(0, 4)], GOAL, GRID)
    with pytest.raises(ValueError, match=r"goal cell \(5, 5\)"):
        geodesic_distances(GRID, (5, 5))
    with pytest.raises(ValueError, match="empty"):
        geodesic_distances(GRID, set())
    with pytest.raises(ValueError, match="empty"):
        navigation_metrics([], GOAL, GRID)


def test_path_fidelity_is_one_for_the_reference_and_falls_with_the_detour():
    assert path_fidelity(DIRECT, DIRECT, GRID) == {"ndtw": 1.0, "sdtw": 1.0}
    # one step off the reference and back, against a 3-cell reference: DTW = 0.25 m
    detour = path_fidelity([(0, 0), (1, 0), (2, 0), (2, 1), (2, 0)], [(0, 0), (1, 0), (2, 0)], GRID)
    assert detour["ndtw"] == pytest.approx(math.exp(-0.25 / (3 * 3.0)))
    long = path_fidelity(DETOUR, DIRECT, GRID)
    assert detour["ndtw"] > long["ndtw"] > 0.9 and long["sdtw"] == long["ndtw"]   # ends at the goal


def test_sdtw_is_zero_for_a_path_that_stops_far_from_the_reference_end():
    short = path_fidelity(SHORT, DIRECT, GRID, threshold=0.5)
    assert short["sdtw"] == 0.0 and 0.0 < short["ndtw"] < 1.0
    assert path_fidelity(SHORT, DIRECT, GRID, threshold=2.0)["sdtw"] > 0.0   # (2, 0) is 1.5 m from (4, 4)


def test_path_fidelity_refuses_empty_paths_and_cells_off_the_grid():
    with pytest.raises(ValueError, match="empty"):
        path_fidelity([], DIRECT, GRID)
    with pytest.raises(ValueError, match="cannot reach"):
        path_fidelity([(0, 4)], DIRECT, GRID)   # the island


def _fidelity_by_definition(path_cells, reference_cells, grid, threshold=3.0):
    """nDTW and SDTW straight from the definition: a search from every reference cell (how path_fidelity ran)."""
    dedupe = lambda cells: [c for k, c in enumerate(cells) if k == 0 or cells[k - 1] != c]  # noqa: E731
    path, reference = dedupe([tuple(c) for c in path_cells]), dedupe([tuple(c) for c in reference_cells])
    to_reference = [geodesic_distances(grid, r) for r in reference]
    cost = [[math.inf] * (len(reference) + 1) for _ in range(len(path) + 1)]
    cost[0][0] = 0.0
    for i, c in enumerate(path, 1):
        for j, dist in enumerate(to_reference, 1):
            cost[i][j] = dist[c] + min(cost[i - 1][j], cost[i][j - 1], cost[i - 1][j - 1])
    ndtw = math.exp(-cost[-1][-1] / (len(reference) * threshold))
    return {"ndtw": ndtw, "sdtw": ndtw if to_reference[-1][path[-1]] <= threshold else 0.0}


def test_path_fidelity_searches_from_the_smaller_side_and_gives_the_definitions_figures():
    import random

    rng = random.Random(0)
    corridor = [c for c in GRID.cells if c != (0, 4)]
    walks = [DIRECT, DETOUR, SHORT, OVERSHOOT_BACK, [(2, 2)] * 5, [(4, 4), (4, 3)]]
    walks += [[rng.choice(corridor) for _ in range(rng.randint(1, 15))] for _ in range(30)]
    for path in walks:
        for reference in (DIRECT, SHORT, [(2, 2), (2, 1)], path):
            for threshold in (0.5, 3.0):
                assert path_fidelity(path, reference, GRID, threshold) == _fidelity_by_definition(
                    path, reference, GRID, threshold)   # to the last bit, from either side
    with pytest.raises(InvalidValueError, match=r"goal cell \(9, 9\) is not on the navigation grid"):
        path_fidelity(DIRECT, [(9, 9)], GRID)
    with pytest.raises(ValueError, match=r"path cell \(9, 9\) is not on the navigation grid"):
        path_fidelity([(0, 0), (9, 9)], DIRECT, GRID)
