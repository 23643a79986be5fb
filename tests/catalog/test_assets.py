"""The committed procedural assets: unit meshes, their convex decompositions and the textures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

from moca_sim.catalog import meshes, textures
from moca_sim.errors import MocaSimError, UnknownNameError

TOL = 1e-4


def inside_any(hulls: list[np.ndarray], points: np.ndarray) -> np.ndarray:
    """Which of ``points`` lie inside at least one convex hull."""
    inside = np.zeros(len(points), dtype=bool)
    for hull in hulls:
        inside |= Delaunay(hull).find_simplex(points) >= 0
    return inside


@pytest.mark.parametrize("name", meshes.MESH_NAMES)
def test_visual_mesh_fits_unit_box(name: str) -> None:
    vertices, faces = meshes.visual_mesh(name)
    assert vertices.ndim == 2 and vertices.shape[1] == 3 and faces.shape[1] == 3
    assert faces.min() == 0 and faces.max() == len(vertices) - 1
    np.testing.assert_allclose(vertices.min(axis=0), (-0.5, -0.5, 0.0), atol=TOL)
    np.testing.assert_allclose(vertices.max(axis=0), (0.5, 0.5, 1.0), atol=TOL)


@pytest.mark.parametrize("name", meshes.MESH_NAMES)
def test_committed_mesh_matches_rebuilt_unit_mesh(name: str) -> None:
    unit = meshes.make_unit_mesh(name)
    assert unit.is_watertight and unit.is_winding_consistent and unit.volume > 0
    assert meshes.mesh_hash(*meshes.visual_mesh(name)) == meshes.mesh_hash(unit.vertices, unit.faces)


@pytest.mark.parametrize("name", meshes.MESH_NAMES)
def test_collision_hulls_lie_in_unit_box(name: str) -> None:
    hulls = meshes.collision_hulls(name)
    assert 1 <= len(hulls) <= 16
    for hull in hulls:
        assert hull.ndim == 2 and hull.shape[1] == 3 and len(hull) >= 4
        assert np.all(hull >= np.array([-0.5, -0.5, 0.0]) - TOL)
        assert np.all(hull <= np.array([0.5, 0.5, 1.0]) + TOL)


@pytest.mark.parametrize("name", meshes.MESH_NAMES)
def test_collision_hulls_leave_cavity_open(name: str) -> None:
    hulls = meshes.collision_hulls(name)
    assert not inside_any(hulls, np.array([[0.0, 0.0, 0.7]]))[0]
    assert not inside_any(hulls, meshes.cavity_points(name)).any()


@pytest.mark.parametrize("name", meshes.MESH_NAMES)
def test_collision_hulls_cover_the_walls(name: str) -> None:
    """Points just behind the inner wall face, all round the mesh, are inside some hull."""
    _, inner = meshes.unit_profile(name)
    z = np.linspace(0.3, 0.9, 4)
    r = np.interp(z, inner[-2::-1, 1], inner[-2::-1, 0]) + 0.012  # every wall is thicker than 0.024
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    points = np.array([(ri * np.cos(a), ri * np.sin(a), zi) for ri, zi in zip(r, z) for a in angles])
    assert inside_any(meshes.collision_hulls(name), points).all()


def test_unknown_mesh_name_raises() -> None:
    with pytest.raises(UnknownNameError, match="Teapot"):
        meshes.make_unit_mesh("Teapot")
    with pytest.raises(UnknownNameError):
        meshes.visual_mesh("Teapot")


def test_missing_or_stale_decomposition_asks_for_make_assets(tmp_path, monkeypatch) -> None:
    vertices, faces = meshes.visual_mesh("Cup")
    monkeypatch.setattr(meshes, "ASSETS_DIR", tmp_path)
    meshes.visual_mesh.cache_clear()
    meshes.collision_hulls.cache_clear()
    try:
        with pytest.raises(MocaSimError, match="make assets"):
            meshes.visual_mesh("Cup")
        meshes.write_obj(meshes.mesh_path("Cup"), vertices, faces)
        with pytest.raises(MocaSimError, match="make assets"):
            meshes.collision_hulls("Cup")
        meshes.collision_path("Cup").parent.mkdir()
        np.savez(
            meshes.collision_path("Cup"),
            hull_vertices=vertices.astype(np.float32),
            hull_sizes=np.array([len(vertices)], dtype=np.int32),
            visual_hash=np.array("0" * 64),
        )
        with pytest.raises(MocaSimError, match="stale.*make assets"):
            meshes.collision_hulls("Cup")
    finally:
        meshes.visual_mesh.cache_clear()
        meshes.collision_hulls.cache_clear()


def test_texture_names() -> None:
    names = textures.texture_names()
    assert len(names) == len(textures.TEXTURE_FAMILIES) * textures.TEXTURES_PER_FAMILY == 30
    assert names[0] == "wood_0" and names[-1] == "painted_5"


@pytest.mark.parametrize("family", textures.TEXTURE_FAMILIES)
def test_textures_load_and_differ(family: str) -> None:
    images = [textures.load_texture(f"{family}_{i}") for i in range(textures.TEXTURES_PER_FAMILY)]
    for image in images:
        assert image.shape == (128, 128, 3) and image.dtype == np.uint8
        assert image.std() > 0  # not a flat fill
    means = np.array([image.reshape(-1, 3).mean(axis=0) for image in images])
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            assert np.abs(means[i] - means[j]).max() > 3, f"{family}_{i} and {family}_{j} look alike"


@pytest.mark.parametrize("family", textures.TEXTURE_FAMILIES)
def test_committed_texture_matches_generator(family: str) -> None:
    name = f"{family}_0"
    np.testing.assert_array_equal(textures.load_texture(name), textures.make_texture(name))


@pytest.mark.parametrize("family", textures.TEXTURE_FAMILIES)
def test_textures_tile(family: str) -> None:
    """Opposite edges differ no more than neighbouring rows or columns do."""
    image = textures.make_texture(f"{family}_1").astype(float)
    inner = max(np.abs(np.diff(image, axis=0)).mean(), np.abs(np.diff(image, axis=1)).mean())
    seam = max(np.abs(image[0] - image[-1]).mean(), np.abs(image[:, 0] - image[:, -1]).mean())
    assert seam <= 1.5 * inner + 1.0


def test_generators_are_seeded_by_rng() -> None:
    a = textures.wood(np.random.default_rng(1), 32)
    assert a.shape == (32, 32, 3)
    np.testing.assert_array_equal(a, textures.wood(np.random.default_rng(1), 32))
    assert not np.array_equal(a, textures.wood(np.random.default_rng(2), 32))


def test_unknown_texture_raises() -> None:
    with pytest.raises(UnknownNameError):
        textures.load_texture("wood_6")
