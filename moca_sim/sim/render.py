"""Offscreen rendering of a built scene: RGB, depth and instance segmentation from any viewpoint.

Each frame type is produced only when asked for. The GL context belongs to the process that
made the renderer (it cannot cross a fork): close it when done, or use it as a context manager.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np

from moca_sim.errors import InvalidValueError, RenderingError
from moca_sim.gl import offscreen_failure_hint
from moca_sim.scene.builder import GROUP_CEILING, BuiltScene
from moca_sim.scene.doors import SHUT_TOLERANCE, doors
from moca_sim.scene.geometry import footprint
from moca_sim.scene.portals import FULL, boxes_in_sight, portals, rooms_at, sight
from moca_sim.scene.spec import SceneSpec, room_at


@dataclass(frozen=True)
class View:
    """A pinhole viewpoint: eye position, yaw (degrees, 0 = +x, counter-clockwise) and pitch
    (degrees, positive looks down, as ALFRED's horizon)."""

    eye: tuple[float, float, float]
    yaw: float
    pitch: float = 30.0


#: Multisampling and curved-primitive detail (slices, stacks) of the default look, chosen by measurement
#: (``tools/bench_sim.py``): a frame costs about a third of MuJoCo's defaults on a software
#: rasteriser, and 0.01 % of instance-segmentation pixels change; look-alike static boxes are drawn
#: merged (``build_scene(merge_static=True)``), a further 0.64–0.86× (0.02 % of pixels).
FAST_LOOK = {"multisamples": 0, "curve_slices": 12, "curve_stacks": 6, "merge_static": True}
#: MuJoCo's defaults, every part its own geom: 4× multisampling, 28 slices and 16 stacks (moca_sim's look before 0.2).
CLASSIC_LOOK = {"multisamples": 4, "curve_slices": 28, "curve_stacks": 16, "merge_static": False}


def set_look(model: mujoco.MjModel, multisamples: int, curve_slices: int, curve_stacks: int) -> None:
    """Give ``model`` the drawing settings that the next render context made for it will use."""
    quality = model.vis.quality
    quality.offsamples, quality.numslices, quality.numstacks = multisamples, curve_slices, curve_stacks


#: The geom group culled geoms are moved to while a frame is drawn (:class:`RoomCulling`): never drawn.
GROUP_CULLED = 5
#: How many lights MuJoCo's renderer lights a frame with (OpenGL's fixed pipeline), its headlight included:
#: lights after these in the scene are silently left out.
MAX_GL_LIGHTS = 8
#: Directions (radians) added either side of a frame's horizontal field of view before rooms are culled by it.
CULL_MARGIN = 0.05


class RoomCulling:
    """What a frame of a house need not draw: what the camera cannot see through walls and door ways.

    :func:`moca_sim.scene.portals.sight` says, from the camera's position and the directions its
    frustum spans on the floor plan, which rooms' walls, floors and ceilings may be seen and along
    which directions into each room; an instance is drawn when its floor-plan box (grown by the
    reach of its doors and drawers) lies along one of them, a free object where it is now (an apple
    carried into the hallway is drawn there). The lights of rooms it does not see into are left out
    (walls would stop their light; MuJoCo's passes through walls), and if more lights remain than
    MuJoCo draws (:data:`MAX_GL_LIGHTS`), the directional ones, then those of the camera's room,
    then the nearest are kept, so that the room the camera is in is always lit. A door way whose door
    stands shut in the frame's ``MjData`` (within :data:`~moca_sim.scene.doors.SHUT_TOLERANCE` of closed)
    hides what lies behind it, as a wall does; the doors themselves are always drawn.
    While a frame's scene is made, culled geoms are moved to :data:`GROUP_CULLED` and culled lights
    switched off; afterwards the model is as it was.
    """

    def __init__(self, built: BuiltScene):
        model, spec = built.model, built.spec
        self.spec = spec
        self.ways = portals(spec)
        self.geom_room = built.geom_room
        self.geom_instance = built.geom_instance
        self.light_room = built.light_room
        self.directional = model.light_type == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        door_ids = {d.object_id for d in doors(spec)}
        # a door stands between two rooms: drawn whichever of them is in sight (room −1: always)
        self.inst_room = np.array([-1 if inst.object_id in door_ids else room_at(spec, *inst.pos[:2])
                                   for inst in spec.instances], dtype=np.int64)
        door_joints = [j for j in built.joints if j.object_id in door_ids]
        self.door_ids = [j.object_id for j in door_joints]
        self.door_qpos = np.array([j.qpos_adr for j in door_joints], dtype=np.int64)
        self.door_shut_at = np.array([j.range[0] for j in door_joints], dtype=float)
        moving = {j.object_id for j in built.joints}
        boxes = []
        for inst in spec.instances:
            r = footprint(inst.pos, inst.yaw, inst.size)
            reach = max(inst.size[:2]) if inst.object_id in moving else 0.05  # a door swings out by its width
            boxes.append((r.x0 - reach, r.y0 - reach, r.x1 + reach, r.y1 + reach))
        self.boxes = np.array(boxes, dtype=float).reshape(-1, 4)
        free = [built.instance_index(oid) for oid in built.free_qpos]
        self.free = np.array(free, dtype=np.int64)
        self.free_roots = np.array([built.root_body[oid] for oid in built.free_qpos], dtype=np.int64)
        self.free_reach = np.array([math.hypot(*spec.instances[k].size[:2]) / 2 + 0.05 for k in free])
        self.rects = np.array([(min(p[0] for p in r.footprint), min(p[1] for p in r.footprint),
                                max(p[0] for p in r.footprint), max(p[1] for p in r.footprint)) for r in spec.rooms])
        self.fixed = np.setdiff1d(np.arange(len(spec.instances)), self.free)
        self.shell = self.geom_instance < 0
        self._sight: dict[tuple, tuple] = {}
        self._static: dict[tuple, tuple] = {}

    @staticmethod
    def _key(view: View, fovy: float, aspect: float, shut: frozenset[str]) -> tuple:
        return (round(view.eye[0], 4), round(view.eye[1], 4), round(view.yaw, 3), round(view.pitch, 3), fovy, aspect,
                shut)

    def shut(self, data: mujoco.MjData) -> frozenset[str]:
        """The doors whose leaves stand shut in ``data``."""
        if not len(self.door_qpos):
            return frozenset()
        closed = np.abs(data.qpos[self.door_qpos] - self.door_shut_at) < SHUT_TOLERANCE
        return frozenset(d for d, c in zip(self.door_ids, closed, strict=True) if c)

    def sight(self, view: View, fovy: float, aspect: float, shut: frozenset[str] = frozenset()):
        """(rooms the camera is in, rooms whose walls it may see, arcs along which it sees into each room), the
        doors in ``shut`` closed."""
        key = self._key(view, fovy, aspect, shut)
        if key not in self._sight:
            if len(self._sight) > 4096:
                self._sight.clear()
            x, y = view.eye[:2]
            walls, arcs = sight(self.spec, x, y, frustum_arc(view, fovy, aspect), self.ways, shut)
            self._sight[key] = (frozenset(rooms_at(self.spec, x, y)), walls, arcs)
        return self._sight[key]

    def room_of_points(self, xy: np.ndarray) -> np.ndarray:
        """The room each floor point (N, 2) is in (−1 between rooms)."""
        r = self.rects
        inside = ((xy[:, None, 0] >= r[None, :, 0]) & (xy[:, None, 0] <= r[None, :, 2])
                  & (xy[:, None, 1] >= r[None, :, 1]) & (xy[:, None, 1] <= r[None, :, 3]))
        return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)

    def hidden(self, data: mujoco.MjData, view: View, fovy: float, aspect: float) -> tuple[np.ndarray, np.ndarray]:
        """The geoms a frame from ``view`` need not draw (a boolean per geom) and the rooms whose lights light it
        (a boolean per room, then True for the house's own, room −1): those it sees into."""
        shut = self.shut(data)
        key = self._key(view, fovy, aspect, shut)
        if key not in self._static:
            if len(self._static) > 256:
                self._static.clear()
            _, walls, arcs = self.sight(view, fovy, aspect, shut)
            rooms = np.zeros(len(self.rects) + 1, dtype=bool)  # the last entry: room −1, the house's own
            rooms[list(walls)] = True
            rooms[-1] = True
            lit = np.zeros_like(rooms)  # the rooms it sees into, whose lights light what it sees
            lit[list(arcs)] = True
            lit[-1] = True
            seen = np.ones(len(self.inst_room) + 1, dtype=bool)  # the last entry: geoms of no instance
            seen[self.fixed] = boxes_in_sight(view.eye[0], view.eye[1], self.boxes[self.fixed],
                                              self.inst_room[self.fixed], arcs)
            self._static[key] = (lit, seen, np.where(self.shell, rooms[self.geom_room], True))
        lit, seen, shell_visible = self._static[key]
        if len(self.free):
            _, _, arcs = self.sight(view, fovy, aspect, shut)
            seen = seen.copy()
            xy = data.xpos[self.free_roots, :2]
            boxes = np.c_[xy - self.free_reach[:, None], xy + self.free_reach[:, None]]
            seen[self.free] = boxes_in_sight(view.eye[0], view.eye[1], boxes, self.room_of_points(xy), arcs)
        visible = shell_visible & seen[self.geom_instance]
        return ~visible, lit

    @contextmanager
    def applied(self, model: mujoco.MjModel, data: mujoco.MjData, view: View, fovy: float, aspect: float):
        """Within the block, what the camera cannot see is hidden and the lights of rooms it does not see into
        are off."""
        hide, rooms = self.hidden(data, view, fovy, aspect)
        here = self.sight(view, fovy, aspect, self.shut(data))[0]
        groups, active = model.geom_group.copy(), model.light_active.copy()
        model.geom_group[hide] = GROUP_CULLED
        lit = np.flatnonzero(active.astype(bool) & rooms[self.light_room])
        budget = MAX_GL_LIGHTS - int(bool(model.vis.headlight.active))
        if len(lit) > budget:
            far = np.linalg.norm(data.light_xpos[lit] - np.asarray(view.eye), axis=1)
            elsewhere = ~np.isin(self.light_room[lit], list(here))
            lit = lit[np.lexsort((far, elsewhere, ~self.directional[lit]))[:budget]]
        model.light_active[:] = 0
        model.light_active[lit] = active[lit]
        try:
            yield
        finally:
            model.geom_group[:] = groups
            model.light_active[:] = active


def frustum_arc(view: View, fovy: float, aspect: float) -> tuple[float, float]:
    """The directions on the floor plan (radians, ``lo <= hi``) a pinhole camera at ``view`` can see with vertical
    field of view ``fovy`` degrees and frames ``aspect`` times as wide as high: the span of its four corner rays'
    directions, :data:`CULL_MARGIN` wider either side; every direction if it sees straight down or up."""
    half_v = math.radians(fovy) / 2
    if abs(view.pitch) + math.degrees(half_v) >= 89.0:
        return FULL
    yaw, pitch = math.radians(view.yaw), math.radians(view.pitch)
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, forward)
    tv = math.tan(half_v)
    th = tv * aspect
    turns = []
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            d = forward + sx * th * right + sy * tv * up
            turns.append((math.atan2(d[1], d[0]) - yaw + math.pi) % (2 * math.pi) - math.pi)
    lo, hi = min(turns), max(turns)
    if hi - lo >= math.pi:
        return FULL
    return (yaw + lo - CULL_MARGIN, yaw + hi + CULL_MARGIN)


class SceneRenderer:
    """Renders built scenes at a fixed frame size, in :data:`FAST_LOOK` unless told otherwise.

    The renderer owns one offscreen GL context, made once: :meth:`bind` moves it to another built
    scene (a simulator's next reset, or a slice that rebuilt the model) by remaking only MuJoCo's
    per-model render context, which costs a quarter of a new renderer. ``multisamples``
    (anti-aliasing) and the slices and stacks MuJoCo draws spheres, capsules and cylinders with are
    fixed when that render context is made, so they are arguments here. Frames are drawn exactly as
    ``mujoco.Renderer`` draws them.

    In a house, a view draws only the rooms it can see (:class:`RoomCulling`; ``cull=False`` draws
    every room); the top-down view draws them all.
    """

    def __init__(self, built: BuiltScene, width: int = 300, height: int = 300, shadows: bool = False,
                 multisamples: int = FAST_LOOK["multisamples"], curve_slices: int = FAST_LOOK["curve_slices"],
                 curve_stacks: int = FAST_LOOK["curve_stacks"], cull: bool = True):
        self.width, self.height, self.shadows, self.cull = width, height, shadows, cull
        self._view: View | None = None
        self._culling: RoomCulling | None = None
        self._quality = (multisamples, curve_slices, curve_stacks)
        self.option = mujoco.MjvOption()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._seg_rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._context: mujoco.MjrContext | None = None
        try:
            self._gl = mujoco.GLContext(width, height)
            self._gl.make_current()
        except (mujoco.FatalError, RuntimeError, OSError) as exc:
            raise RenderingError(f"{exc}. {offscreen_failure_hint()}") from exc
        self.bind(built)

    def bind(self, built: BuiltScene) -> None:
        """Render ``built`` from now on (its model gets this renderer's drawing settings)."""
        model = built.model
        if self.width > model.vis.global_.offwidth or self.height > model.vis.global_.offheight:
            raise InvalidValueError(f"a {self.width}×{self.height} frame is larger than the model's offscreen buffer "
                                    f"({model.vis.global_.offwidth}×{model.vis.global_.offheight})")
        set_look(model, *self._quality)
        self._gl.make_current()
        self._free_context()
        try:
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50.value)  # no text is drawn
        except mujoco.FatalError as exc:
            raise RenderingError(f"{exc}. {offscreen_failure_hint()}") from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self.scene = mujoco.MjvScene(model, maxgeom=2 * model.ngeom + 100)
        self.built = built
        self._culling = RoomCulling(built) if built.geom_room is not None else None

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the render context and the GL context."""
        if self._gl is not None:
            self._gl.make_current()
            self._free_context()
            self._gl.free()
            self._gl = None

    def _free_context(self) -> None:
        if self._context is not None:
            self._context.free()
            self._context = None

    def _look(self, view: View) -> None:
        yaw, pitch = math.radians(view.yaw), math.radians(view.pitch)
        forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
        self.camera.orthographic = 0
        self.camera.distance = 1.0
        self.camera.lookat[:] = np.asarray(view.eye) + forward
        self.camera.azimuth = view.yaw
        self.camera.elevation = -view.pitch
        self._view = view

    def _update(self, data: mujoco.MjData) -> None:
        model = self.built.model
        if self._culling is not None and self.cull and self._view is not None:
            with self._culling.applied(model, data, self._view, model.vis.global_.fovy, self.width / self.height):
                mujoco.mjv_updateScene(model, data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL,
                                       self.scene)
        else:
            mujoco.mjv_updateScene(model, data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL,
                                   self.scene)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows

    def _draw(self, rgb: np.ndarray | None, depth: np.ndarray | None) -> None:
        """Render the updated scene and read it back (bottom row first, as OpenGL gives it)."""
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._context)
        mujoco.mjr_readPixels(rgb, depth, self._rect, self._context)

    def _rgb(self) -> np.ndarray:
        frame = np.empty((self.height, self.width, 3), dtype=np.uint8)
        self._draw(frame, None)
        return np.flipud(frame).copy()

    def rgb(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W×3 uint8 colour image."""
        self._look(view)
        self._update(data)
        return self._rgb()

    def depth(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W float32 depth in metres.

        Drawn with segment colours (flat, unlit: the depth is more accurate far away) and turned
        from the reversed-Z depth buffer into metres as ``mujoco.Renderer`` does.
        """
        self._look(view)
        self._update(data)
        flags = self.scene.flags.copy()
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self.scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        buffer = np.empty((self.height, self.width), dtype=np.float32)
        try:
            self._draw(None, buffer)
        finally:
            np.copyto(self.scene.flags, flags)
        model = self.built.model
        znear = np.float32(model.vis.map.znear * model.stat.extent)
        zfar = np.float32(model.vis.map.zfar * model.stat.extent)
        z = buffer.astype(np.float64)
        if self.scene.camera[0].orthographic:
            z = zfar - z * (zfar - znear)
        else:  # undo the reversed-Z perspective projection
            c_coef = np.float32(-0.5) * (-(zfar + znear) / (zfar - znear)) - np.float32(0.5)
            d_coef = np.float32(-0.5) * (-(np.float32(2) * zfar * znear) / (zfar - znear))
            z = d_coef / (z + c_coef)
        return np.flipud(z.astype(np.float32)).copy()

    def instances(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """H×W int32 instance index into ``built.object_ids`` (−1 for walls, floor and nothing)."""
        self._look(view)
        return self._instances(data)

    def _instances(self, data: mujoco.MjData) -> np.ndarray:
        """The instance image from the camera as it is set.

        Rendered with MuJoCo's segment-id colours and decoded through one lookup table from
        scene geom to instance (mujoco.Renderer's own decoding is five times slower).
        """
        self._update(data)
        scene = self.scene
        flags = scene.flags.copy()
        scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            self._draw(self._seg_rgb, None)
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
        """An orthographic bird's-eye RGB view of the whole room, ceiling hidden (see :func:`top_down_frame`)."""
        with self._top_down_camera():
            self._update(data)
            return self._rgb()

    def top_down_instances(self, data: mujoco.MjData) -> np.ndarray:
        """The instance segmentation of :meth:`top_down`'s view (H×W int32, −1 where no instance)."""
        with self._top_down_camera():
            return self._instances(data)

    @contextmanager
    def _top_down_camera(self):
        """Point the free camera straight down over the room, orthographic, with the ceiling hidden.

        MuJoCo sizes an orthographic free camera's frustum as ``distance * tan(fovy / 2)`` either
        side of the centre (``vis.global_.fovy`` in degrees), so fovy is chosen to frame
        :func:`top_down_frame`'s extent; the model's own fovy is restored afterwards.
        """
        cx, cy, extent = top_down_frame(self.built.spec)
        self._view = None  # the whole house, not what a camera in it sees
        self.camera.orthographic = 1
        self.camera.lookat[:] = [cx, cy, 0.0]
        self.camera.distance = TOP_DOWN_DISTANCE
        self.camera.azimuth = 90.0
        self.camera.elevation = -90.0
        fovy = self.built.model.vis.global_.fovy
        self.built.model.vis.global_.fovy = math.degrees(2 * math.atan(extent / 2 / TOP_DOWN_DISTANCE))
        self.option.geomgroup[GROUP_CEILING] = 0
        try:
            yield
        finally:
            self.option.geomgroup[GROUP_CEILING] = 1
            self.built.model.vis.global_.fovy = fovy


#: The 12 edges of a box whose 8 corners are numbered by the bits (x, y, z) of their index.
_BOX_EDGES = tuple((a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1)


def box_pixel_bound(view: View, lo: np.ndarray, hi: np.ndarray, width: int, height: int, fovy: float) -> int:
    """At least as many pixels as anything inside the world box ``[lo, hi]`` can cover in ``view``.

    The part of the box in front of the camera (a millimetre on, nearer than any near plane) is a
    convex solid whose corners are the box's corners there and the points where its edges cross
    that plane; projected through the pinhole camera the renderer uses (vertical field of view
    ``fovy`` degrees, square pixels), the rectangle they span, a pixel wider on each side and
    clipped to the frame, holds every pixel the box's contents can draw. Experts use it to skip
    candidate views that cannot beat the best one seen without rendering them.
    """
    yaw, pitch = math.radians(view.yaw), math.radians(view.pitch)
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, forward)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    rel = corners - np.asarray(view.eye)
    depth = rel @ forward
    near = 1e-3
    if depth.max() <= near:
        return 0
    if depth.min() <= near:  # cut the box at the near plane: its corners in front and its edges' crossings
        cut = [rel[a] + (near - depth[a]) / (depth[b] - depth[a]) * (rel[b] - rel[a])
               for a, b in _BOX_EDGES if (depth[a] - near) * (depth[b] - near) < 0]
        rel = np.vstack([rel[depth > near], *cut]) if cut else rel[depth > near]
        depth = np.maximum(rel @ forward, near)
    focal = height / 2 / math.tan(math.radians(fovy) / 2)
    cols = width / 2 + focal * (rel @ right) / depth
    rows = height / 2 - focal * (rel @ up) / depth
    c0, c1 = max(0.0, cols.min() - 1), min(float(width), cols.max() + 1)
    r0, r1 = max(0.0, rows.min() - 1), min(float(height), rows.max() + 1)
    if c1 <= c0 or r1 <= r0:
        return 0
    return int(math.ceil(c1 - c0) * math.ceil(r1 - r0))


#: Height of the top-down camera above the floor (m): above any ceiling.
TOP_DOWN_DISTANCE = 10.0
#: Margin around the footprint in the top-down view (m, on the larger side).
TOP_DOWN_MARGIN = 0.6


def top_down_frame(spec: SceneSpec) -> tuple[float, float, float]:
    """The top-down view's centre ``(x, y)`` and side length (m): the footprint's box plus a margin."""
    xs = [p[0] for p in spec.footprint]
    ys = [p[1] for p in spec.footprint]
    extent = max(max(xs) - min(xs), max(ys) - min(ys)) + TOP_DOWN_MARGIN
    return (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, extent
