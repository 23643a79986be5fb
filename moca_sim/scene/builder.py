"""The builder: SceneSpec → MuJoCo model, with the tables that tie geoms to object instances.

Built with MuJoCo's native ``MjSpec`` (``tools/bench_build.py`` measures it against
dm-control's PyMJCF for this job). Fixtures are static bodies; their doors and drawers are
child bodies on hinge and slide joints with limits; small objects are free bodies. Concave
objects render their visual mesh and collide through the committed convex decomposition
(``assets/collision``): building never runs coacd.

A frame's cost tracks the geometry drawn, its geoms and above all their vertices (MuJoCo's
renderer lights every vertex), so by default the box parts of one body that look alike (the same
opaque material or colour) are drawn as one mesh, and so are the walls: the mesh has MuJoCo's
normals and texture coordinates for each box, but cuts a small face into fewer squares than
MuJoCo's four by four. The boxes themselves stay in the model, undrawn (group 3), with every
physical property they had: merging changes what is drawn, never the physics, the instance
tables or an instance's bounds.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache

import mujoco
import numpy as np

from moca_sim.catalog import get_class
from moca_sim.catalog.materials import MaterialSpec
from moca_sim.catalog.meshes import collision_hulls, visual_mesh
from moca_sim.catalog.parts import Link, Part, Surface
from moca_sim.catalog.shapes.registry import make_shape
from moca_sim.catalog.table import LIGHT_SOURCES
from moca_sim.catalog.textures import load_texture
from moca_sim.errors import SpecError
from moca_sim.scene.spec import Instance, SceneSpec, Wall, room_at, room_material

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}
#: Geom groups: 0 things, 1 the ceiling (hidden in top-down views), 3 geoms never drawn: collision
#: hulls, and the boxes that a merged mesh draws (kept for their collisions and mass).
GROUP_VISIBLE, GROUP_CEILING, GROUP_COLLISION = 0, 1, 3
#: Suffix of the copy of a textured material that merged meshes use: their texture coordinates
#: carry the material's repeat, so the copy repeats once and not per metre.
UV_MATERIAL = "/uv"
OBJECT_DENSITY = 500.0  # kg/m³, for free objects (hollow things weigh less than water)
MAX_FRAME = 1280  # the largest frame side offscreen rendering supports, pixels


@dataclass(frozen=True)
class JointInfo:
    """One articulation: its instance, link name, joint id, qpos/dof addresses, range, and the
    position actuator that drives it (``actuator_id``; its ``ctrl`` is the joint's target)."""

    object_id: str
    link: str
    joint_id: int
    qpos_adr: int
    dof_adr: int
    kind: str
    range: tuple[float, float]
    actuator_id: int


@dataclass(frozen=True)
class SurfaceInfo:
    """A surface of an instance, expressed in the frame of body ``body_id`` (the instance's or its link's)."""

    object_id: str
    body_id: int
    surface: Surface


@dataclass
class BuiltScene:
    """A compiled scene and its lookup tables.

    ``geom_instance[g]`` is the index into ``object_ids`` of the instance geom ``g`` belongs to,
    or −1 for the room's shell (floor, walls, ceiling).
    """

    spec: SceneSpec
    model: mujoco.MjModel
    object_ids: list[str]
    object_types: list[str]
    geom_instance: np.ndarray
    body_instance: np.ndarray
    root_body: dict[str, int]
    free_qpos: dict[str, int]
    joints: list[JointInfo]
    surfaces: list[SurfaceInfo]
    #: In a house, the room (index into ``spec.rooms``) each geom and each light is in, −1 for the house's own
    #: (its key light, the agent); None in a single room. Free objects' geoms have the room they start in.
    geom_room: np.ndarray | None = None
    light_room: np.ndarray | None = None
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def instance_index(self, object_id: str) -> int:
        """The index of an instance in ``object_ids`` (and in ``geom_instance``)."""
        if len(self._index) != len(self.object_ids):
            self._index = {oid: k for k, oid in enumerate(self.object_ids)}
        return self._index[object_id]

    def type_of(self, object_id: str) -> str:
        """The class of an instance."""
        return self.object_types[self.instance_index(object_id)]


@dataclass(frozen=True)
class _Look:
    """How a geom is coloured: one of the scene's materials by name, or an RGBA of its own."""

    material: str | None = None
    rgba: tuple[float, float, float, float] | None = None

    def geom_kwargs(self, uv: bool = False) -> dict:
        """The geom keywords for this look (``uv``: the material's copy for texture coordinates,
        :data:`UV_MATERIAL`)."""
        if self.material is None:
            return {"rgba": list(self.rgba)}
        return {"material": self.material + UV_MATERIAL if uv else self.material}


@dataclass(frozen=True, eq=False)
class _Box:
    """A box in its body's frame: centre, orientation (unit quaternion, w first) and half sizes."""

    pos: np.ndarray
    quat: list[float]
    half: np.ndarray


class _Merger:
    """Draws the look-alike boxes of a body as one mesh geom per look, the walls included.

    Only opaque looks merge (MuJoCo draws translucent geoms one by one, sorted by distance), and
    only where two or more boxes of a body share one. A mesh draws its boxes as :func:`_box_mesh`
    says, with at most the model's ``vis.quality.numquads`` squares along a face's side, as many
    as MuJoCo draws a box with. The mesh geoms are named ``<body prefix>/merged<j>``; identical
    sets of boxes share one mesh asset.
    """

    def __init__(self, mj: mujoco.MjSpec, materials: dict[str, MaterialSpec]):
        self.mj = mj
        self.materials = materials
        self.quads = mj.visual.quality.numquads
        self.geoms: list[str] = []
        self._meshes: dict[tuple, str] = {}

    def plan(self, looks: list[_Look | None]) -> set[int]:
        """The indices of the boxes to merge among a body's parts (``None``: a part that is no box)."""
        opaque = [look if look is not None and self._opaque(look) else None for look in looks]
        count = Counter(look for look in opaque if look is not None)
        return {k for k, look in enumerate(opaque) if look is not None and count[look] >= 2}

    def _opaque(self, look: _Look) -> bool:
        """Whether ``look`` is fully opaque."""
        return (look.rgba if look.material is None else self.materials[look.material].rgba)[3] >= 1.0

    def draw(self, body, prefix: str, boxes: list[tuple[_Look, _Box]]) -> None:
        """Add to ``body`` one mesh geom per look, drawing that look's boxes; it neither collides nor weighs."""
        by_look: dict[_Look, list[_Box]] = {}
        for look, box in boxes:
            by_look.setdefault(look, []).append(box)
        for j, (look, alike) in enumerate(by_look.items()):
            textured = look.material is not None and self.materials[look.material].texture is not None
            repeat = self.materials[look.material].texrepeat if textured else None
            name = f"{prefix}/merged{j}"
            body.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=self._mesh(alike, repeat),
                group=GROUP_VISIBLE,
                contype=0,
                conaffinity=0,
                density=0.0,
                **look.geom_kwargs(uv=textured),
            )
            self.geoms.append(name)

    def _mesh(self, boxes: list[_Box], repeat: tuple[float, float] | None) -> str:
        """The mesh asset drawing ``boxes`` (with texture coordinates for ``repeat``), added once per model."""
        key = (repeat, np.array([[*b.pos, *b.quat, *b.half] for b in boxes]).tobytes())
        if key not in self._meshes:
            vert, normal, texcoord, face = _box_mesh(boxes, repeat, self.quads)
            mesh = self.mj.add_mesh(name=f"merged_boxes_{len(self._meshes)}")
            mesh.uservert = vert.ravel().tolist()
            mesh.usernormal = normal.ravel().tolist()
            if texcoord is not None:
                mesh.usertexcoord = texcoord.ravel().tolist()
            mesh.userface = face.ravel().tolist()
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
            self._meshes[key] = mesh.name
        return self._meshes[key]

    def collapse_bounds(self, model: mujoco.MjModel) -> None:
        """Shrink each merged geom's bounding box to its origin, a point within its boxes' hull.

        MuJoCo turns a mesh to its principal axes, and the world-axis bounds of a turned box are
        looser than those of the boxes in it: collapsed, the bounds of an instance (and of a body,
        in collision broadphase) stay exactly those of its undrawn boxes.
        """
        model.geom_aabb[[model.geom(name).id for name in self.geoms]] = 0.0


#: The faces of MuJoCo's unit box ([-1, 1]³): the normal, the axes (a, b) its squares run along, and whether
#: a square's corners go round from (a0, b0) or from (a0, b1), as MuJoCo's renderer draws them.
_BOX_FACES = (
    ((0, 0, 1), 0, 1, True), ((0, 0, -1), 0, 1, False),
    ((1, 0, 0), 1, 2, True), ((-1, 0, 0), 1, 2, False),
    ((0, -1, 0), 0, 2, True), ((0, 1, 0), 0, 2, False),
)
#: Largest side (m) of the squares a merged box's face is cut into, up to MuJoCo's ``numquads`` per side: chosen
#: by measurement (a kitchen's frame in 0.7 of the time, RGB frames within about 45 dB PSNR of unmerged ones).
SQUARE_SIDE = 0.5


def _box_surface(half: np.ndarray, quads: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The squares a box with half sizes ``half`` is drawn with: corners (S, 4, 3) in the box's frame,
    normals (S, 3) and the corners' texture coordinates (S, 4, 2), running 0–1 across each face.

    Each face is cut into at most ``quads`` squares a side, as MuJoCo cuts every box face, but no
    more than needed for sides of :data:`SQUARE_SIDE` (lighting is computed at the corners, and
    the squares of a thin board's edge need not be as many as those of a wall).
    """
    counts = tuple(tuple(min(quads, max(1, math.ceil(round(2 * half[k] / SQUARE_SIDE, 9)))) for k in (ia, ib))
                   for _, ia, ib, _ in _BOX_FACES)
    corners, normals, uvs = _unit_surface(counts)
    return corners * half, normals, uvs


@cache
def _unit_surface(counts: tuple[tuple[int, int], ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_box_surface` of the unit box, with ``counts[f]`` squares along the two axes of face ``f``."""
    corners, normals, uvs = [], [], []
    for (normal, ia, ib, up), (na, nb) in zip(_BOX_FACES, counts):
        ea, eb = np.linspace(-1.0, 1.0, na + 1), np.linspace(-1.0, 1.0, nb + 1)
        i, j = (g.ravel() for g in np.meshgrid(np.arange(na), np.arange(nb), indexing="ij"))
        square = np.zeros((na * nb, 4, 3))
        square[..., 3 - ia - ib] = normal[3 - ia - ib]
        for c, (da, db) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1)) if up else ((0, 1), (1, 1), (1, 0), (0, 0))):
            square[:, c, ia], square[:, c, ib] = ea[i + da], eb[j + db]
        corners.append(square)
        normals.append(np.tile(np.asarray(normal, dtype=float), (na * nb, 1)))
        uvs.append(np.stack([(square[..., ia] + 1) / 2, (1 - square[..., ib]) / 2], axis=-1))
    return np.concatenate(corners), np.concatenate(normals), np.concatenate(uvs)


def _box_mesh(boxes: list[_Box], repeat: tuple[float, float] | None,
              quads: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """One mesh that draws ``boxes`` as MuJoCo draws each of them (:func:`_box_surface`): vertices and
    per-vertex normals in the body's frame, texture coordinates (``repeat``: the material's repeats
    per metre; None for an untextured look) and triangles.

    MuJoCo scales a box's texture coordinates by the repeat times the box's x and y half sizes, on
    every face; a square is split into triangles as the software rasteriser (llvmpipe) splits
    MuJoCo's quads, so that a box cut as MuJoCo cuts it is drawn the same to a pixel.
    """
    vert, normal, texcoord = [], [], []
    for box in boxes:
        corners, normals, uvs = _box_surface(box.half, quads)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, np.asarray(box.quat, dtype=float))
        rot = rot.reshape(3, 3)
        vert.append(corners.reshape(-1, 3) @ rot.T + box.pos)
        normal.append(np.repeat(normals @ rot.T, 4, axis=0))
        if repeat is not None:
            texcoord.append((uvs * (repeat[0] * box.half[0], repeat[1] * box.half[1])).reshape(-1, 2))
    vert = np.concatenate(vert)
    first = np.arange(0, len(vert), 4)[:, None, None]
    face = (first + np.array([[0, 1, 3], [1, 2, 3]])).reshape(-1, 3)
    return vert, np.concatenate(normal), np.concatenate(texcoord) if texcoord else None, face


def build_scene(spec: SceneSpec, extend: Callable[[mujoco.MjSpec], None] | None = None,
                merge_static: bool = True) -> BuiltScene:
    """Compile ``spec`` into a MuJoCo model and its instance tables.

    ``extend`` may add bodies of its own (the simulator's agent) to the MjSpec before it is
    compiled; their geoms map to no instance. ``merge_static`` draws the look-alike box parts of
    each body, and the walls, as one mesh each (see the module's docstring); off, every part is
    drawn as its own geom.
    """
    mj = mujoco.MjSpec()
    mj.modelname = spec.scene_id
    mj.compiler.degree = False
    mj.option.timestep = 0.002
    mj.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    mj.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    mj.option.noslip_iterations = 0
    mj.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP  # islands at rest cost nothing until touched
    mj.visual.global_.fovy = 90.0
    mj.visual.global_.offwidth = MAX_FRAME
    mj.visual.global_.offheight = MAX_FRAME
    mj.visual.headlight.ambient = [0.35, 0.35, 0.35]
    mj.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    mj.visual.headlight.specular = [0.0, 0.0, 0.0]
    mj.visual.map.znear = 0.01
    mj.visual.quality.shadowsize = 2048
    mj.stat.extent = 5.0

    _add_materials(mj, spec.materials, uv_copies=merge_static)
    merger = _Merger(mj, spec.materials) if merge_static else None
    shell_rooms = _add_house_shell(mj, spec, merger) if spec.rooms else _add_shell(mj, spec, merger)
    for light in spec.lights:
        lamp = mj.worldbody.add_light(pos=light.pos, dir=light.dir, diffuse=light.diffuse, castshadow=light.castshadow)
        if light.directional:
            lamp.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        else:
            _make_lamp(lamp, attenuation=(1.0, 0.05, 0.02))

    meshes: dict[tuple, tuple[str, list[str]]] = {}
    joint_names: list[tuple[str, str, str, str, tuple[float, float]]] = []
    surfaces: list[tuple[str, str, Surface]] = []
    for inst in spec.instances:
        try:
            _add_instance(mj, inst, meshes, joint_names, surfaces, merger)
        except ValueError as exc:  # a size its shape cannot be drawn at: the spec's fault, named
            raise SpecError(f"{inst.object_id}.size", f"a {inst.object_type} of size {inst.size} cannot be built: "
                                            f"{str(exc).splitlines()[0]}") from None
    if extend is not None:
        extend(mj)

    try:
        model = mj.compile()
    except ValueError as exc:
        raise SpecError(spec.scene_id, f"MuJoCo cannot compile the scene: {str(exc).splitlines()[0]}") from None
    if merger is not None:
        merger.collapse_bounds(model)
    _damp_rotation(model)
    _tune_servos(model)
    built = _tables(spec, model, joint_names, surfaces)
    if spec.rooms:
        built.geom_room, built.light_room = _room_tables(built, shell_rooms)
    return built


def set_initial_joints(built: BuiltScene, data: mujoco.MjData) -> None:
    """Stand each articulation as its instance's initial state says: the joints of an instance that starts open
    (``state["isOpen"]``, a house's open door) at the open end of their range, their servos' targets with them;
    every other joint stays closed, as built. Call it on a fresh ``MjData``, before the first ``mj_forward``."""
    starts_open = {inst.object_id for inst in built.spec.instances if inst.state.get("isOpen", False)}
    for j in built.joints:
        if j.object_id in starts_open:
            data.qpos[j.qpos_adr] = data.ctrl[j.actuator_id] = j.range[1]


def _room_tables(built: BuiltScene, shell_rooms: dict[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """The room of every geom and light of a house: the shell's as built, an instance's where it stands."""
    model, spec = built.model, built.spec
    instance_room = np.array([room_at(spec, *inst.pos[:2]) for inst in spec.instances] + [-1], dtype=np.int32)
    geom_room = instance_room[built.geom_instance]
    for name, room in shell_rooms.items():
        geom_room[model.geom(name).id] = room
    body_room = instance_room[built.body_instance]
    light_room = np.where(model.light_bodyid > 0, body_room[model.light_bodyid], -1).astype(np.int32)
    for light in range(model.nlight):
        if model.light_bodyid[light] == 0 and model.light_type[light] != mujoco.mjtLightType.mjLIGHT_DIRECTIONAL:
            light_room[light] = room_at(spec, *model.light_pos[light, :2])
    return geom_room.astype(np.int32), light_room


def _tune_servos(model: mujoco.MjModel, period: float = 0.25) -> None:
    """Make every door and drawer servo critically damped with this natural period, for its own inertia.

    A fridge door and a drawer differ a hundredfold in inertia; gains from the joint-space
    inertia make both follow their target in about ``period`` seconds without overshoot. The
    joint's own damping and friction are capped to match, so that they cannot stall a light
    link (a box's lid) that the servo drives: damping at most the servo's, friction at most
    what 2 % of the range's error would push.
    """
    omega = 2 * math.pi / period
    for a in range(model.nu):
        joint = model.actuator_trnid[a, 0]
        dof = model.jnt_dofadr[joint]
        inertia = model.dof_M0[dof]  # the joint-space inertia at the reference pose
        kp, kv = inertia * omega**2, 2 * inertia * omega
        model.actuator_gainprm[a, 0] = kp
        model.actuator_biasprm[a, 1:3] = (-kp, -kv)
        span = model.jnt_range[joint, 1] - model.jnt_range[joint, 0]
        model.dof_damping[dof] = min(model.dof_damping[dof], kv)
        model.dof_frictionloss[dof] = min(model.dof_frictionloss[dof], 0.02 * span * kp)


def _damp_rotation(model: mujoco.MjModel, time_constant: float = 0.5) -> None:
    """Give every free body's rotation a damping of its inertia / ``time_constant``.

    Air and cloth stiffness that MuJoCo does not model: a towel hung over a bar would otherwise
    swing for tens of seconds. Falling and tipping are unaffected (their gravity torques are far
    larger than the damping at the speeds they reach).
    """
    for j in np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE):
        dof = model.jnt_dofadr[j]
        model.dof_damping[dof + 3:dof + 6] = model.body_inertia[model.jnt_bodyid[j]].max() / time_constant


def _add_materials(mj: mujoco.MjSpec, materials: dict[str, MaterialSpec], uv_copies: bool) -> None:
    """The scene's textures and materials; with ``uv_copies``, each textured material's copy for merged meshes
    (:data:`UV_MATERIAL`: the same look, its texture placed by the mesh's coordinates alone)."""
    textures = sorted({m.texture for m in materials.values() if m.texture})
    for name in textures:
        img = load_texture(name)
        tex = mj.add_texture(
            name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1], height=img.shape[0], nchannel=3
        )
        tex.data = np.ascontiguousarray(img[::-1]).tobytes()
    for name, m in sorted(materials.items()):
        mat = mj.add_material(
            name=name, rgba=list(m.rgba), specular=m.specular, shininess=m.shininess, texrepeat=list(m.texrepeat)
        )
        if m.texture:
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = m.texture
            mat.texuniform = True
            if uv_copies:
                uv = mj.add_material(
                    name=name + UV_MATERIAL,
                    rgba=list(m.rgba),
                    specular=m.specular,
                    shininess=m.shininess,
                    texrepeat=[1.0, 1.0],
                )
                uv.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = m.texture


def _add_shell(mj: mujoco.MjSpec, spec: SceneSpec, merger: _Merger | None) -> dict[str, int]:
    """The floor, the ceiling and the walls around their openings (the walls drawn as one mesh by ``merger``),
    and beyond each door way a stretch of corridor (:func:`_corridor`): a door way leads somewhere."""
    xs = [p[0] for p in spec.footprint]
    ys = [p[1] for p in spec.footprint]
    cx, cy, hx, hy = (
        (min(xs) + max(xs)) / 2,
        (min(ys) + max(ys)) / 2,
        (max(xs) - min(xs)) / 2 + 0.5,
        (max(ys) - min(ys)) / 2 + 0.5,
    )
    world = mj.worldbody
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, -0.05], material="floor"
    )
    h = spec.ceiling_height
    world.add_geom(name="ceiling", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, h + 0.05],
                   material="ceiling", group=GROUP_CEILING, contype=0, conaffinity=0)
    n = len(spec.walls)
    pieces: list[tuple[str, _Box]] = []
    for i, wall in enumerate(spec.walls):
        convex = (_left_turn(spec.walls[i - 1], wall), _left_turn(wall, spec.walls[(i + 1) % n]))
        pieces += [(f"wall{i}_{j}", _wall_piece(wall, *piece)) for j, piece in enumerate(_wall_pieces(wall, convex))]
        for j, op in enumerate(wall.openings):
            floor, ceiling, walls = _corridor(wall, op, convex, h)
            world.add_geom(name=f"corridor{i}_{j}/floor", type=mujoco.mjtGeom.mjGEOM_BOX, size=floor.half.tolist(),
                           pos=floor.pos.tolist(), quat=floor.quat, material="floor")
            world.add_geom(name=f"corridor{i}_{j}/ceiling", type=mujoco.mjtGeom.mjGEOM_BOX, size=ceiling.half.tolist(),
                           pos=ceiling.pos.tolist(), quat=ceiling.quat, material="ceiling", group=GROUP_CEILING,
                           contype=0, conaffinity=0)
            pieces += [(f"corridor{i}_{j}/wall{k}", box) for k, box in enumerate(walls)]
    _add_walls(mj, pieces, "wall", "walls", merger)
    return {}


def _add_walls(mj: mujoco.MjSpec, pieces: list[tuple[str, _Box]], material: str, prefix: str,
               merger: _Merger | None) -> None:
    """Wall boxes of one material, drawn as one mesh named ``<prefix>/merged0`` by ``merger``."""
    world = mj.worldbody
    look = _Look(material=material)
    merged = merger.plan([look] * len(pieces)) if merger else set()
    for k, (name, box) in enumerate(pieces):
        world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=box.half.tolist(), pos=box.pos.tolist(),
                       quat=box.quat, material=material, group=GROUP_COLLISION if k in merged else GROUP_VISIBLE)
    if merged:
        merger.draw(world, prefix, [(look, pieces[k][1]) for k in sorted(merged)])


#: The corridor beyond a single room's door way: how deep (m, from the wall's outer face), how far it runs on
#: past each jamb, and its walls' thickness.
CORRIDOR_DEPTH, CORRIDOR_RUN, CORRIDOR_WALL = 1.3, 1.0, 0.1


def _corridor(wall: Wall, op, convex: tuple[bool, bool], height: float) -> tuple[_Box, _Box, list[_Box]]:
    """The floor, the ceiling and the walls of a corridor running along ``wall`` outside its opening ``op``:
    what a door way of a single room looks out on (not on the navigation grid: the agent stays in the room).

    It runs :data:`CORRIDOR_RUN` past each jamb, but never past the wall's own ends (at the inner corner
    of an L the next wall runs outward and closes it).
    """
    length = math.dist(wall.start, wall.end)
    t, depth, w = wall.thickness, CORRIDOR_DEPTH, CORRIDOR_WALL
    a0 = max(-t if convex[0] else 0.0, op.offset - CORRIDOR_RUN)
    a1 = min(length + (t if convex[1] else 0.0), op.offset + op.width + CORRIDOR_RUN)

    def box(a: float, b: float, out0: float, out1: float, z0: float, z1: float) -> _Box:
        """The box over ``a..b`` along the wall, ``out0..out1`` outward from its inner face, ``z0..z1`` up."""
        (x0, y0), (x1, y1) = wall.start, wall.end
        dx, dy = (x1 - x0) / length, (y1 - y0) / length
        mid, out = (a + b) / 2, (out0 + out1) / 2
        pos = [x0 + dx * mid + dy * out, y0 + dy * mid - dx * out, (z0 + z1) / 2]
        return _Box(np.array(pos), _yaw_quat(math.atan2(dy, dx)), np.array([(b - a) / 2, (out1 - out0) / 2,
                                                                               (z1 - z0) / 2]))

    floor = box(a0, a1, 0.0, t + depth + w, -0.101, -0.001)  # just below the room's floor, which wins where both are
    ceiling = box(a0, a1, 0.0, t + depth + w, height + 0.001, height + 0.101)
    walls = [box(a0, a1, t + depth, t + depth + w, 0.0, height),  # the corridor's far wall
             box(a0, a0 + w, t, t + depth, 0.0, height), box(a1 - w, a1, t, t + depth, 0.0, height)]  # its ends
    return floor, ceiling, walls


def _add_house_shell(mj: mujoco.MjSpec, spec: SceneSpec, merger: _Merger | None) -> dict[str, int]:
    """Each room of a house: its floor and ceiling (to the middle of the walls around it, in its own materials)
    and its walls, drawn as one mesh per room. Returns the room of each geom by name."""
    world = mj.worldbody
    rooms: dict[str, int] = {}
    by_room: dict[int, list[int]] = {}
    for i, wall in enumerate(spec.walls):
        by_room.setdefault(_wall_room(spec, wall), []).append(i)
    h = spec.ceiling_height
    for k, room in enumerate(spec.rooms):
        xs, ys = [p[0] for p in room.footprint], [p[1] for p in room.footprint]
        reach = max((spec.walls[i].thickness for i in by_room.get(k, [])), default=0.0)
        cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
        hx, hy = (max(xs) - min(xs)) / 2 + reach, (max(ys) - min(ys)) / 2 + reach
        floor, ceiling = _house_material(spec, k, "floor"), _house_material(spec, k, "ceiling")
        world.add_geom(name=f"floor{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, -0.05],
                       material=floor)
        world.add_geom(name=f"ceiling{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, h + 0.05],
                       material=ceiling, group=GROUP_CEILING, contype=0, conaffinity=0)
        rooms[f"floor{k}"] = rooms[f"ceiling{k}"] = k
    for k, indices in sorted(by_room.items()):
        walls = [spec.walls[i] for i in indices]
        pieces: list[tuple[str, _Box]] = []
        for n, (i, wall) in enumerate(zip(indices, walls, strict=True)):
            convex = (_left_turn(walls[n - 1], wall), _left_turn(wall, walls[(n + 1) % len(walls)]))
            pieces += [(f"wall{i}_{j}", _wall_piece(wall, *p)) for j, p in enumerate(_wall_pieces(wall, convex))]
        _add_walls(mj, pieces, _house_material(spec, k, "wall"), f"walls{k}", merger)
        rooms.update({name: k for name, _ in pieces})
        if merger is not None and f"walls{k}/merged0" in merger.geoms:
            rooms[f"walls{k}/merged0"] = k
    return rooms


def _house_material(spec: SceneSpec, room: int, name: str) -> str:
    """A house room's own material ``name`` (floor, wall, ceiling), or the house's where the room has none."""
    own = room_material(room, name)
    return own if own in spec.materials else name


def _wall_room(spec: SceneSpec, wall: Wall) -> int:
    """The room of a house a wall encloses: the one just inside the middle of its inner face (−1 if none)."""
    (x0, y0), (x1, y1) = wall.start, wall.end
    length = math.dist(wall.start, wall.end)
    nx, ny = -(y1 - y0) / length, (x1 - x0) / length
    return room_at(spec, (x0 + x1) / 2 + 0.01 * nx, (y0 + y1) / 2 + 0.01 * ny)


def _left_turn(w0: Wall, w1: Wall) -> bool:
    """Whether the corner from wall ``w0`` into wall ``w1`` is convex (the room turns left)."""
    d0 = np.subtract(w0.end, w0.start)
    d1 = np.subtract(w1.end, w1.start)
    return float(d0[0] * d1[1] - d0[1] * d1[0]) > 0.0


def _make_lamp(light, attenuation: tuple[float, float, float]) -> None:
    """A lamp that lights everything below it: a wide spot light pointing down.

    (MuJoCo's classic renderer lights nothing with point lights, so a lamp is a spot light
    with a cone just short of a hemisphere.)
    """
    light.type = mujoco.mjtLightType.mjLIGHT_SPOT
    light.cutoff = 85.0
    light.exponent = 1.0
    light.attenuation = list(attenuation)


def _wall_pieces(wall: Wall, convex: tuple[bool, bool] = (True, True)) -> list[tuple[float, float, float, float]]:
    """The solid pieces of a wall, (from, to) along it and (bottom, top), around its openings.

    At a convex corner the wall runs on by its thickness to close the corner from outside; at
    the inner corner of an L it stops there, or it would jut into the room.
    """
    length = math.dist(wall.start, wall.end)
    pieces, a = [], -wall.thickness if convex[0] else 0.0
    for op in sorted(wall.openings, key=lambda o: o.offset):
        pieces.append((a, op.offset, 0.0, wall.height))
        pieces.append((op.offset, op.offset + op.width, op.height, wall.height))
        a = op.offset + op.width
    pieces.append((a, length + (wall.thickness if convex[1] else 0.0), 0.0, wall.height))
    return [p for p in pieces if p[1] - p[0] > 1e-6 and p[3] - p[2] > 1e-6]


def _wall_piece(wall: Wall, a: float, b: float, z0: float, z1: float) -> _Box:
    """The box of the piece of ``wall`` from ``a`` to ``b`` along it and from ``z0`` to ``z1`` up, outside the room."""
    (x0, y0), (x1, y1) = wall.start, wall.end
    length = math.dist(wall.start, wall.end)
    dx, dy = (x1 - x0) / length, (y1 - y0) / length
    nx, ny = -dy, dx  # into the room
    mid = (a + b) / 2
    t = wall.thickness
    pos = [x0 + dx * mid - nx * t / 2, y0 + dy * mid - ny * t / 2, (z0 + z1) / 2]
    return _Box(np.array(pos), _yaw_quat(math.atan2(dy, dx)), np.array([(b - a) / 2, t / 2, (z1 - z0) / 2]))


def _yaw_quat(yaw_rad: float) -> list[float]:
    return [math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)]


def _euler_quat(euler_deg) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.radians(np.asarray(euler_deg, dtype=float)), "xyz")
    return q.tolist()


def _add_instance(mj, inst: Instance, meshes: dict, joint_names: list, surfaces: list, merger: _Merger | None) -> None:
    cls = get_class(inst.object_type)
    shape = make_shape(inst.object_type, inst.size, inst.shape_seed)
    body = mj.worldbody.add_body(name=inst.object_id, pos=list(inst.pos), quat=_yaw_quat(math.radians(inst.yaw)))
    free = cls.kind == "object"
    if free:
        body.add_freejoint(name=f"{inst.object_id}/free")
    _add_parts(mj, body, inst.object_id, shape.parts, inst, meshes, free, merger)
    if inst.object_type in LIGHT_SOURCES:
        bulb = body.add_light(
            name=f"{inst.object_id}/bulb",
            pos=[0.0, 0.0, 0.8 * inst.size[2]],
            dir=[0.0, 0.0, -1.0],
            diffuse=[0.9, 0.8, 0.55],
            castshadow=False,
            active=bool(inst.state.get("isToggled", False)),
        )
        _make_lamp(bulb, attenuation=(0.4, 0.3, 0.2))
    surfaces += [(inst.object_id, inst.object_id, s) for s in shape.surfaces]
    for link in shape.links:
        _add_link(mj, body, inst, link, meshes, free, joint_names, merger)
        surfaces += [(inst.object_id, f"{inst.object_id}/{link.name}", s) for s in link.surfaces]


def _add_link(
    mj, body, inst: Instance, link: Link, meshes: dict, free: bool, joint_names: list, merger: _Merger | None
) -> None:
    child = body.add_body(name=f"{inst.object_id}/{link.name}", pos=list(link.anchor))
    jname = f"{inst.object_id}/{link.name}/joint"
    hinge = link.joint == "hinge"
    lo, hi = (math.radians(v) for v in link.range) if hinge else link.range
    child.add_joint(
        name=jname,
        type=mujoco.mjtJoint.mjJNT_HINGE if hinge else mujoco.mjtJoint.mjJNT_SLIDE,
        axis=list(link.axis), range=[lo, hi], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        damping=1.0 if hinge else 5.0, frictionloss=0.3 if hinge else 1.0, armature=0.01,
    )
    _add_parts(mj, child, f"{inst.object_id}/{link.name}", link.parts, inst, meshes, free, merger)
    # a position servo holds the joint where it was put and drives it when opened or closed
    act = mj.add_actuator(name=f"{jname}/servo", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrlrange=[lo, hi], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    act.set_to_position(kp=1.0, kv=0.1)  # gains are set from the link's inertia once compiled
    joint_names.append((inst.object_id, link.name, jname, link.joint, (lo, hi)))


def _add_parts(mj, body, prefix: str, parts: tuple[Part, ...], inst: Instance, meshes: dict, free: bool,
               merger: _Merger | None) -> None:
    """Add the parts of one body (named ``prefix/k``); the boxes ``merger`` merges are drawn by its meshes
    and kept undrawn for physics."""
    looks = [_part_look(part, inst) for part in parts]
    merged = (
        merger.plan([look if part.kind == "box" else None for part, look in zip(parts, looks)]) if merger else set()
    )
    for k, part in enumerate(parts):
        _add_part(
            mj, body, f"{prefix}/{k}", part, looks[k], meshes, free, GROUP_COLLISION if k in merged else GROUP_VISIBLE
        )
    if merged:
        merger.draw(body, prefix, [(looks[k], _Box(np.array(parts[k].pos, dtype=float), _euler_quat(parts[k].euler),
                                                   np.array(parts[k].size, dtype=float))) for k in sorted(merged)])


def _part_look(part: Part, inst: Instance) -> _Look:
    """The look of a part: its own colour (``rgb``, or food's default), else the material its role has in the
    instance's style."""
    if part.rgb is not None or part.material == "food":
        return _Look(rgba=(*(part.rgb or (0.8, 0.8, 0.8)), 1.0))
    return _Look(material=inst.style[part.material])


def _add_part(mj, body, name: str, part: Part, look: _Look, meshes: dict, free: bool, group: int) -> None:
    kw = {"pos": list(part.pos), "quat": _euler_quat(part.euler), **look.geom_kwargs()}
    contact = {"contype": 1, "conaffinity": 1} if part.collide else {"contype": 0, "conaffinity": 0}
    if free:
        kw["density"] = OBJECT_DENSITY if part.collide else 0.0
        if part.kind in ("sphere", "ellipsoid"):
            contact.update(condim=6, friction=[1.0, 0.01, 0.002])
        else:
            contact.update(condim=4, friction=[1.0, 0.01, 0.0001])
    if part.kind != "mesh":
        body.add_geom(name=name, type=_GEOM_TYPES[part.kind], size=list(part.size), group=group, **contact, **kw)
        return
    visual, hulls = _mesh_assets(mj, part, meshes)
    vis_kw = {**kw, "density": 0.0} if free else kw
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=visual, group=group, contype=0, conaffinity=0, **vis_kw
    )
    if part.collide:
        hull_kw = {k: v for k, v in kw.items() if k in ("pos", "quat", "density")}
        for j, hull in enumerate(hulls):
            body.add_geom(name=f"{name}/hull{j}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=hull, group=GROUP_COLLISION,
                          rgba=[0, 0, 0, 0], **contact, **hull_kw)


def _mesh_assets(mj, part: Part, meshes: dict) -> tuple[str, list[str]]:
    """The (visual, hull) mesh assets for a mesh part at its scale, added once per model."""
    key = (part.mesh, tuple(round(s, 5) for s in part.size))
    if key not in meshes:
        stem = f"{part.mesh}_{len(meshes)}"
        verts, faces = visual_mesh(part.mesh)
        m = mj.add_mesh(name=stem, scale=list(part.size))
        m.uservert = verts.ravel().tolist()
        m.userface = faces.ravel().tolist()
        m.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        hulls = []
        for j, hull in enumerate(collision_hulls(part.mesh)):
            h = mj.add_mesh(name=f"{stem}_hull{j}", scale=list(part.size))
            h.uservert = hull.ravel().tolist()
            hulls.append(h.name)
        meshes[key] = (stem, hulls)
    return meshes[key]


def _tables(spec: SceneSpec, model: mujoco.MjModel, joint_names: list, surfaces: list) -> BuiltScene:
    object_ids = [inst.object_id for inst in spec.instances]
    index = {oid: i for i, oid in enumerate(object_ids)}
    body_instance = np.full(model.nbody, -1, dtype=np.int32)
    root_body: dict[str, int] = {}
    for b in range(1, model.nbody):
        root = model.body_rootid[b]
        name = model.body(root).name
        if name not in index:  # a body that ``extend`` added
            continue
        body_instance[b] = index[name]
        if b == root:
            root_body[name] = b
    geom_instance = body_instance[model.geom_bodyid].astype(np.int32)
    free_qpos = {
        oid: int(model.jnt_qposadr[model.joint(f"{oid}/free").id])
        for oid, inst in zip(object_ids, spec.instances)
        if get_class(inst.object_type).kind == "object"
    }
    joints = []
    for oid, link, jname, kind, rng in joint_names:
        j = model.joint(jname).id
        act = model.actuator(f"{jname}/servo").id
        joints.append(JointInfo(oid, link, j, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]), kind, rng, act))
    surface_table = [SurfaceInfo(oid, model.body(body).id, s) for oid, body, s in surfaces]
    return BuiltScene(spec, model, object_ids, [i.object_type for i in spec.instances], geom_instance, body_instance,
                      root_body, free_qpos, joints, surface_table)
