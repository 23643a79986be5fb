"""Pictures of a generated scene: a labelled top-down map and a few egocentric views.

A house's map (:func:`house_map`) names each room at its centre and draws each door's leaf where it stands,
red while shut, green while open (:data:`DOOR_COLOURS`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import mujoco
import numpy as np

from moca_sim.scene.builder import BuiltScene
from moca_sim.scene.doors import doors, leaf_corners, shut_doors
from moca_sim.scene.navgrid import NavGrid
from moca_sim.sim.render import SceneRenderer, View, top_down_frame

EYE_HEIGHT = 1.5
#: How the house map draws a door's leaf: shut, open (RGB).
DOOR_COLOURS = {"shut": (215, 40, 40), "open": (40, 185, 70)}


def world_to_topdown(built: BuiltScene, size: int, x: float, y: float) -> tuple[int, int]:
    """Pixel (column, row) of a floor point in :meth:`SceneRenderer.top_down`'s image."""
    cx, cy, extent = top_down_frame(built.spec)
    scale = size / extent
    return int(round(size / 2 + (x - cx) * scale)), int(round(size / 2 - (y - cy) * scale))


def top_down_map(renderer: SceneRenderer, data: mujoco.MjData, grid: NavGrid | None = None) -> np.ndarray:
    """The top-down view with the navigation grid drawn as dots."""
    img = renderer.top_down(data)
    if grid is not None:
        img = np.ascontiguousarray(img)
        for x, y in grid.points:
            cv2.circle(img, world_to_topdown(renderer.built, img.shape[0], x, y), 2, (40, 200, 255), -1)
    return img


def room_label(name: str) -> str:
    """A room's name as the map writes it: ``LivingRoom 2`` -> ``Living room 2``."""
    words = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", name).split(" ")
    return " ".join([words[0], *(w.lower() if w.isalpha() else w for w in words[1:])])


def house_map(renderer: SceneRenderer, data: mujoco.MjData, grid: NavGrid | None = None,
              labels: bool = True) -> np.ndarray:
    """The top-down view of a house (every room drawn) with the navigation grid, each door's leaf where it
    stands in ``data`` (:func:`draw_doors`) and each room's name at its centre, white on a dark outline so
    that it reads over any floor."""
    img = np.ascontiguousarray(top_down_map(renderer, data, grid))
    draw_doors(img, renderer.built, data)
    if not labels:
        return img
    size = img.shape[0]
    scale = max(0.35, size / 1400)
    thick = max(1, round(size / 600))
    for room in renderer.built.spec.rooms:
        xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
        col, row = world_to_topdown(renderer.built, size, (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)
        text = room_label(room.name)
        (w, h), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
        origin = (col - w // 2, row + h // 2)
        cv2.putText(img, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (20, 20, 20), thick + 2, cv2.LINE_AA)
        cv2.putText(img, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), thick, cv2.LINE_AA)
    return img


def draw_doors(img: np.ndarray, built: BuiltScene, data: mujoco.MjData) -> np.ndarray:
    """Draw on a top-down image (:func:`world_to_topdown`'s) each door's leaf at its hinge's angle in ``data``,
    in :data:`DOOR_COLOURS` (shut: within :data:`~moca_sim.scene.doors.SHUT_TOLERANCE` of closed) and at least
    3 pixels wide; returns ``img``."""
    size = img.shape[0]
    shut = shut_doors(built, data)
    angle = {j.object_id: float(data.qpos[j.qpos_adr]) for j in built.joints}
    thick = max(3, round(size / 200))
    for door in doors(built.spec):
        corners = leaf_corners(door, False, angle.get(door.object_id, 0.0))
        pixels = np.array([world_to_topdown(built, size, x, y) for x, y in corners], dtype=np.int32)
        colour = DOOR_COLOURS["shut" if door.object_id in shut else "open"]
        cv2.fillPoly(img, [pixels], colour)
        cv2.polylines(img, [pixels], True, colour, thick, cv2.LINE_AA)
    return img


def ego_views(built: BuiltScene, grid: NavGrid, count: int, rng: np.random.Generator) -> list[View]:
    """Egocentric viewpoints on the grid, each looking at a fixture from where it can be seen."""
    fixtures = [i for i in built.spec.fixtures if i.parent is None and i.pos[2] < 0.3]
    pts = grid.points
    views = []
    for k in rng.permutation(len(fixtures))[:count]:
        target = fixtures[int(k)]
        d = np.linalg.norm(pts - np.asarray(target.pos[:2]), axis=1)
        ok = np.flatnonzero((d > 1.2) & (d < 2.5))
        p = pts[ok[int(rng.integers(len(ok)))]] if ok.size else pts[int(np.argmin(np.abs(d - 1.5)))]
        yaw = math.degrees(math.atan2(target.pos[1] - p[1], target.pos[0] - p[0]))
        views.append(View((float(p[0]), float(p[1]), EYE_HEIGHT), yaw, 30.0))
    return views


def write_scene_pictures(built: BuiltScene, data: mujoco.MjData, grid: NavGrid, out: Path, views: int = 3,
                         size: int = 300, shadows: bool = False, seed: int = 0) -> list[Path]:
    """Write ``topdown.png`` (a house's with its rooms' names) and ``ego_<k>.png`` for a settled scene; return
    the paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    with SceneRenderer(built, 2 * size, 2 * size, shadows=shadows) as big:
        top = house_map(big, data, grid) if built.spec.rooms else top_down_map(big, data, grid)
        paths.append(_save(out / "topdown.png", top))
    with SceneRenderer(built, size, size, shadows=shadows) as renderer:
        for k, view in enumerate(ego_views(built, grid, views, np.random.default_rng(seed))):
            paths.append(_save(out / f"ego_{k}.png", renderer.rgb(data, view)))
    return paths


def _save(path: Path, rgb: np.ndarray) -> Path:
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return path
