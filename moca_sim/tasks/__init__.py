"""ALFRED's seven task types, their parameters and their goal conditions."""

from moca_sim.tasks.goals import GoalProgress, goal_conditions
from moca_sim.tasks.types import TASK_TYPES, Task

__all__ = ["TASK_TYPES", "GoalProgress", "Task", "goal_conditions"]
