"""The house's door: a leaf on a hinge at one jamb of a door way, in a frame that closes the gaps around it.

A door's ``size`` is its door way's: the opening's width ``W``, the passage's depth ``D`` through the two
walls between the rooms, and the opening's height ``H``. The door stands at the middle of the passage
(local origin at its floor), its front (+y) facing the room it opens into. The leaf, :data:`LEAF` thick and
:data:`GAP` short of each jamb and of the head, hangs in the middle of the passage; its hinge runs up the
front face at the left or right jamb (drawn from the shape's seed, as a cabinet's is), so that it swings
into the front room through ``(0, OPEN_ANGLE)`` degrees and, open, stands square to the wall along its
jamb, never into a wall. The frame, drawn only (no collisions), is a threshold across the passage and a stop
behind the leaf on both jambs and the head, so that a closed door shuts every line of sight through the
door way (a closed door is a wall to what can be seen: :mod:`moca_sim.scene.portals`). A lever handle on
each face, drawn only, sits near the free edge.
"""

from __future__ import annotations

from moca_sim.catalog.parts import Link, Part, Shape, block, cylinder
from moca_sim.catalog.shapes.kitchenware import pick

#: The leaf's thickness, its gap to each jamb and to the head, and above the floor (m).
LEAF, GAP, FLOOR_GAP = 0.035, 0.008, 0.006
#: How far the leaf opens (degrees): square to the wall, along its jamb.
OPEN_ANGLE = 90.0
#: How high the handles are (m).
HANDLE_HEIGHT = 0.95
_STOP = 0.02  # how far the frame's stops reach into the opening from its jambs and head (m)


def door(size, rng) -> Shape:
    """A door for a door way ``size`` = (opening width, passage depth, opening height)."""
    w_open, depth, h_open = size
    hinge_right = bool(rng.integers(2))
    side = 1.0 if hinge_right else -1.0
    leaf_material = pick(rng, ("wood", "wood", "light", "primary"))
    frame = pick(rng, ("light", "wood"))
    w = w_open - 2 * GAP
    # the leaf in its link's frame: the hinge at the front face's corner, the leaf behind and beside it
    x_lo, x_hi = (-w, 0.0) if hinge_right else (0.0, w)
    leaf = [block((x_lo, -LEAF, FLOOR_GAP), (x_hi, 0.0, h_open - GAP), leaf_material)]
    inset, rise = 0.1, 0.002  # two raised panels on each face
    for z0, z1 in ((0.15, 0.85), (1.05, h_open - 0.2)):
        for y0, y1 in ((0.0, rise), (-LEAF - rise, -LEAF)):
            leaf.append(block((x_lo + inset, y0, z0), (x_hi - inset, y1, z1), leaf_material, collide=False))
    free = -side * (w - 0.07)  # the handles' axis, near the free edge
    for face, out in ((0.0, 1.0), (-LEAF, -1.0)):
        leaf.append(cylinder((free, face + out * 0.005, HANDLE_HEIGHT), 0.025, 0.01, "metal", euler=(90.0, 0.0, 0.0),
                             collide=False))
        leaf.append(cylinder((free, face + out * 0.03, HANDLE_HEIGHT), 0.008, 0.05, "metal", euler=(90.0, 0.0, 0.0),
                             collide=False))
        lever = (free, free + side * 0.12)
        leaf.append(block((min(lever), face + out * 0.05 - 0.009, HANDLE_HEIGHT - 0.009),
                          (max(lever), face + out * 0.05 + 0.009, HANDLE_HEIGHT + 0.009), "metal", collide=False))
    x, back = w_open / 2, -LEAF / 2
    parts: list[Part] = [
        block((-x, -depth / 2, 0.0), (x, depth / 2, 0.008), frame, collide=False),  # the threshold
        block((-x, back - 0.016, 0.0), (-x + _STOP, back - 0.001, h_open), frame, collide=False),
        block((x - _STOP, back - 0.016, 0.0), (x, back - 0.001, h_open), frame, collide=False),
        block((-x, back - 0.016, h_open - _STOP), (x, back - 0.001, h_open), frame, collide=False),
    ]
    anchor = (side * (w_open / 2 - GAP), LEAF / 2, 0.0)
    hinge = Link("leaf", "hinge", anchor, (0.0, 0.0, -side), (0.0, OPEN_ANGLE), tuple(leaf))
    return Shape(tuple(parts), links=(hinge,))


SHAPES = {"Door": door}
