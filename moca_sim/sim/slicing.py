"""Slicing: a sliceable object becomes 3–8 slice instances of its sliced class (an egg: one cracked egg).

The world changes shape, so the SceneSpec is the thing that changes: the sliced object is replaced
by its slices (ALFRED-style ids ``<objectId>|<SlicedClass>_<k>``), laid side by side where the object
lies now, and the simulator rebuilds the model from the new spec, carrying over the physical state
of everything else.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from moca_sim.catalog import get_class
from moca_sim.scene.spec import Instance, SceneSpec

SLICE_GAP = 0.003


def piece_id(object_id: str, sliced_class: str, k: int) -> str:
    """The objectId of piece ``k`` (from 1) cut from ``object_id``: ``<objectId>|<SlicedClass>_<k>``."""
    return f"{object_id}|{sliced_class}_{k}"


def whole_of(object_id: str) -> str | None:
    """The objectId of the whole object a piece was cut from (None if ``object_id`` is no piece)."""
    base, sep, last = object_id.rpartition("|")
    return base if sep and last.rsplit("_", 1)[0].endswith(("Sliced", "Cracked")) else None


def class_of(object_id: str) -> str:
    """The class of any objectId: a piece's sliced class, else the part before the first ``|``."""
    return object_id.rpartition("|")[2].rsplit("_", 1)[0] if whole_of(object_id) else object_id.split("|")[0]


def slice_count(object_type: str, length: float) -> int:
    """How many pieces a sliceable object of ``length`` (its depth, metres) is cut into."""
    sliced = get_class(object_type).sliced_form
    if sliced == "EggCracked":
        return 1
    thickness = get_class(sliced).size_high[1]
    return int(np.clip(round(length / (thickness + SLICE_GAP)), 3, 8))


def sliced_spec(spec: SceneSpec, object_id: str, pos: np.ndarray, yaw_deg: float) -> tuple[SceneSpec, list[str]]:
    """The spec with ``object_id`` (now at bottom-centre ``pos``, turned ``yaw_deg``) replaced by its slices."""
    inst = spec.instance(object_id)
    sliced = get_class(inst.object_type).sliced_form
    w, d, h = inst.size
    n = slice_count(inst.object_type, d)
    pieces = []
    if sliced == "EggCracked":
        lo, hi = get_class("EggCracked").size_low, get_class("EggCracked").size_high
        size = (max(lo[0], min(hi[0], 1.6 * w)), max(lo[1], min(hi[1], 1.6 * w)), lo[2])
        pieces.append((0.0, size))
    else:
        t = max(get_class(sliced).size_low[1], d / n - SLICE_GAP)
        step = t + SLICE_GAP
        for k in range(n):
            pieces.append(((k - (n - 1) / 2) * step, (w, round(t, 4), h)))
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    new = []
    for k, (offset, size) in enumerate(pieces, start=1):
        x, y = pos[0] - s * offset, pos[1] + c * offset
        new.append(Instance(
            object_id=piece_id(object_id, sliced, k),
            object_type=sliced,
            pos=(round(float(x), 4), round(float(y), 4), round(float(pos[2]) + 0.002, 4)),
            yaw=round(yaw_deg % 360, 2),
            size=tuple(round(float(v), 4) for v in size),
            shape_seed=(inst.shape_seed + k) % 2**31,
            style=dict(inst.style),
            parent=inst.parent,
            state={},
        ))
    objects = tuple(o for o in spec.objects if o.object_id != object_id) + tuple(new)
    return dataclasses.replace(spec, objects=objects), [p.object_id for p in new]
