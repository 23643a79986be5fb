"""Task families: the one home of each task type, behind one interface, and the registry of them.

A :class:`TaskType` holds everything the tasks layer knows of one type: the room types it is posed
in, what its parameters must satisfy (:meth:`TaskType.check`), the tasks it can pose in a room
(:meth:`TaskType.candidates`), what the scene must hold for it, and its goal conditions
(:meth:`TaskType.count`). A :class:`TaskFamily` is a named group of types (ALFRED's seven are
``moca_sim.tasks.alfred``), and :func:`register` adds one, refusing a name already taken.

The layers above keep their per-type code next to their own (the expert's plans, the goal
templates) in a table keyed by task type, and look entries up with :func:`table_entry`; their
tables are checked against the registry with :func:`check_table`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

from moca_sim.errors import InvalidValueError, UnknownNameError

if TYPE_CHECKING:
    from moca_sim.tasks.goals import GoalState
    from moca_sim.tasks.types import Task

T = TypeVar("T")


@dataclass(frozen=True)
class TaskType(ABC):
    """One task type: its name, the room types it is posed in, how many goal conditions it has
    before slicing adds its own, how many copies of its object the goal needs, and the fixture its
    object is treated in (which the room must have) with the metadata record of treated objects."""

    name: str
    room_types: tuple[str, ...]
    base_conditions: int
    copies: int = 1
    treated_in: str | None = None
    record: str | None = None

    def posed_in(self, room_type: str, present: set[str]) -> bool:
        """Whether this type is posed in ``room_type`` whose rooms hold the classes ``present``."""
        return room_type in self.room_types and (self.treated_in is None or self.treated_in in present)

    def slices(self, object_class: str) -> bool:
        """Whether a sliced task of this type may have ``object_class`` as its object."""
        return True

    @abstractmethod
    def check(self, task: Task) -> None:
        """Raise :class:`InvalidValueError` saying why, if ``task``'s targets do not fit this type
        (the object itself is checked by :meth:`Task.check`)."""

    @abstractmethod
    def candidates(self, object_class: str, sliced: bool, receptacles: list[str], present: set[str]) -> list[Task]:
        """The tasks of this type about ``object_class`` in a room holding ``present`` (its
        ``receptacles`` sorted), before :meth:`Task.check` filters them."""

    @abstractmethod
    def count(self, task: Task, state: GoalState) -> int:
        """How many of ``task``'s goal conditions hold in ``state``, apart from slicing's."""


@dataclass(frozen=True)
class TaskFamily:
    """A named group of task types, registered together. ``tables`` says whether the layers above keep
    its types in their per-type tables (the expert's ``PLANS``, the ``GOAL_TEMPLATES``; see
    :func:`check_table`): ALFRED's family does; a family with its own expert and language (navigation,
    ``moca_sim.tasks.navigation``) does not."""

    name: str
    types: tuple[TaskType, ...]
    tables: bool = True


_FAMILIES: dict[str, TaskFamily] = {}
_TYPES: dict[str, TaskType] = {}
_TABLED: dict[str, TaskType] = {}  # the types of families that keep table entries


def register(family: TaskFamily) -> TaskFamily:
    """Add ``family`` and its types to the registry; a family or type name already there is refused
    (and nothing is added)."""
    if family.name in _FAMILIES:
        raise InvalidValueError(f"a task family named {family.name!r} is registered already")
    names = [t.name for t in family.types]
    taken = sorted({n for n in names if n in _TYPES or names.count(n) > 1})
    if taken:
        raise InvalidValueError(f"task family {family.name!r}: task types {', '.join(taken)} are registered already")
    _FAMILIES[family.name] = family
    _TYPES.update((t.name, t) for t in family.types)
    if family.tables:
        _TABLED.update((t.name, t) for t in family.types)
    return family


def family(name: str) -> TaskFamily:
    """The registered task family ``name``; :class:`UnknownNameError` naming the registered ones if none."""
    if name not in _FAMILIES:
        raise UnknownNameError("task family", name, _FAMILIES)
    return _FAMILIES[name]


def task_type(name: str) -> TaskType:
    """The registered task type ``name``; :class:`UnknownNameError` naming the registered ones if none."""
    if name not in _TYPES:
        raise UnknownNameError("task type", name, _TYPES)
    return _TYPES[name]


def task_types(family_name: str | None = None) -> tuple[str, ...]:
    """The names of every registered task type (of one family, if given), in the order they were registered."""
    if family_name is not None:
        return tuple(t.name for t in family(family_name).types)
    return tuple(_TYPES)


def tabled_types() -> tuple[str, ...]:
    """The registered task types that the per-type tables must have entries for (of families with ``tables``)."""
    return tuple(_TABLED)


def table_entry(what: str, table: Mapping[str, T], name: str) -> T:
    """``table``'s entry (the ``what`` of each task type) for task type ``name``:
    :class:`UnknownNameError` naming the registered types if ``name`` is none of them, and naming
    the table's types if the table has no entry for it."""
    task_type(name)
    if name not in table:
        raise UnknownNameError(f"task type for the {what}", name, table)
    return table[name]


def check_table(what: str, table: Mapping[str, object]) -> None:
    """Raise :class:`InvalidValueError` naming them unless ``table`` (the ``what`` of each task type)
    has an entry for every registered task type of the families that keep tables (:attr:`TaskFamily.tables`)
    and none for another."""
    missing = [n for n in _TABLED if n not in table]
    extra = sorted(n for n in table if n not in _TABLED)
    if missing or extra:
        raise InvalidValueError(f"the {what} table lacks task types [{', '.join(missing)}] "
                                f"and has unregistered ones [{', '.join(extra)}]")
