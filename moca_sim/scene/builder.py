"""The builder: SceneSpec → MuJoCo model, with the tables that tie geoms to object instances.

Built with MuJoCo's native ``MjSpec`` (``tools/bench_build.py`` measures it against
dm-control's PyMJCF for this job). Fixtures are static bodies; their doors and drawers are
child bodies on hinge and slide joints with limits; small objects are free bodies. Concave
objects render their visual mesh and collide through the committed convex decomposition
(``assets/collision``): building never runs coacd.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from moca_sim.catalog import get_class
from moca_sim.catalog.materials import MaterialSpec
from moca_sim.catalog.meshes import collision_hulls, visual_mesh
from moca_sim.catalog.parts import Link, Part, Surface
from moca_sim.catalog.shapes.registry import make_shape
from moca_sim.catalog.table import LIGHT_SOURCES
from moca_sim.catalog.textures import load_texture
from moca_sim.scene.spec import Instance, SceneSpec, Wall

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}
#: Geom groups: 0 things, 1 the ceiling (hidden in top-down views), 3 collision-only hulls.
GROUP_VISIBLE, GROUP_CEILING, GROUP_COLLISION = 0, 1, 3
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
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    def instance_index(self, object_id: str) -> int:
        """The index of an instance in ``object_ids`` (and in ``geom_instance``)."""
        if len(self._index) != len(self.object_ids):
            self._index = {oid: k for k, oid in enumerate(self.object_ids)}
        return self._index[object_id]

    def type_of(self, object_id: str) -> str:
        """The class of an instance."""
        return self.object_types[self.instance_index(object_id)]


def build_scene(spec: SceneSpec, extend: Callable[[mujoco.MjSpec], None] | None = None) -> BuiltScene:
    """Compile ``spec`` into a MuJoCo model and its instance tables.

    ``extend`` may add bodies of its own (the simulator's agent) to the MjSpec before it is
    compiled; their geoms map to no instance.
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

    _add_materials(mj, spec.materials)
    _add_shell(mj, spec)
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
        _add_instance(mj, inst, meshes, joint_names, surfaces)
    if extend is not None:
        extend(mj)

    model = mj.compile()
    _damp_rotation(model)
    _tune_servos(model)
    return _tables(spec, model, joint_names, surfaces)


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


def _add_materials(mj: mujoco.MjSpec, materials: dict[str, MaterialSpec]) -> None:
    textures = sorted({m.texture for m in materials.values() if m.texture})
    for name in textures:
        img = load_texture(name)
        tex = mj.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=img.shape[1], height=img.shape[0], nchannel=3)
        tex.data = np.ascontiguousarray(img[::-1]).tobytes()
    for name, m in sorted(materials.items()):
        mat = mj.add_material(name=name, rgba=list(m.rgba), specular=m.specular, shininess=m.shininess, texrepeat=list(m.texrepeat))
        if m.texture:
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = m.texture
            mat.texuniform = True


def _add_shell(mj: mujoco.MjSpec, spec: SceneSpec) -> None:
    xs = [p[0] for p in spec.footprint]
    ys = [p[1] for p in spec.footprint]
    cx, cy, hx, hy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, (max(xs) - min(xs)) / 2 + 0.5, (max(ys) - min(ys)) / 2 + 0.5
    world = mj.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, -0.05], material="floor")
    h = spec.ceiling_height
    world.add_geom(name="ceiling", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, 0.05], pos=[cx, cy, h + 0.05],
                   material="ceiling", group=GROUP_CEILING, contype=0, conaffinity=0)
    n = len(spec.walls)
    for i, wall in enumerate(spec.walls):
        convex = (_left_turn(spec.walls[i - 1], wall), _left_turn(wall, spec.walls[(i + 1) % n]))
        for j, (a, b, z0, z1) in enumerate(_wall_pieces(wall, convex)):
            _add_wall_piece(world, f"wall{i}_{j}", wall, a, b, z0, z1)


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


def _add_wall_piece(world, name: str, wall: Wall, a: float, b: float, z0: float, z1: float) -> None:
    (x0, y0), (x1, y1) = wall.start, wall.end
    length = math.dist(wall.start, wall.end)
    dx, dy = (x1 - x0) / length, (y1 - y0) / length
    nx, ny = -dy, dx  # into the room
    mid = (a + b) / 2
    t = wall.thickness
    pos = [x0 + dx * mid - nx * t / 2, y0 + dy * mid - ny * t / 2, (z0 + z1) / 2]
    yaw = math.atan2(dy, dx)
    world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[(b - a) / 2, t / 2, (z1 - z0) / 2], pos=pos,
                   quat=_yaw_quat(yaw), material="wall")


def _yaw_quat(yaw_rad: float) -> list[float]:
    return [math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)]


def _euler_quat(euler_deg) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.radians(np.asarray(euler_deg, dtype=float)), "xyz")
    return q.tolist()


def _add_instance(mj, inst: Instance, meshes: dict, joint_names: list, surfaces: list) -> None:
    cls = get_class(inst.object_type)
    shape = make_shape(inst.object_type, inst.size, inst.shape_seed)
    body = mj.worldbody.add_body(name=inst.object_id, pos=list(inst.pos), quat=_yaw_quat(math.radians(inst.yaw)))
    free = cls.kind == "object"
    if free:
        body.add_freejoint(name=f"{inst.object_id}/free")
    for k, part in enumerate(shape.parts):
        _add_part(mj, body, f"{inst.object_id}/{k}", part, inst, meshes, free)
    if inst.object_type in LIGHT_SOURCES:
        bulb = body.add_light(name=f"{inst.object_id}/bulb", pos=[0.0, 0.0, 0.8 * inst.size[2]], dir=[0.0, 0.0, -1.0],
                              diffuse=[0.9, 0.8, 0.55], castshadow=False, active=bool(inst.state.get("isToggled", False)))
        _make_lamp(bulb, attenuation=(0.4, 0.3, 0.2))
    surfaces += [(inst.object_id, inst.object_id, s) for s in shape.surfaces]
    for link in shape.links:
        _add_link(mj, body, inst, link, meshes, free, joint_names)
        surfaces += [(inst.object_id, f"{inst.object_id}/{link.name}", s) for s in link.surfaces]


def _add_link(mj, body, inst: Instance, link: Link, meshes: dict, free: bool, joint_names: list) -> None:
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
    for k, part in enumerate(link.parts):
        _add_part(mj, child, f"{inst.object_id}/{link.name}/{k}", part, inst, meshes, free)
    # a position servo holds the joint where it was put and drives it when opened or closed
    act = mj.add_actuator(name=f"{jname}/servo", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrlrange=[lo, hi], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    act.set_to_position(kp=1.0, kv=0.1)  # gains are set from the link's inertia once compiled
    joint_names.append((inst.object_id, link.name, jname, link.joint, (lo, hi)))


def _add_part(mj, body, name: str, part: Part, inst: Instance, meshes: dict, free: bool) -> None:
    kw = dict(pos=list(part.pos), quat=_euler_quat(part.euler))
    if part.rgb is not None or part.material == "food":
        kw["rgba"] = [*(part.rgb or (0.8, 0.8, 0.8)), 1.0]
    else:
        kw["material"] = inst.style[part.material]
    contact = dict(contype=1, conaffinity=1) if part.collide else dict(contype=0, conaffinity=0)
    if free:
        kw["density"] = OBJECT_DENSITY if part.collide else 0.0
        if part.kind in ("sphere", "ellipsoid"):
            contact.update(condim=6, friction=[1.0, 0.01, 0.002])
        else:
            contact.update(condim=4, friction=[1.0, 0.01, 0.0001])
    if part.kind != "mesh":
        body.add_geom(name=name, type=_GEOM_TYPES[part.kind], size=list(part.size), group=GROUP_VISIBLE, **contact, **kw)
        return
    visual, hulls = _mesh_assets(mj, part, meshes)
    vis_kw = dict(kw, density=0.0) if free else kw
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=visual, group=GROUP_VISIBLE, contype=0, conaffinity=0, **vis_kw)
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
