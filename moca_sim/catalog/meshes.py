"""Procedural unit meshes for the concave classes, and the loaders for their committed assets.

Each unit mesh is a surface of revolution of a closed 2D wall profile in (r, z): the outer
profile goes up from the axis at the bottom to the rim, the inner profile comes back down to
the axis at the top of the floor, so the solid is watertight with real wall thickness. Unit
frame: x, y in [-0.5, 0.5], z in [0, 1], origin at the centre of the footprint at the bottom;
a ``mesh`` part scales it to the instance's full extents.

``tools/build_assets.py`` (``make assets``) writes the visual meshes to
``assets/meshes/<name>.obj`` and their convex decompositions (CoACD) to
``assets/collision/<name>.npz``. Scene building only reads those files (:func:`visual_mesh`,
:func:`collision_hulls`); it never runs CoACD.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from moca_sim.errors import MocaSimError, UnknownNameError
from moca_sim.paths import ASSETS_DIR

if TYPE_CHECKING:
    import trimesh

#: Angular segments of every surface of revolution.
SECTIONS = 32

#: Rounding of unit-mesh vertex coordinates, so that the OBJ text round-trips exactly.
DECIMALS = 6

Profile = np.ndarray  # (n, 2) float: (r, z) points
WallProfile = tuple[ArrayLike, ArrayLike]  # outer (axis at the bottom → rim), inner (rim → axis)


def _arc(r0: float, z0: float, ar: float, az: float, t0: float, t1: float, n: int) -> Profile:
    """Points on the ellipse quadrant r = r0 + ar sin t, z = z0 − az cos t for t in [t0, t1]."""
    t = np.linspace(t0, t1, n)
    return np.column_stack((r0 + ar * np.sin(t), z0 - az * np.cos(t)))


def _bowl() -> WallProfile:
    """A near-hemispherical bowl on a foot ring."""
    rim, depth, wall, floor = 0.5, 0.97, 0.045, 0.07
    under = _arc(0.0, 1.0, rim, depth, 0.0, np.arcsin(0.16 / rim), 5)
    foot = [(0.17, 0.0), (0.2, 0.0)]
    body = _arc(0.0, 1.0, rim, depth, np.arcsin(0.21 / rim), np.pi / 2, 12)
    inner = _arc(0.0, 1.0, rim - wall, depth - floor, np.pi / 2, 0.0, 14)
    return np.vstack((under, foot, body)), inner


def _cup() -> WallProfile:
    """A tapered tumbler with a thick base."""
    outer = [(0.0, 0.0), (0.36, 0.0), (0.38, 0.02), (0.5, 1.0)]
    inner = [(0.455, 1.0), (0.34, 0.12), (0.0, 0.12)]
    return outer, inner


def _mug() -> WallProfile:
    """A straight cylindrical mug body with a thick bottom (the handle is separate)."""
    outer = [(0.0, 0.0), (0.47, 0.0), (0.5, 0.03), (0.5, 1.0)]
    inner = [(0.43, 1.0), (0.43, 0.14), (0.0, 0.14)]
    return outer, inner


def _pot() -> WallProfile:
    """A cylindrical cooking pot with a rolled rim."""
    outer = [(0.0, 0.0), (0.46, 0.0), (0.48, 0.03), (0.48, 0.93), (0.5, 0.96), (0.5, 1.0)]
    inner = [(0.455, 1.0), (0.455, 0.08), (0.0, 0.08)]
    return outer, inner


def _pan() -> WallProfile:
    """A shallow frying-pan body with a rounded base and flared sides (the handle is separate)."""
    outer = np.vstack(([(0.0, 0.0)], _arc(0.36, 0.3, 0.06, 0.3, 0.0, np.pi / 2 - 0.35, 6), [(0.5, 1.0)]))
    inner = np.vstack(([(0.465, 1.0)], _arc(0.33, 0.42, 0.06, 0.3, np.pi / 2 - 0.35, 0.0, 6), [(0.0, 0.12)]))
    return outer, inner


def _vase() -> WallProfile:
    """A vase: a cylindrical body on a chamfered base, a conical shoulder, a narrow neck, a flared lip."""
    outer = [(0.0, 0.0), (0.36, 0.0), (0.5, 0.1), (0.5, 0.6), (0.22, 0.8), (0.22, 0.92), (0.27, 1.0)]
    inner = [(0.22, 1.0), (0.17, 0.92), (0.17, 0.8), (0.45, 0.6), (0.45, 0.1), (0.0, 0.1)]
    return outer, inner


def _garbage_can() -> WallProfile:
    """An open-top bin, slightly tapered towards the base, with a rim band."""
    outer = [(0.0, 0.0), (0.41, 0.0), (0.43, 0.02), (0.48, 0.94), (0.5, 0.95), (0.5, 1.0)]
    inner = [(0.465, 1.0), (0.455, 0.94), (0.405, 0.04), (0.0, 0.04)]
    return outer, inner


def _laundry_hamper() -> WallProfile:
    """A tall open-top basket with a slight taper, a base band and a rim band."""
    outer = [(0.0, 0.0), (0.44, 0.0), (0.46, 0.06), (0.455, 0.1), (0.485, 0.95), (0.5, 0.96), (0.5, 1.0)]
    inner = [(0.46, 1.0), (0.455, 0.95), (0.42, 0.05), (0.0, 0.05)]
    return outer, inner


_PROFILES: dict[str, Callable[[], WallProfile]] = {
    "Bowl": _bowl,
    "Cup": _cup,
    "Mug": _mug,
    "Pot": _pot,
    "Pan": _pan,
    "Vase": _vase,
    "GarbageCan": _garbage_can,
    "LaundryHamper": _laundry_hamper,
}

#: Names of the unit meshes under ``assets/meshes`` (each a class name).
MESH_NAMES: tuple[str, ...] = tuple(_PROFILES)


def _check_name(name: str) -> None:
    """Raise :class:`UnknownNameError` unless ``name`` is one of :data:`MESH_NAMES`."""
    if name not in _PROFILES:
        raise UnknownNameError("mesh", name, MESH_NAMES)


def unit_profile(name: str) -> tuple[Profile, Profile]:
    """The (outer, inner) wall profile of mesh ``name``, normalised so r ≤ 0.5 and z in [0, 1]."""
    _check_name(name)
    outer, inner = (np.asarray(p, dtype=float) for p in _PROFILES[name]())
    both = np.vstack((outer, inner))
    z0, scale_z, scale_r = both[:, 1].min(), np.ptp(both[:, 1]), 0.5 / both[:, 0].max()
    return tuple((p - (0.0, z0)) * (scale_r, 1.0 / scale_z) for p in (outer, inner))


def inner_floor_height(name: str) -> float:
    """Height of the inside floor of unit mesh ``name`` (fraction of its height)."""
    return float(unit_profile(name)[1][-1][1])


def _revolve(profile: Profile, sections: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward-wound faces of a counter-clockwise (r, z) profile revolved about z.

    The profile's first and last points lie on the axis; each becomes one vertex with a fan of
    triangles, every other point a ring of ``sections`` vertices.
    """
    n = len(profile)
    angles = 2 * np.pi * np.arange(sections) / sections
    cos, sin = np.cos(angles), np.sin(angles)
    rings = [np.column_stack((r * cos, r * sin, np.full(sections, z))) for r, z in profile[1:-1]]
    vertices = np.vstack(([(0.0, 0.0, profile[0, 1])], *rings, [(0.0, 0.0, profile[-1, 1])]))

    def index(i: int, j: np.ndarray) -> np.ndarray:  # vertex of profile point i at angle j
        if i == 0:
            return np.zeros_like(j)
        if i == n - 1:
            return np.full_like(j, len(vertices) - 1)
        return 1 + (i - 1) * sections + j % sections

    j = np.arange(sections)
    faces = [np.column_stack((index(0, j), index(1, j + 1), index(1, j)))]
    for i in range(1, n - 2):
        a, b, c, d = index(i, j), index(i, j + 1), index(i + 1, j + 1), index(i + 1, j)
        faces += [np.column_stack((a, b, c)), np.column_stack((a, c, d))]
    faces.append(np.column_stack((index(n - 2, j), index(n - 2, j + 1), index(n - 1, j))))
    return vertices, np.vstack(faces)


def make_unit_mesh(name: str) -> trimesh.Trimesh:
    """Build the watertight unit mesh ``name`` (deterministic: the same vertices every time)."""
    outer, inner = unit_profile(name)
    vertices, faces = _revolve(np.vstack((outer, inner)), SECTIONS)
    vertices = np.round(vertices, DECIMALS) + 0.0  # + 0.0 turns −0.0 into 0.0
    import trimesh  # only the asset tools need trimesh; scene building stays light

    return trimesh.Trimesh(vertices, faces, process=False)


def cavity_points(name: str, n_levels: int = 6, n_rings: int = 3) -> np.ndarray:
    """Points well inside the open cavity of mesh ``name`` (which collision hulls must not fill).

    They lie on ``n_levels`` heights from just above the floor to the rim, on the axis and on
    ``n_rings`` rings out to 60 % of the inner radius at that height.
    """
    _, inner = unit_profile(name)
    wall = inner[:-1]  # rim → floor edge, z decreasing
    floor = inner[-1, 1]
    z = np.linspace(floor + 0.12 * (1.0 - floor), 0.97, n_levels)
    r_in = np.interp(z, wall[::-1, 1], wall[::-1, 0])
    points = [np.column_stack((np.zeros_like(z), np.zeros_like(z), z))]
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False) + np.pi / 8
    for frac in np.linspace(0.6, 0.0, n_rings, endpoint=False)[::-1]:
        for a in angles:
            points.append(np.column_stack((frac * r_in * np.cos(a), frac * r_in * np.sin(a), z)))
    return np.vstack(points)


def mesh_hash(vertices: np.ndarray, faces: np.ndarray) -> str:
    """The sha256 hex digest of a mesh's float32 vertex bytes followed by its int32 face bytes."""
    digest = hashlib.sha256(np.ascontiguousarray(vertices, dtype=np.float32).tobytes())
    digest.update(np.ascontiguousarray(faces, dtype=np.int32).tobytes())
    return digest.hexdigest()


def mesh_path(name: str) -> Path:
    """Where the visual mesh ``name`` is committed."""
    return ASSETS_DIR / "meshes" / f"{name}.obj"


def collision_path(name: str) -> Path:
    """Where the convex decomposition of mesh ``name`` is committed."""
    return ASSETS_DIR / "collision" / f"{name}.npz"


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a triangle mesh as a minimal OBJ file (``v`` and 1-based ``f`` lines only)."""
    lines = [f"v {x:.{DECIMALS}f} {y:.{DECIMALS}f} {z:.{DECIMALS}f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read the ``v`` and triangle ``f`` lines of an OBJ file written by :func:`write_obj`."""
    vertex_rows, face_rows = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            vertex_rows.append(line[2:])
        elif line.startswith("f "):
            face_rows.append(line[2:])
    vertices = np.array(" ".join(vertex_rows).split(), dtype=float).reshape(-1, 3)
    faces = np.array(" ".join(face_rows).split(), dtype=np.int64).reshape(-1, 3) - 1
    return vertices, faces


def _missing(what: str, path: Path) -> MocaSimError:
    """The error for a committed asset file that is not there."""
    return MocaSimError(f"{what} {path} is missing; run `make assets` to build it")


@cache
def visual_mesh(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The committed unit visual mesh ``name``: (V, 3) float vertices and (F, 3) int faces (read-only)."""
    _check_name(name)
    path = mesh_path(name)
    if not path.is_file():
        raise _missing("visual mesh", path)
    vertices, faces = read_obj(path)
    vertices.flags.writeable = faces.flags.writeable = False
    return vertices, faces


@cache
def collision_hulls(name: str) -> list[np.ndarray]:
    """The committed convex decomposition of mesh ``name``: one read-only (N, 3) vertex array per hull.

    Raises :class:`MocaSimError` if the file is missing or was computed from a different
    visual mesh than the committed one (a stale decomposition).
    """
    vertices, faces = visual_mesh(name)
    path = collision_path(name)
    if not path.is_file():
        raise _missing("collision decomposition", path)
    with np.load(path, allow_pickle=False) as data:
        stored_hash = str(data["visual_hash"])
        points = data["hull_vertices"].astype(float)
        sizes = data["hull_sizes"]
    if stored_hash != mesh_hash(vertices, faces):
        raise MocaSimError(
            f"collision decomposition {path} is stale (computed from another version of "
            f"{mesh_path(name)}); run `make assets` to rebuild it"
        )
    hulls = np.split(points, np.cumsum(sizes)[:-1])
    for hull in hulls:
        hull.flags.writeable = False
    return hulls
