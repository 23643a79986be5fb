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
        self._seg_rgb = np.empty((height, width, 3), dtype=np.uint8)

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
        """H×W int32 instance index into ``built.object_ids`` (−1 for walls, floor and nothing).

        Rendered with MuJoCo's segment-id colours and decoded through one lookup table from
        scene geom to instance (mujoco.Renderer's own decoding is five times slower).
        """
        self._look(view)
        self._update(data)
        scene, rr = self.renderer.scene, self.renderer
        flags = scene.flags.copy()
        scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            if rr._gl_context:
                rr._gl_context.make_current()
            mujoco.mjr_render(rr._rect, scene, rr._mjr_context)
            mujoco.mjr_readPixels(self._seg_rgb, None, rr._rect, rr._mjr_context)
        finally:
            np.copyto(scene.flags, flags)
        rgb = self._seg_rgb.astype(np.int32)
        segid = rgb[..., 0] | (rgb[..., 1] << 8) | (rgb[..., 2] << 16)
        return self._segid_lookup(scene)[np.flipud(segid)]

    def _segid_lookup(self, scene: mujoco.MjvScene) -> np.ndarray:
        """Segment colour (scene geom index + 1, 0 = background) → instance index or −1."""
        table = np.full(scene.ngeom + 1, -1, dtype=np.int32)
        for g in scene.geoms[:scene.ngeom]:
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid >= 0:
                table[g.segid + 1] = self.built.geom_instance[g.objid]
        return table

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
