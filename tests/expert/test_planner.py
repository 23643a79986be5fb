"""The expert: ALFRED's subgoals for a task, carried out in the simulator to goal satisfaction."""

import pytest

from moca_sim.expert.planner import PlanningError, plan_subgoals, replay, solve
from moca_sim.scene import generate_scene
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks import Task


@pytest.mark.parametrize("task", [
    Task("pick_and_place_simple", "Apple", "Fridge"),
    Task("pick_cool_then_place_in_recep", "Apple", "CounterTop"),
    Task("pick_heat_then_place_in_recep", "Apple", "CounterTop"),
    Task("pick_clean_then_place_in_recep", "Mug", "CounterTop"),
])
def test_the_expert_satisfies_kitchen_tasks(task):
    spec = generate_scene("Kitchen", 0, require={task.object_target: 1})
    config = SimConfig(width=160, height=160)  # ALFRED's 10-pixel visibility is meant for 300x300 frames
    with Simulator(config) as sim:
        sim.reset(spec, seed=0)
        demo = solve(sim, task.check("Kitchen"))
    assert demo.progress.goal_satisfied, demo.progress
    assert [s.action for s in demo.subgoals].count("GotoLocation") >= 2
    assert all(s.high_idx < len(demo.subgoals) for s in demo.steps)
    assert all((s.mask_runs is None) == (s.object_id is None) for s in demo.steps)
    # the recorded actions and masks alone replay to the goal in a fresh simulator
    assert replay(spec, demo, task, config).goal_satisfied


def test_heating_follows_alfreds_macro_sequence():
    spec = generate_scene("Kitchen", 0)
    with Simulator(SimConfig(width=48, height=48)) as sim:
        sim.reset(spec)
        plan = [s.action for s in plan_subgoals(sim, Task("pick_heat_then_place_in_recep", "Apple", "CounterTop"))]
    heat = ["OpenObject", "PutObject", "CloseObject", "ToggleObjectOn", "ToggleObjectOff", "OpenObject", "PickupObject", "CloseObject"]
    i = plan.index("GotoLocation", 2)
    assert plan[i + 1:i + 1 + len(heat)] == heat


def test_a_missing_object_is_a_planning_error():
    with Simulator(SimConfig(width=48, height=48)) as sim:
        sim.reset(generate_scene("Bathroom", 0))
        with pytest.raises(PlanningError, match="no Apple"):
            plan_subgoals(sim, Task("pick_and_place_simple", "Apple", "CounterTop"))
