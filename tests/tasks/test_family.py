"""The task family registry: ALFRED's seven types registered once (then the navigation family's), an
unknown type an error naming the known ones wherever a type is looked up, and the expert's and the
language's tables complete for the families that keep entries in them."""

import numpy as np
import pytest

from moca_sim.errors import InvalidValueError, UnknownNameError
from moca_sim.expert.planner import PLANS, plan_subgoals
from moca_sim.language.annotate import goal_statement
from moca_sim.language.templates import GOAL_TEMPLATES
from moca_sim.tasks import TASK_TYPES, Task, goal_conditions
from moca_sim.tasks.alfred import ALFRED
from moca_sim.tasks.family import TaskFamily, check_table, register, tabled_types, task_types
from moca_sim.tasks.navigation import NAVIGATION_TYPES
from moca_sim.tasks.sampler import sample_task, valid_tasks

UNKNOWN = Task("fly_to_the_moon", "Apple", "Plate")


def names_the_known(error: pytest.ExceptionInfo) -> None:
    assert isinstance(error.value, UnknownNameError)
    assert "fly_to_the_moon" in str(error.value)
    assert all(t in str(error.value) for t in TASK_TYPES)


def test_alfred_is_the_registered_family_with_tables():
    assert task_types("alfred") == TASK_TYPES == tuple(t.name for t in ALFRED.types)
    assert len(TASK_TYPES) == 7
    assert task_types() == TASK_TYPES + NAVIGATION_TYPES
    assert tabled_types() == TASK_TYPES  # navigation keeps no entries in PLANS or GOAL_TEMPLATES


def test_an_unknown_type_is_an_error_naming_the_known_ones_everywhere():
    with pytest.raises(UnknownNameError) as e:
        UNKNOWN.check()
    names_the_known(e)
    with pytest.raises(UnknownNameError) as e:
        goal_conditions(UNKNOWN, {"objects": []})
    names_the_known(e)
    with pytest.raises(UnknownNameError) as e:
        valid_tasks("Kitchen", UNKNOWN.task_type)
    names_the_known(e)
    with pytest.raises(UnknownNameError) as e:
        sample_task("Kitchen", np.random.default_rng(0), UNKNOWN.task_type)
    names_the_known(e)
    with pytest.raises(UnknownNameError) as e:
        plan_subgoals(None, UNKNOWN)  # refused before the planner looks at a scene
    names_the_known(e)
    with pytest.raises(UnknownNameError) as e:
        goal_statement(UNKNOWN, np.random.default_rng(0))
    names_the_known(e)


@pytest.mark.parametrize("what, table", [("expert plan", PLANS), ("goal template", GOAL_TEMPLATES)])
def test_every_registered_type_has_an_entry_in_each_table(what, table):
    assert set(table) == set(tabled_types())
    check_table(what, table)
    with pytest.raises(InvalidValueError, match="look_at_obj_in_light"):
        check_table(what, {k: v for k, v in table.items() if k != "look_at_obj_in_light"})
    with pytest.raises(InvalidValueError, match="fly_to_the_moon"):
        check_table(what, {**table, "fly_to_the_moon": None})


def test_the_registry_refuses_a_name_taken():
    with pytest.raises(InvalidValueError, match="alfred"):
        register(TaskFamily("alfred", ()))
    with pytest.raises(InvalidValueError, match="pick_and_place_simple"):
        register(TaskFamily("alfred_again", ALFRED.types[:1]))
    with pytest.raises(InvalidValueError, match="navigation"):
        register(TaskFamily("navigation", ()))
    assert task_types() == TASK_TYPES + NAVIGATION_TYPES
