"""The one table from class name to shape generator, and the cached way to call it."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from moca_sim.catalog.classes import CLASSES
from moca_sim.catalog.parts import Shape
from moca_sim.catalog.shapes import (ShapeFn, appliances, doors, food, furniture, household, kitchen, kitchenware,
                                     wall)
from moca_sim.errors import InvalidValueError, UnknownNameError


def _merge(*tables: dict[str, ShapeFn]) -> dict[str, ShapeFn]:
    merged: dict[str, ShapeFn] = {}
    for table in tables:
        for name, fn in table.items():
            if name in merged:
                raise ValueError(f"two shape generators for class {name!r}")
            merged[name] = fn
    return merged


SHAPES: dict[str, ShapeFn] = _merge(
    food.SHAPES, kitchenware.SHAPES, household.SHAPES, appliances.SHAPES, wall.SHAPES, kitchen.SHAPES, furniture.SHAPES,
    doors.SHAPES,
)


@lru_cache(maxsize=4096)
def make_shape(object_type: str, size: tuple[float, float, float], seed: int) -> Shape:
    """The shape of one instance: class ``object_type`` at full extents ``size``, drawn with ``seed``."""
    if object_type not in SHAPES:
        raise UnknownNameError("object class", object_type, CLASSES)
    if len(size) != 3 or any(not np.isfinite(v) or v <= 0 for v in size):
        raise InvalidValueError(f"size of a {object_type} must be three positive lengths in metres, got {size!r}")
    return SHAPES[object_type](tuple(float(v) for v in size), np.random.default_rng(seed))
