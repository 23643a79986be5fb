"""Task families and their types (ALFRED's seven: ``moca_sim.tasks.alfred``; navigation:
``moca_sim.tasks.navigation``), their parameters and their goal conditions."""

from moca_sim.tasks.alfred import TASK_TYPES  # importing it registers the alfred family
from moca_sim.tasks.navigation import NAVIGATION_TYPES  # and this the navigation family
from moca_sim.tasks.goals import GoalProgress, goal_conditions
from moca_sim.tasks.types import Task

__all__ = ["NAVIGATION_TYPES", "TASK_TYPES", "GoalProgress", "Task", "goal_conditions"]
