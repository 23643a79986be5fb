"""Task types and their parameters, with ALFRED's names (``pddl_params`` keys included).

A :class:`Task` is one task type with its parameters; :meth:`Task.check` refuses what ALFRED
would never ask: a task type in a room type it is not valid in, an unknown class, a receptacle
that cannot take the object, a microwave as the final receptacle of a heat task.
"""

from __future__ import annotations

from dataclasses import dataclass

from moca_sim.catalog import get_class
from moca_sim.catalog.classes import alfred_tables, check_room_type
from moca_sim.errors import InvalidValueError, check_choice

TASK_TYPES: tuple[str, ...] = tuple(alfred_tables()["task_types"])
TASK_ROOM_TYPES: dict[str, tuple[str, ...]] = {k: tuple(v) for k, v in alfred_tables()["task_room_types"].items()}
TOGGLE_TARGETS = ("DeskLamp", "FloorLamp")
MOVABLE_RECEPTACLES: tuple[str, ...] = tuple(alfred_tables()["movable_receptacles"])

#: What each kind of task needs of its object, and where its final receptacle may not be.
_NEEDS = {
    "pick_clean_then_place_in_recep": ("cleanable", {"SinkBasin", "BathtubBasin"}),
    "pick_heat_then_place_in_recep": ("heatable", {"Microwave"}),
    "pick_cool_then_place_in_recep": ("coolable", {"Fridge"}),
}


@dataclass(frozen=True)
class Task:
    """One task: its type and ALFRED's ``pddl_params``."""

    task_type: str
    object_target: str
    parent_target: str = ""
    mrecep_target: str = ""
    toggle_target: str = ""
    object_sliced: bool = False

    @property
    def target_class(self) -> str:
        """The class the goal is about: the sliced form when the task slices its object."""
        return get_class(self.object_target).sliced_form if self.object_sliced else self.object_target

    def pddl_params(self) -> dict:
        """ALFRED's ``pddl_params`` block."""
        return {
            "object_target": self.object_target,
            "parent_target": self.parent_target,
            "mrecep_target": self.mrecep_target,
            "toggle_target": self.toggle_target,
            "object_sliced": self.object_sliced,
        }

    def check(self, room_type: str | None = None) -> Task:
        """Raise an error saying why, if this task is one ALFRED would not pose (in ``room_type``)."""
        check_choice("task type", self.task_type, TASK_TYPES)
        obj = get_class(self.object_target)
        if room_type is not None:
            check_room_type(room_type)
            if room_type not in TASK_ROOM_TYPES[self.task_type]:
                raise InvalidValueError(f"{self.task_type} is not posed in a {room_type}; "
                                        f"it is valid in {', '.join(TASK_ROOM_TYPES[self.task_type])}")
        if not obj.pickupable:
            raise InvalidValueError(f"a {obj.name} cannot be picked up, so it cannot be the object of a task")
        if self.object_sliced and obj.sliced_form is None:
            raise InvalidValueError(f"a {obj.name} cannot be sliced")
        target = self.target_class
        if self.task_type == "look_at_obj_in_light":
            check_choice("toggle target", self.toggle_target, TOGGLE_TARGETS)
            return self
        parent = get_class(self.parent_target)
        if self.task_type == "pick_and_place_with_movable_recep":
            check_choice("movable receptacle", self.mrecep_target, MOVABLE_RECEPTACLES)
            if target not in get_class(self.mrecep_target).accepts:
                raise InvalidValueError(f"a {self.mrecep_target} does not accept a {target}")
            if self.mrecep_target not in parent.accepts:
                raise InvalidValueError(f"a {parent.name} does not accept a {self.mrecep_target}")
            return self
        if target not in parent.accepts:
            raise InvalidValueError(f"a {parent.name} does not accept a {target}")
        if self.task_type in _NEEDS:
            needed, banned = _NEEDS[self.task_type]
            if not getattr(get_class(target), needed):
                raise InvalidValueError(f"a {target} is not {needed}, so it cannot be the object of {self.task_type}")
            if parent.name in banned:
                raise InvalidValueError(f"the {parent.name} cannot be the final receptacle of {self.task_type}")
        return self
