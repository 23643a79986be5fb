"""Procedural shape generators, one per class: ``SHAPES[class_name](size, rng) -> Shape``.

Each generator receives the instance's full extents (width, depth, height, metres) and a seeded
``numpy.random.Generator`` and returns a :class:`moca_sim.catalog.parts.Shape` that fits inside
``[-w/2, w/2] × [-d/2, d/2] × [0, h]``. Proportions and details vary with the generator while the
thing stays recognisable.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from moca_sim.catalog.parts import Shape

ShapeFn = Callable[[tuple[float, float, float], np.random.Generator], Shape]
