"""Kitchen fixtures: counters with their cabinets and drawers, the sink, the stove, the fridge.

A counter, sink or stove is a module of a counter run; it carries its cabinets, drawers, basin,
faucet, burners and knobs as :class:`Mount` s, which the room generator turns into part
instances of their own (each with its own ALFRED objectId).
"""

from __future__ import annotations

import numpy as np

from moca_sim.catalog.parts import Mount, Part, Shape, Surface, block, box, cylinder
from moca_sim.catalog.shapes.cabinetry import PANEL, carcass, drawer_tray, hinged_door, inner_floor, shelf

TOP = 0.04  # counter slab thickness
PLINTH = 0.10  # toe-kick height
DRAWER_H = 0.16


def _base(w: float, d: float, h: float) -> list[Part]:
    """The slab-less base of a counter module: a recessed toe kick and a back panel."""
    x, y = w / 2, d / 2
    return [
        block((-x, -y, 0.0), (x, y - 0.07, PLINTH), "dark"),
        block((-x, -y, PLINTH), (x, -y + PANEL, h - TOP), "wood"),
    ]


def _cells(w: float, rng: np.random.Generator) -> list[tuple[float, float]]:
    """Split a width into cabinet columns of 0.4–0.6 m: (centre x, width) each."""
    n = max(1, int(round(w / rng.uniform(0.45, 0.6))))
    edges = np.linspace(-w / 2, w / 2, n + 1)
    return [((a + b) / 2, b - a) for a, b in zip(edges[:-1], edges[1:])]


def _column_mounts(cx: float, cw: float, d: float, z0: float, z1: float, drawers: int) -> list[Mount]:
    """Mounts for one column under a counter: ``drawers`` drawers on top, a cabinet below."""
    mounts, y, depth, top = [], -0.01, d - 0.06, z1
    for _ in range(drawers):
        mounts.append(Mount("Drawer", (cx, y, top - DRAWER_H), (cw - 0.004, depth, DRAWER_H - 0.004)))
        top -= DRAWER_H
    if top - z0 > 0.3:
        mounts.append(Mount("Cabinet", (cx, y, z0), (cw - 0.004, depth, top - z0 - 0.004)))
    return mounts


def counter_top(size, rng) -> Shape:
    """A counter module: stone slab on a base, with drawers over cabinets in each column."""
    w, d, h = size
    parts = _base(w, d, h) + [block((-w / 2, -d / 2, h - TOP), (w / 2, d / 2, h), "stone")]
    style = rng.integers(3)  # 0: drawer over cabinet, 1: cabinets only, 2: mixed
    mounts: list[Mount] = []
    for i, (cx, cw) in enumerate(_cells(w, rng)):
        drawers = {0: 1, 1: 0, 2: (1 if i % 2 == 0 else 3)}[int(style)]
        mounts += _column_mounts(cx, cw, d, PLINTH, h - TOP - 0.003, drawers)
    top = Surface((0.0, 0.01, h), (w / 2 - 0.04, d / 2 - 0.06), 0.7)
    return Shape(tuple(parts), surfaces=(top,), mounts=tuple(mounts))


def cabinet(size, rng) -> Shape:
    """A cabinet: a carcass with a shelf when tall enough, and a hinged door."""
    w, d, h = size
    parts = carcass(w, d, h)
    floors = [inner_floor(w, d, PANEL, h - 2 * PANEL)]
    if h > 0.5:
        z = round(h * rng.uniform(0.45, 0.55), 3)
        parts.append(shelf(w, d, z))
        floors = [inner_floor(w, d, PANEL, z - 2 * PANEL - 0.005), inner_floor(w, d, z, h - z - PANEL)]
    door = hinged_door("door", w, d, h, 0.0, hinge_right=bool(rng.integers(2)))
    return Shape(tuple(parts), links=(door,), surfaces=tuple(floors))


def drawer(size, rng) -> Shape:
    """A drawer: a thin housing and a tray that slides out along +y, things riding on its floor."""
    w, d, h = size
    housing = carcass(w, d, h, t=PANEL)
    return Shape(tuple(housing), links=(drawer_tray("tray", w, d, h),))


def sink(size, rng) -> Shape:
    """A sink module: a counter slab cut around a basin, a faucet behind it, cabinets below."""
    w, d, h = size
    bw, bd, bh = min(0.6, w - 0.3), 0.40, round(rng.uniform(0.18, 0.22), 3)
    by = 0.03
    x0, x1, y0, y1, z = -bw / 2, bw / 2, by - bd / 2, by + bd / 2, h - TOP
    parts = _base(w, d, h) + [
        block((-w / 2, -d / 2, z), (x0, d / 2, h), "stone"),
        block((x1, -d / 2, z), (w / 2, d / 2, h), "stone"),
        block((x0, -d / 2, z), (x1, y0, h), "stone"),
        block((x0, y1, z), (x1, d / 2, h), "stone"),
    ]
    mounts = [
        Mount("SinkBasin", (0.0, by, h - bh), (bw, bd, bh)),
        Mount("Faucet", (0.0, (y0 - d / 2) / 2, h), (0.07, 0.22, 0.30)),
    ]
    top = h - bh - 0.02
    for cx, cw in ((-w / 4, w / 2), (w / 4, w / 2)):
        mounts += _column_mounts(cx, cw, d, PLINTH, top, 0)
    side = (w - bw) / 2
    surfaces = []
    if side > 0.2:
        for sx in (-1, 1):
            surfaces.append(Surface((sx * (bw / 2 + side / 2), 0.01, h), (side / 2 - 0.04, d / 2 - 0.06), 0.7))
    return Shape(tuple(parts), surfaces=tuple(surfaces), mounts=tuple(mounts))


def sink_basin(size, rng) -> Shape:
    """A sink basin: an open-top steel box hanging in the counter's cut-out."""
    w, d, h = size
    t = 0.012
    x, y = w / 2, d / 2
    parts = (
        block((-x, -y, 0.0), (x, y, t), "metal"),
        block((-x, -y, t), (-x + t, y, h), "metal"),
        block((x - t, -y, t), (x, y, h), "metal"),
        block((-x + t, -y, t), (x - t, -y + t, h), "metal"),
        block((-x + t, y - t, t), (x - t, y, h), "metal"),
        cylinder((0.0, 0.0, t + 0.001), 0.03, 0.002, "dark", collide=False),
    )
    return Shape(parts, surfaces=(Surface((0.0, 0.0, t), (x - t - 0.03, y - t - 0.03), h + 0.3, walled=True),))


def faucet(size, rng) -> Shape:
    """A faucet: a base, a rising pipe that arches forward into a spout, and a lever."""
    w, d, h = size
    r = w / 2 * 0.7
    y0 = -d / 2 + r
    reach = d - 2 * r
    return Shape((
        cylinder((0.0, y0, 0.015), w / 2, 0.03, "metal"),
        cylinder((0.0, y0, h / 2), r, h - 0.04, "metal"),
        box((0.0, y0 + reach / 2, h - r), (2 * r, reach, 2 * r), "metal"),
        cylinder((0.0, y0 + reach, h - r - 0.03), r * 0.9, 0.05, "metal"),
        box((0.0, y0 - 0.01, h - 0.02), (0.015, 0.07, 0.012), "metal", euler=(20.0, 0.0, 0.0), collide=False),
    ))


def stove(size, rng) -> Shape:
    """A stove: an oven body with a glass door, a dark cooktop with four burners and front knobs."""
    w, d, h = size
    x, y = w / 2, d / 2
    parts = [
        block((-x, -y, 0.0), (x, y, h - 0.03), "metal"),
        block((-x, -y, h - 0.03), (x, y, h), "dark"),
        block((-x + 0.05, y, 0.12), (x - 0.05, y + 0.01, h - 0.2), "glass", collide=False),
        cylinder((0.0, y + 0.03, h - 0.17), 0.01, w - 0.16, "metal", euler=(0.0, 90.0, 0.0), collide=False),
        block((-x, -y, h), (x, -y + 0.04, h + 0.12), "metal"),
    ]
    mounts = []
    for bx in (-w / 4, w / 4):
        for byy in (-d / 5, d / 5):
            mounts.append(Mount("StoveBurner", (bx, byy, h), (0.21, 0.21, 0.02)))
    for kx in np.linspace(-w / 2 + 0.1, w / 2 - 0.1, 4):
        mounts.append(Mount("StoveKnob", (float(kx), y + 0.0175, h - 0.075), (0.048, 0.035, 0.048)))
    return Shape(tuple(parts), mounts=tuple(mounts))


def stove_burner(size, rng) -> Shape:
    """A burner: a dark disc with a raised grate that pans and pots stand on."""
    w, d, h = size
    r = min(w, d) / 2
    return Shape(
        (
            cylinder((0.0, 0.0, h / 2), r, h, "dark"),
            cylinder((0.0, 0.0, h + 0.001), r * 0.45, 0.002, "metal", collide=False),
            box((0.0, 0.0, h + 0.002), (2 * r * 0.95, 0.01, 0.004), "dark", collide=False),
            box((0.0, 0.0, h + 0.002), (0.01, 2 * r * 0.95, 0.004), "dark", collide=False),
        ),
        surfaces=(Surface((0.0, 0.0, h), (r * 0.6, r * 0.6), 0.4),),
    )


def stove_knob(size, rng) -> Shape:
    """A knob on the stove's front: a short cylinder along +y with a pointer ridge."""
    w, d, h = size
    return Shape((
        cylinder((0.0, 0.0, h / 2), w / 2, d, "dark", euler=(90.0, 0.0, 0.0)),
        box((0.0, d / 2, h / 2 + w / 4), (0.006, 0.004, w / 2), "light", collide=False),
    ))


def fridge(size, rng) -> Shape:
    """A fridge: an insulated carcass with shelves inside and a tall door hinged on one side."""
    w, d, h = size
    t = 0.05
    parts = carcass(w, d, h, material="light", t=t)
    n = int(rng.integers(2, 4))
    levels = [t] + [round(t + (h - 2 * t) * (i + 1) / (n + 1), 3) for i in range(n)]
    parts += [shelf(w, d, z, "glass", t=t) for z in levels[1:]]
    bounds = levels + [h - t]
    floors = tuple(
        inner_floor(w, d, z, bounds[i + 1] - z - 0.02, t=t) for i, z in enumerate(levels)
    )
    door = hinged_door("door", w, d, h, 0.0, hinge_right=bool(rng.integers(2)), material="light", thickness=0.05)
    return Shape(tuple(parts), links=(door,), surfaces=floors)


SHAPES = {
    "CounterTop": counter_top,
    "Cabinet": cabinet,
    "Drawer": drawer,
    "Sink": sink,
    "SinkBasin": sink_basin,
    "Faucet": faucet,
    "Stove": stove,
    "StoveBurner": stove_burner,
    "StoveKnob": stove_knob,
    "Fridge": fridge,
}
