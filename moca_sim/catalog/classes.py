"""The class registry: one :class:`ObjectClass` record per ALFRED class moca_sim knows.

Affordances and receptacle contents come from ALFRED's tables (``alfred_classes.json``, a copy
of ``shared/reference``); kinds, sizes and rooms from :mod:`moca_sim.catalog.table`, which also keeps
the affordances of the classes ALFRED lacks (the house's door: :data:`~moca_sim.catalog.table.HOUSE_CLASSES`,
openable by :data:`~moca_sim.catalog.table.EXTRA_OPENABLE`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from moca_sim.catalog.table import (
    CLASS_TABLE,
    DIRTYABLE,
    EXTRA_OPENABLE,
    EXTRA_TOGGLEABLE,
    ROOM_CODES,
    SLICED_FORM,
)
from moca_sim.errors import InvalidValueError, UnknownNameError

ROOM_TYPES = ("Kitchen", "LivingRoom", "Bedroom", "Bathroom")
KINDS = ("object", "appliance", "fixture", "part", "wall", "door")


@dataclass(frozen=True)
class ObjectClass:
    """Everything moca_sim knows about one class, independent of any scene."""

    name: str
    kind: str
    size_low: tuple[float, float, float]
    size_high: tuple[float, float, float]
    rooms: tuple[str, ...]
    pickupable: bool
    receptacle: bool
    openable: bool
    toggleable: bool
    sliceable: bool
    heatable: bool
    coolable: bool
    cleanable: bool
    dirtyable: bool
    movable_receptacle: bool
    accepts: tuple[str, ...]
    sliced_form: str | None

    @property
    def interactable(self) -> bool:
        """Whether any interaction action can apply to it (ALFRED's mask-selection filter)."""
        return self.pickupable or self.receptacle or self.openable or self.toggleable or self.sliceable

    def sample_size(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """Draw full extents uniformly within the class's size range."""
        low, high = np.asarray(self.size_low), np.asarray(self.size_high)
        return tuple(float(round(v, 4)) for v in low + (high - low) * rng.random(3))


@cache
def alfred_tables() -> dict:
    """ALFRED's class and affordance tables, as shipped in the package."""
    text = resources.files("moca_sim.catalog").joinpath("alfred_classes.json").read_text()
    return json.loads(text)


def _build() -> dict[str, ObjectClass]:
    tables = alfred_tables()
    accepts = tables["receptacle_accepts"]
    actions = {k: set(v) for k, v in tables["action_objects"].items()}
    registry: dict[str, ObjectClass] = {}
    for name, (kind, low, high, rooms) in CLASS_TABLE.items():
        if kind not in KINDS:
            raise InvalidValueError(f"class {name}: kind {kind!r} not in {KINDS}")
        if any(lo <= 0 or h < lo for lo, h in zip(low, high)):
            raise InvalidValueError(f"class {name}: size range {low}..{high} must be positive and ordered")
        registry[name] = ObjectClass(
            name=name,
            kind=kind,
            size_low=low,
            size_high=high,
            rooms=tuple(ROOM_CODES[c] for c in rooms),
            pickupable=kind == "object",
            receptacle=name in accepts,
            openable=name in tables["openable_classes"] or name in EXTRA_OPENABLE,
            toggleable=name in actions["Toggleable"] or name in EXTRA_TOGGLEABLE,
            sliceable=name in actions["Sliceable"] or name in SLICED_FORM,
            heatable=name in actions["Heatable"],
            coolable=name in actions["Coolable"],
            cleanable=name in actions["Cleanable"],
            dirtyable=name in DIRTYABLE,
            movable_receptacle=name in tables["movable_receptacles"],
            accepts=tuple(accepts.get(name, ())),
            sliced_form=SLICED_FORM.get(name),
        )
    return registry


CLASSES: dict[str, ObjectClass] = _build()


def get_class(name: str) -> ObjectClass:
    """The record of class ``name``; an unknown name raises an error listing the valid ones."""
    try:
        return CLASSES[name]
    except KeyError:
        raise UnknownNameError("object class", name, CLASSES) from None


def check_room_type(room_type: str) -> str:
    """Return ``room_type`` if it is one of ALFRED's four, else raise an error listing them."""
    if room_type not in ROOM_TYPES:
        raise UnknownNameError("room type", room_type, ROOM_TYPES)
    return room_type


def classes_in_room(room_type: str, kind: str | None = None) -> list[ObjectClass]:
    """The classes that appear in ``room_type`` (optionally of one kind), in table order."""
    check_room_type(room_type)
    return [c for c in CLASSES.values() if room_type in c.rooms and (kind is None or c.kind == kind)]
