"""The plain-data vocabulary that procedural shapes are made of.

A :class:`Shape` is what a class's shape generator returns for one instance: primitive or mesh
:class:`Part` s (MuJoCo geoms), articulated :class:`Link` s (doors on hinges, drawers on slides)
and :class:`Surface` s where other things can rest (a shelf, a counter top, a drawer's floor).

Local frame of every shape: the origin is the centre of the footprint at the bottom (z = 0 is
the floor or the surface the thing stands on), x runs across its width, y from its back (−y) to
its front (+y, where doors open and where a person stands), z up. Lengths are metres, angles
degrees. ``size`` arguments are full extents (width, depth, height); MuJoCo half-sizes are
derived where geoms are built.
"""

from __future__ import annotations

from dataclasses import dataclass

Vec3 = tuple[float, float, float]

#: Primitive kinds a part can be; ``mesh`` parts name an asset under ``assets/meshes``.
PART_KINDS = ("box", "cylinder", "sphere", "capsule", "ellipsoid", "mesh")

#: Material roles a part may take; the instance's style maps each to a concrete material.
MATERIAL_ROLES = (
    "primary",  # the instance's main colour or texture (a mug's glaze, a sofa's fabric)
    "secondary",  # a contrasting colour (a knife's grip, a lamp's shade)
    "wood",  # furniture carcasses, table tops
    "metal",  # blades, handles, appliance trim
    "dark",  # rubber, screens, burners
    "light",  # white goods, porcelain
    "glass",  # translucent panes
    "fabric",  # upholstery, towels, pillows
    "stone",  # counter tops
    "food",  # explicitly coloured natural things: uses the part's ``rgb``
)


@dataclass(frozen=True)
class Part:
    """One geom of a shape, in the shape's (or its link's) local frame.

    ``size`` follows MuJoCo's per-type convention (half extents for a box, radius and half
    length for a cylinder or capsule, radius for a sphere, semi-axes for an ellipsoid, the
    scale for a mesh). ``rgb`` (0–1) overrides the role's colour; ``collide=False`` makes a
    visual-only geom.
    """

    kind: str
    size: Vec3
    pos: Vec3 = (0.0, 0.0, 0.0)
    euler: Vec3 = (0.0, 0.0, 0.0)
    material: str = "primary"
    rgb: Vec3 | None = None
    collide: bool = True
    mesh: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in PART_KINDS:
            raise ValueError(f"part kind {self.kind!r} not in {PART_KINDS}")
        if self.material not in MATERIAL_ROLES:
            raise ValueError(f"material role {self.material!r} not in {MATERIAL_ROLES}")
        if (self.kind == "mesh") != (self.mesh is not None):
            raise ValueError("a mesh part names its mesh, and only a mesh part does")


@dataclass(frozen=True)
class Surface:
    """A flat region on which things can be placed, in the local frame of the shape or link.

    ``center`` is the middle of the region at the height of the supporting face; ``half``
    its half extents in x and y; ``clearance`` the free height above it (up to a shelf above,
    a cabinet's top or a drawer's rim). ``enclosed`` surfaces are inside a box that a door or
    drawer closes (the fridge's shelves, a drawer's floor); ``walled`` ones lie within open-top
    walls (a sink's basin): on both, what is put there must fit. A ``bar`` is a rail that things
    with a ``rest_offset`` hang over (a towel holder's bar).
    """

    center: Vec3
    half: tuple[float, float]
    clearance: float
    enclosed: bool = False
    bar: bool = False
    walled: bool = False

    def takes(self, size: Vec3) -> bool:
        """Whether an object of ``size`` (w, d, h) can be put here: it fits under the clearance and, on
        an enclosed or walled surface, within its extent (on an open one it may overhang: a pan on a burner)."""
        w, d, h = size
        inside = self.enclosed or self.walled
        return h <= self.clearance and not (inside and (w / 2 > self.half[0] + 0.01 or d / 2 > self.half[1] + 0.01))


@dataclass(frozen=True)
class Link:
    """An articulated part of a fixture: a door on a hinge or a drawer on a slide.

    ``joint`` is ``hinge`` (``range`` in degrees) or ``slide`` (``range`` in metres);
    ``anchor`` and ``axis`` give the joint in the parent's frame, and the link's own frame
    sits at ``anchor``. ``surfaces`` move with the link (a drawer's floor).
    """

    name: str
    joint: str
    anchor: Vec3
    axis: Vec3
    range: tuple[float, float]
    parts: tuple[Part, ...]
    surfaces: tuple[Surface, ...] = ()

    def __post_init__(self) -> None:
        if self.joint not in ("hinge", "slide"):
            raise ValueError(f"link joint {self.joint!r} must be 'hinge' or 'slide'")


@dataclass(frozen=True)
class Mount:
    """A place where a fixture carries a part instance of another class (a drawer in a dresser).

    ``center`` is the bottom centre of the part's box in the fixture's frame, ``size`` its full
    extents; the part faces the fixture's front.
    """

    object_type: str
    center: Vec3
    size: Vec3


@dataclass(frozen=True)
class Shape:
    """Everything a shape generator makes for one instance.

    ``rest_offset`` is the height, in the local frame, of the point that rests on whatever
    supports the thing: 0 for things that stand on their bottom, the inside of the fold for a
    towel that hangs over a bar.
    """

    parts: tuple[Part, ...]
    links: tuple[Link, ...] = ()
    surfaces: tuple[Surface, ...] = ()
    mounts: tuple[Mount, ...] = ()
    rest_offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.parts:
            raise ValueError("a shape needs at least one part")


def box(center: Vec3, size: Vec3, material: str = "primary", **kw) -> Part:
    """An axis-aligned box part from its centre and full extents."""
    return Part("box", (size[0] / 2, size[1] / 2, size[2] / 2), center, material=material, **kw)


def cylinder(center: Vec3, radius: float, height: float, material: str = "primary", **kw) -> Part:
    """A cylinder part (axis along local z unless ``euler`` turns it) from its centre."""
    return Part("cylinder", (radius, height / 2, 0.0), center, material=material, **kw)


def sphere(center: Vec3, radius: float, material: str = "primary", **kw) -> Part:
    """A sphere part."""
    return Part("sphere", (radius, 0.0, 0.0), center, material=material, **kw)


def capsule(center: Vec3, radius: float, length: float, material: str = "primary", **kw) -> Part:
    """A capsule part whose cylindrical section is ``length`` long (axis along local z)."""
    return Part("capsule", (radius, length / 2, 0.0), center, material=material, **kw)


def ellipsoid(center: Vec3, semi_axes: Vec3, material: str = "primary", **kw) -> Part:
    """An ellipsoid part from its centre and semi-axes."""
    return Part("ellipsoid", tuple(semi_axes), center, material=material, **kw)


def mesh(name: str, scale: Vec3, center: Vec3 = (0.0, 0.0, 0.0), material: str = "primary", **kw) -> Part:
    """A mesh part: the unit mesh ``assets/meshes/<name>.obj`` scaled by ``scale``."""
    return Part("mesh", tuple(scale), center, material=material, mesh=name, **kw)


def block(lo: Vec3, hi: Vec3, material: str = "primary", **kw) -> Part:
    """An axis-aligned box part from its lowest and highest corners."""
    center = tuple((a + b) / 2 for a, b in zip(lo, hi))
    return box(center, tuple(b - a for a, b in zip(lo, hi)), material, **kw)
