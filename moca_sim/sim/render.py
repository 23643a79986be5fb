"""Offscreen rendering of a built scene: RGB, depth and instance segmentation from any viewpoint.

Each frame type is produced only when asked for. The GL context belongs to the process that
made the renderer (it cannot cross a fork): close it when done, or use it as a context manager.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from moca_sim.scene.builder import GROUP_CEILING, BuiltScene


@dataclass(frozen=True)
class View:
    """A pinhole viewpoint: eye position, yaw (degrees, 0 = +x, counter-clockwise) and pitch
    (degrees, positive looks down, as ALFRED's horizon)."""

    eye: tuple[float, float, float]
    yaw: float
    pitch: float = 30.0


class SceneRenderer:
    """Renders one :class:`BuiltScene` at a fixed frame size."""

    def __init__(self, built: BuiltScene, width: int = 300, height: int = 300, shadows: bool = False):
        self.built = built
        self.renderer = mujoco.Renderer(built.model, height=height, width=width)
        self.shadows = shadows
        self.option = mujoco.MjvOption()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the GL context."""
        self.renderer.close()

    def _look(self, view: View) -> None:
        yaw, pitch = math.radians(view.yaw), math.radians(view.pitch)
        forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
        self.camera.orthographic = 0
        self.camera.distance = 1.0
        self.camera.lookat[:] = np.asarray(view.eye) + forward
        self.camera.azimuth = view.yaw
        self.camera.elevation = -view.pitch

    def _update(self, data: mujoco.MjData) -> None:
        self.renderer.update_scene(data, self.camera, self.option)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows

    def rgb(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W×3 uint8 colour image."""
        self._look(view)
        self._update(data)
        return self.renderer.render()

    def depth(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W float32 depth in metres."""
        self._look(view)
        self.renderer.enable_depth_rendering()
        try:
            self._update(data)
            return self.renderer.render().astype(np.float32)
        finally:
            self.renderer.disable_depth_rendering()

    def instances(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W int32 instance index into ``built.object_ids`` (−1 for walls, floor and nothing)."""
        self._look(view)
        self.renderer.enable_segmentation_rendering()
        try:
            self._update(data)
            seg = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        ids, types = seg[..., 0], seg[..., 1]
        out = np.full(ids.shape, -1, dtype=np.int32)
        is_geom = (types == mujoco.mjtObj.mjOBJ_GEOM) & (ids >= 0)
        out[is_geom] = self.built.geom_instance[ids[is_geom]]
        return out

    def top_down(self, data: mujoco.MjData) -> np.ndarray:
        """An orthographic bird's-eye RGB view of the whole room with the ceiling hidden."""
        xs = [p[0] for p in self.built.spec.footprint]
        ys = [p[1] for p in self.built.spec.footprint]
        self.camera.orthographic = 1
        self.camera.lookat[:] = [(min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, 0.0]
        self.camera.distance = 10.0
        self.camera.azimuth = 90.0
        self.camera.elevation = -90.0
        fovy = self.built.model.vis.global_.fovy
        extent = max(max(xs) - min(xs), max(ys) - min(ys)) + 0.6
        self.built.model.vis.global_.fovy = extent
        self.option.geomgroup[GROUP_CEILING] = 0
        try:
            self._update(data)
            return self.renderer.render().copy()
        finally:
            self.option.geomgroup[GROUP_CEILING] = 1
            self.built.model.vis.global_.fovy = fovy
