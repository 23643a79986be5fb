"""Rebuild the committed assets under ``assets/`` (``make assets``).

Writes, for every unit mesh of :mod:`moca_sim.catalog.meshes`, the visual mesh
``assets/meshes/<name>.obj`` and its convex decomposition ``assets/collision/<name>.npz``
(CoACD, once per mesh; skipped when the stored hash of the visual mesh still matches, unless
``--force``), and every texture of :mod:`moca_sim.catalog.textures` as
``assets/textures/<family>_<i>.png``. Nothing is downloaded.

A decomposition is kept only if it has at most ``MAX_HULLS`` hulls and none of them reaches
into the mesh's open cavity (:func:`moca_sim.catalog.meshes.cavity_points`); CoACD settings are
tried in ``ATTEMPTS`` order until one passes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import coacd
import cv2
import numpy as np
from scipy.spatial import Delaunay

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from moca_sim.catalog import meshes, textures
from moca_sim.paths import ASSETS_DIR

#: Most hulls a decomposition may have.
MAX_HULLS = 16

#: CoACD (concavity threshold, most hulls) settings, tried in order until the cavity stays open.
ATTEMPTS = ((0.05, 12), (0.05, MAX_HULLS), (0.03, MAX_HULLS))


def cavity_hits(hulls: list[np.ndarray], points: np.ndarray) -> int:
    """How many of ``points`` lie inside at least one of the convex ``hulls``."""
    inside = np.zeros(len(points), dtype=bool)
    for hull in hulls:
        inside |= Delaunay(hull).find_simplex(points) >= 0
    return int(inside.sum())


def decompose(name: str, vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Convex hulls (vertex arrays) of mesh ``name`` that leave its cavity open."""
    points = meshes.cavity_points(name)
    for threshold, max_hulls in ATTEMPTS:
        start = time.perf_counter()
        parts = coacd.run_coacd(
            coacd.Mesh(vertices, faces),
            threshold=threshold,
            max_convex_hull=max_hulls,
            seed=0,
        )
        hulls = [np.asarray(v, dtype=np.float32) for v, _ in parts]
        hits = cavity_hits(hulls, points)
        print(
            f"  coacd threshold={threshold} max_convex_hull={max_hulls}: {len(hulls)} hulls, "
            f"{hits}/{len(points)} cavity points covered ({time.perf_counter() - start:.1f} s)",
            flush=True,
        )
        if hits == 0 and len(hulls) <= MAX_HULLS:
            return hulls
    raise SystemExit(f"no CoACD setting keeps the cavity of {name} open; adjust its profile")


def stored_hash(name: str) -> str | None:
    """The visual-mesh hash stored with the committed decomposition of ``name``, if any."""
    path = meshes.collision_path(name)
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return str(data["visual_hash"])


def build_mesh(name: str, force: bool) -> None:
    """Write the visual mesh ``name`` and, unless it is up to date, its convex decomposition."""
    unit = meshes.make_unit_mesh(name)
    vertices, faces = np.asarray(unit.vertices), np.asarray(unit.faces)
    meshes.write_obj(meshes.mesh_path(name), vertices, faces)
    digest = meshes.mesh_hash(vertices, faces)
    print(f"mesh {name}: {len(vertices)} vertices, {len(faces)} faces", flush=True)
    if not force and stored_hash(name) == digest:
        print("  decomposition up to date", flush=True)
        return
    hulls = decompose(name, vertices, faces)
    path = meshes.collision_path(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path,
        hull_vertices=np.concatenate(hulls),
        hull_sizes=np.array([len(h) for h in hulls], dtype=np.int32),
        visual_hash=np.array(digest),
    )


def build_texture(name: str) -> None:
    """Write texture ``name`` as a PNG."""
    path = textures.texture_path(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    image = textures.make_texture(name)
    if not cv2.imwrite(str(path), np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise SystemExit(f"could not write {path}")
    print(f"texture {name}", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and build the requested assets."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", metavar="NAME", help="build only this mesh or texture (e.g. Bowl, wood_3)")
    parser.add_argument("--force", action="store_true", help="rerun CoACD even where the stored hash matches")
    args = parser.parse_args(argv)

    mesh_names, texture_names = list(meshes.MESH_NAMES), textures.texture_names()
    if args.only is not None:
        if args.only not in mesh_names + texture_names:
            parser.error(f"--only {args.only!r}: not one of {', '.join(mesh_names + texture_names)}")
        mesh_names = [n for n in mesh_names if n == args.only]
        texture_names = [n for n in texture_names if n == args.only]

    coacd.set_log_level("error")
    start = time.perf_counter()
    for name in mesh_names:
        build_mesh(name, args.force)
    for name in texture_names:
        build_texture(name)
    total = sum(p.stat().st_size for p in ASSETS_DIR.rglob("*") if p.is_file())
    print(f"done in {time.perf_counter() - start:.1f} s; {ASSETS_DIR} holds {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
