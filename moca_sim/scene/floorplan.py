"""The floor plan being furnished: what is taken, what must stay clear, and where things fit.

A :class:`FloorPlan` answers "where can a thing of this size go?" for the room generator: against
a wall with a clear zone in front (for its doors, drawers and for the agent to stand), free in
the room, or on a wall above whatever stands against it. All candidates are enumerated on a
fixed step and one is drawn with the scene's generator, so placement is a pure function of the seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from moca_sim.scene.geometry import Rect, yaw_facing
from moca_sim.scene.layout import DOOR_HEIGHT, DOOR_WIDTH, Shell

STEP = 0.05  # candidate spacing along walls and across the room
WALL_GAP = 0.02  # distance between a wall and what stands against it
MARGIN = 0.02  # minimum gap between two footprints
WALL_ITEM_GAP = 0.1  # minimum gap between two wall items, and between a wall item and a corner


@dataclass(frozen=True)
class Spot:
    """A place found for a thing: bottom-centre position, yaw, and the wall it stands at."""

    pos: tuple[float, float, float]
    yaw: float
    footprint: Rect
    clearance: Rect | None
    side: int | None = None
    span: tuple[float, float] | None = None


@dataclass
class FloorPlan:
    """Footprints taken (with their heights), zones to keep clear, and wall spans used by wall items."""

    shell: Shell
    taken: list[Rect] = field(default_factory=list)
    heights: list[float] = field(default_factory=list)
    clear: list[Rect] = field(default_factory=list)
    clear_heights: list[float] = field(default_factory=list)
    wall_spans: dict[int, list[tuple[float, float, float, float]]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.shell.sides:  # a bare floor (single-instance scenes) has no door way
            return
        for door in self.shell.doors:
            self.clear.append(self.shell.door_clearance(door))
            self.clear_heights.append(DOOR_HEIGHT)
            side, offset = door
            span = (offset - 0.1, offset + DOOR_WIDTH + 0.1, 0.0, DOOR_HEIGHT + 0.1)
            self.wall_spans.setdefault(side, []).append(span)

    def fits(self, fp: Rect, clearance: Rect | None, ignore_clear: tuple[Rect, ...] = ()) -> bool:
        """Whether a footprint (and its clear zone) fits the room without clashing."""
        if not self.shell.inside(fp) or any(fp.overlaps(t, MARGIN) for t in self.taken):
            return False
        if any(fp.overlaps(c) for c in self.clear if c not in ignore_clear):
            return False
        return clearance is None or not (
            not self.shell.inside(clearance) or any(clearance.overlaps(t) for t in self.taken)
        )

    def take(self, spot: Spot, height: float) -> None:
        """Record a placed thing: its footprint, clear zone and the wall span it covers."""
        self.taken.append(spot.footprint)
        self.heights.append(height)
        if spot.clearance is not None:
            self.clear.append(spot.clearance)
            self.clear_heights.append(height)

    def wall_spots(self, width: float, depth: float, clear_depth: float, sides: list[int] | None = None) -> list[Spot]:
        """Every place against a wall where a ``width × depth`` thing fits with its clear zone."""
        spots = []
        for side in self.shell.sides:
            if sides is not None and side.index not in sides:
                continue
            for a in np.arange(WALL_GAP, side.length - width - WALL_GAP + 1e-9, STEP):
                a = round(float(a), 3)
                fp = side.band(a, a + width, depth, WALL_GAP)
                clearance = side.band(a, a + width, clear_depth, WALL_GAP + depth) if clear_depth > 0 else None
                if self.fits(fp, clearance):
                    cx, cy = side.point(a + width / 2, WALL_GAP + depth / 2)
                    spots.append(
                        Spot(
                            (round(cx, 4), round(cy, 4), 0.0),
                            yaw_facing(*side.normal),
                            fp,
                            clearance,
                            side.index,
                            (a, a + width),
                        )
                    )
        return spots

    def free_spots(self, width: float, depth: float, yaw: float, clear_margin: float) -> list[Spot]:
        """Every place in the room for a ``width × depth`` thing with a clear margin all round."""
        spots = []
        w, d = (width, depth) if round(yaw) % 180 == 0 else (depth, width)
        for x in np.arange(w / 2, self.shell.width - w / 2 + 1e-9, 2 * STEP):
            for y in np.arange(d / 2, self.shell.depth - d / 2 + 1e-9, 2 * STEP):
                fp = Rect(x - w / 2, y - d / 2, x + w / 2, y + d / 2)
                clearance = Rect(fp.x0 - clear_margin, fp.y0 - clear_margin, fp.x1 + clear_margin, fp.y1 + clear_margin)
                if self.fits(fp, clearance):
                    spots.append(Spot((round(float(x), 4), round(float(y), 4), 0.0), yaw, fp, clearance))
        return spots

    def wall_item_spots(self, width: float, depth: float, z0: float, z1: float, sides: list[int] | None = None,
                        below: float = 0.0) -> list[Spot]:
        """Every place on a wall for a ``width``-wide item spanning heights ``z0..z1``.

        The item keeps ``WALL_ITEM_GAP`` from other wall items and from the corners, and nothing
        standing on the floor within its depth (plus what hangs from it) may reach up to
        ``z0 - below`` (``below`` is the length of a towel hanging from a holder), nor may a door
        swing through it.
        """
        spots = []
        low = z0 - below
        for side in self.shell.sides:
            if sides is not None and side.index not in sides:
                continue
            used = self.wall_spans.get(side.index, [])
            g = WALL_ITEM_GAP
            for a in np.arange(2 * g, side.length - width - 2 * g + 1e-9, STEP):
                a = round(float(a), 3)
                b = a + width
                if any(a - g < u1 and u0 < b + g and low - g < h1 and h0 < z1 + g for u0, u1, h0, h1 in used):
                    continue
                fp = side.band(a, b, depth + 0.05)
                if any(fp.overlaps(t) and h > low for t, h in zip(self.taken, self.heights)):
                    continue
                if any(fp.overlaps(c) and h > low for c, h in zip(self.clear, self.clear_heights)):
                    continue  # where a door swings, up to the height of the door
                cx, cy = side.point(a + width / 2, depth / 2)
                spots.append(
                    Spot(
                        (round(cx, 4), round(cy, 4), round(z0, 4)),
                        yaw_facing(*side.normal),
                        fp,
                        None,
                        side.index,
                        (a, b),
                    )
                )
        return spots

    def take_wall_item(self, spot: Spot, z0: float, z1: float) -> None:
        """Record a wall item's span (from ``z0``, including anything hanging from it) so that no other item
        overlaps it."""
        self.wall_spans.setdefault(spot.side, []).append((spot.span[0], spot.span[1], z0, z1))
