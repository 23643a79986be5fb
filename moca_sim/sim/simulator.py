"""The Simulator: an egocentric agent in a built scene, driven by ALFRED's discrete actions.

``step`` takes an action name and, for interactions, a boolean mask (ALFRED's rule) or an
objectId (for experts and scripted tests), and returns an :class:`Event` with the RGB frame,
``last_action_success`` and ``error_message``. In a house, ``grid`` follows its doors: a door opened or closed
(by mask, as a cabinet's) or stood open or shut (:meth:`Simulator.set_doors`) changes where the agent can
stand, ``open_grid`` is the grid with every door open. Depth, instance segmentation and metadata of the
current state are computed only when asked for (``depth()``, ``instance_segmentation()``,
``metadata()``), so plain navigation costs one render.
"""

from __future__ import annotations

import copy
import math
from collections import OrderedDict
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np

from moca_sim.catalog import get_class
from moca_sim.catalog.classes import alfred_tables
from moca_sim.errors import InvalidValueError, MocaSimError, UnknownNameError, check_choice
from moca_sim.scene.builder import MAX_FRAME, BuiltScene, build_scene, set_initial_joints
from moca_sim.scene.doors import doors
from moca_sim.scene.navgrid import NavGrid, closed_door_cells, open_nav_grid, with_doors
from moca_sim.scene.settle import settle
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim import effects
from moca_sim.sim.actions import INTERACTION, STOP, canonical_action
from moca_sim.sim.agent import AGENT_RADIUS, EYE_HEIGHT, HORIZON_MAX, HORIZON_MIN, HORIZON_STEP, AgentPose
from moca_sim.sim.interaction import INTERACTION_RULES, applies, check_mask, select_by_mask
from moca_sim.sim.render import FAST_LOOK, SceneRenderer, box_pixel_bound
from moca_sim.sim.states import StateTable

_SETTINGS = alfred_tables()["simulator_settings"]
AGENT_BODY = "agent"
#: How much smaller than the frame :meth:`Simulator.segmentation_from` renders (per side).
PROBE_SCALE = 2
#: How many compiled scenes a simulator keeps for its next resets (:meth:`Simulator._build`): a room's model is
#: a few MB and compiling it takes about 0.2–0.3 s, copying it under 10 ms.
BUILD_CACHE = 64
#: How interactions are carried out: ``"abstract"`` (the default: ALFRED's, the object teleported into
#: the hand or onto a spot) or ``"arm"`` (a robot arm does it, judged by the physical outcome;
#: :mod:`moca_sim.sim.arm_mode`).
INTERACTION_MODES = ("abstract", "arm")


class EpisodeFinishedError(MocaSimError, RuntimeError):
    """``step`` after ``Stop``: the episode is over until ``reset``."""


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings (ALFRED's defaults).

    ``interaction_rule`` is how a mask becomes a target: ``"alfred"`` (ALFRED's rule, the
    default) or ``"lenient"`` (see :mod:`moca_sim.sim.interaction`). ``multisamples``,
    ``curve_slices``, ``curve_stacks`` and ``merge_static`` set how frames are drawn
    (anti-aliasing, the detail of round shapes, look-alike static parts drawn as one mesh): the
    defaults are :data:`~moca_sim.sim.render.FAST_LOOK`, and
    ``SimConfig(**CLASSIC_LOOK)`` gives MuJoCo's default look. ``interaction_mode`` is
    :data:`INTERACTION_MODES`' ``"abstract"`` (the default) or ``"arm"``. Every field is checked when the
    config is made, naming the bad value.
    """

    width: int = 300
    height: int = 300
    shadows: bool = False
    visibility_distance: float = float(_SETTINGS["visibility_distance_m"])
    min_visible_pixels: int = int(_SETTINGS["min_visible_pixels"])
    eye_height: float = EYE_HEIGHT
    interaction_rule: str = "alfred"
    multisamples: int = FAST_LOOK["multisamples"]
    curve_slices: int = FAST_LOOK["curve_slices"]
    curve_stacks: int = FAST_LOOK["curve_stacks"]
    merge_static: bool = FAST_LOOK["merge_static"]
    interaction_mode: str = "abstract"

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 16 <= value <= MAX_FRAME:
                raise InvalidValueError(
                    f"SimConfig.{name} must be an integer in 16..{MAX_FRAME} (pixels), got {value!r}"
                )
        for name in ("shadows", "merge_static"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidValueError(f"SimConfig.{name} must be True or False, got {getattr(self, name)!r}")
        for name in ("visibility_distance", "eye_height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
                raise InvalidValueError(f"SimConfig.{name} must be a positive number of metres, got {value!r}")
        value = self.min_visible_pixels
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InvalidValueError(f"SimConfig.min_visible_pixels must be an integer >= 0, got {value!r}")
        check_choice("SimConfig.interaction_rule", self.interaction_rule, INTERACTION_RULES)
        check_choice("SimConfig.interaction_mode", self.interaction_mode, INTERACTION_MODES)
        for name, low, high in (("multisamples", 0, 16), ("curve_slices", 3, 64), ("curve_stacks", 2, 64)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise InvalidValueError(f"SimConfig.{name} must be an integer in {low}..{high}, got {value!r}")

    @property
    def look(self) -> dict[str, int]:
        """The renderer's drawing settings (:class:`~moca_sim.sim.render.SceneRenderer`'s keywords;
        ``merge_static`` goes to the builder)."""
        return {"multisamples": self.multisamples, "curve_slices": self.curve_slices, "curve_stacks": self.curve_stacks}


@dataclass(frozen=True)
class Event:
    """What one step returns (``rgb`` is None inside :meth:`Simulator.without_frames`)."""

    rgb: np.ndarray | None
    last_action: str
    last_action_success: bool
    error_message: str
    pose: AgentPose
    target: str | None = None


class Simulator:
    """One scene at a time, one agent, renderers made once and moved to each new scene. Close it (or use
    ``with``) to release their GL contexts.

    The simulator owns all the state of the world: the scene (``spec``, ``built``, ``data``,
    ``grid``, ``open_grid``), the episode (``pose``, ``states``, what the hand holds, ``steps``, ``finished``) and
    what is derived from the current state (frames, distances, metadata), which any change
    invalidates. The effects of interactions (:mod:`moca_sim.sim.effects`) change it through the
    methods below (:meth:`grasp`, :meth:`release`, :meth:`state_changed`, ...), never its fields.
    """

    def __init__(self, config: SimConfig | None = None):
        if config is not None and not isinstance(config, SimConfig):
            raise InvalidValueError(f"config must be a SimConfig, got {type(config).__name__}")
        self.config = config or SimConfig()
        # the scene, set by reset
        self.spec: SceneSpec | None = None
        self.built: BuiltScene | None = None
        self.data: mujoco.MjData | None = None
        #: Where the agent can stand now (the doors as they are) and where it could with every door open.
        self.grid: NavGrid | None = None
        self.open_grid: NavGrid | None = None
        self._doors: tuple[str, ...] = ()
        self.renderer: SceneRenderer | None = None
        self._probe: SceneRenderer | None = None  # half-size, for segmentation_from
        self._agent_geom = self._agent_mocap = -1
        self._collision: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # a held object's own contact masks
        # the episode
        self.pose: AgentPose | None = None
        self.states: StateTable | None = None
        self._held: str | None = None
        self._riders: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.finished = False
        self.steps = 0
        # derived from the current state, dropped on every change
        self._cache: dict[str, Any] = {}
        self._frames = True
        #: Compiled scenes by SceneSpec (its JSON), least recently used first (:meth:`_build`).
        self._builds: OrderedDict[str, BuiltScene] = OrderedDict()
        #: The MjData each cached build settled to at its first reset (:meth:`_settle`), by the same keys.
        self._settled: dict[str, mujoco.MjData] = {}
        # --- arm mode hook: the robot that carries out interactions (None in abstract mode) ---
        self._arm = None
        if self.config.interaction_mode == "arm":
            from moca_sim.sim.arm_mode import ArmMode

            self._arm = ArmMode(self)

    # --- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the renderers."""
        for renderer in (self.renderer, self._probe):
            if renderer is not None:
                renderer.close()
        self.renderer = self._probe = None

    def reset(self, spec: SceneSpec, pose: AgentPose | None = None, seed: int = 0) -> Event:
        """Build ``spec``, settle it and stand the agent at ``pose`` (or a seeded grid cell).

        The renderers are kept and moved to the new scene (a GL context is made once per simulator)."""
        self.built = None  # until the new scene stands, there is none to step in
        self._load(spec)
        self._settle(spec)
        self.open_grid = open_nav_grid(spec)
        self._doors = tuple(d.object_id for d in doors(spec))
        self.states = StateTable(self.built)
        self._refresh_grid()
        if not self.grid.cells:
            raise InvalidValueError(f"scene {spec.scene_id} has no standable floor")
        if pose is None:
            cell = self.grid.cells[int(np.random.default_rng(seed).integers(len(self.grid.cells)))]
            pose = AgentPose(cell, int(np.random.default_rng([seed, 1]).choice([0, 90, 180, 270])))
        elif pose.cell not in self.grid:
            raise InvalidValueError(f"agent cell {pose.cell} is not on the navigation grid of {spec.scene_id}")
        self.pose = pose
        self._held, self._riders = None, {}
        self.finished = False
        self.steps = 0
        self._place_agent()
        return self._event("Reset", True, "")

    def _load(self, spec: SceneSpec) -> None:
        """Build ``spec`` with the agent's body and a fresh MjData, and point the renderer at it."""
        self.spec = spec
        self.built = self._build(spec)
        model = self.built.model
        self.data = mujoco.MjData(model)
        set_initial_joints(self.built, self.data)
        mujoco.mj_forward(model, self.data)
        if self._arm is not None:  # arm mode hook
            self._arm.attach()
        if self.renderer is None:
            self.renderer = SceneRenderer(self.built, self.config.width, self.config.height, self.config.shadows,
                                          **self.config.look)
        else:
            self.renderer.bind(self.built)
        self._agent_geom = model.geom(f"{AGENT_BODY}/body").id
        self._agent_mocap = model.body(AGENT_BODY).mocapid[0]
        self._collision = {}
        self._cache = {}

    def _build(self, spec: SceneSpec) -> BuiltScene:
        """``spec`` compiled with the agent's body: in abstract mode a copy of the model compiled at an earlier
        reset of the same SceneSpec (the last :data:`BUILD_CACHE` distinct ones are kept, untouched: the world
        changes only the copy), else compiled now (always in arm mode, whose robot is built with the scene)."""
        if self._arm is not None:  # arm mode hook
            return build_scene(spec, extend=_with_robot(self._arm.extend), merge_static=self.config.merge_static)
        key = spec.to_json()
        pristine = self._builds.pop(key, None)
        if pristine is None:
            pristine = build_scene(spec, extend=_add_agent_body, merge_static=self.config.merge_static)
        self._builds[key] = pristine
        while len(self._builds) > BUILD_CACHE:
            self._settled.pop(self._builds.popitem(last=False)[0], None)
        return replace(pristine, model=copy.copy(pristine.model), _index={})

    def _settle(self, spec: SceneSpec) -> None:
        """Let the new scene's physics come to rest: the first reset of a cached build settles it
        (:func:`~moca_sim.scene.settle.settle`) and keeps a copy of the MjData it came to rest in; a later reset of
        the same SceneSpec copies it back (``mj_copyData``: the same bytes as settling again, which is a few
        physics steps of the whole house, about 0.2 s). The whole MjData, not ``mj_getState``'s integration
        state: MuJoCo's sleeping bodies (``tree_asleep``) are not in it, and a scene restored from that state
        alone woke every body, so that its physics steps came out otherwise. A copy holds about 1 MB of memory
        (the arena's unused pages are never touched)."""
        model, data = self.built.model, self.data
        key = spec.to_json() if self._arm is None else None
        kept = self._settled.get(key)
        if kept is not None:
            mujoco.mj_copyData(data, model, kept)
            return
        settle(model, data)
        if key in self._builds:
            kept = mujoco.MjData(model)
            mujoco.mj_copyData(kept, model, data)
            self._settled[key] = kept

    def replace_spec(self, spec: SceneSpec) -> None:
        """Rebuild the world from a changed SceneSpec (slicing), keeping the state of everything kept.

        Free objects keep their poses, joints their positions and targets, instances their
        states and ALFRED's records; the hand keeps what it holds.
        """
        old, data, states = self.built, self.data, self.states
        robot = self._arm.save() if self._arm is not None else None  # arm mode hook
        free = {oid: data.qpos[a:a + 7].copy() for oid, a in old.free_qpos.items()}
        joints = {(j.object_id, j.link): (data.qpos[j.qpos_adr], data.ctrl[j.actuator_id]) for j in old.joints}
        self._load(spec)
        new_data = self.data
        for oid, a in self.built.free_qpos.items():
            if oid in free:
                new_data.qpos[a:a + 7] = free[oid]
        for j in self.built.joints:
            if (j.object_id, j.link) in joints:
                new_data.qpos[j.qpos_adr], new_data.ctrl[j.actuator_id] = joints[(j.object_id, j.link)]
        self.states = StateTable(self.built)
        for oid, st in states.states.items():
            if oid in self.states.states:
                self.states.states[oid] = st
                self.states.refresh_look(oid)
        self.states.heated, self.states.cooled, self.states.cleaned = states.heated, states.cooled, states.cleaned
        held, _ = self.release()
        if robot is not None:  # arm mode hook: the robot as it was, holding what it held
            self._arm.restore(robot)
            if held is not None:
                self.grasp(held, {})
        elif held is not None:  # the new model's bodies: take it into the hand again
            effects.hold(self, held)
        self._place_agent()

    def segmentation_from(self, pose: AgentPose) -> np.ndarray:
        """The instance segmentation the agent would see from ``pose``, at half the frame size (for
        experts scoring candidate poses: the agent stays where it is, nothing else changes; a pixel
        here stands for :data:`PROBE_SCALE` ² pixels of the frame). A pose probed again before the
        state changes is not rendered again."""
        if self._probe is None:
            self._probe = SceneRenderer(self.built, self.config.width // PROBE_SCALE, self.config.height // PROBE_SCALE,
                                        **self.config.look)
        elif self._probe.built is not self.built:  # moved to the current scene only when it is needed
            self._probe.bind(self.built)

        def render() -> np.ndarray:
            here = self.pose
            self.pose = pose
            self._place_agent()
            try:
                seg = self._probe.instances(self.data, pose.view(self.config.eye_height))
                seg.flags.writeable = False  # kept for the next probe of this pose
                return seg
            finally:
                self.pose = here
                self._place_agent()

        return self.cached(f"probe {pose.cell} {pose.rotation} {pose.horizon}", render)

    def probe_pixel_bound(self, pose: AgentPose, index: int) -> int:
        """An upper bound on the pixels of instance ``index`` in :meth:`segmentation_from` ``(pose)``,
        from its bounding box alone (nothing is rendered; see :func:`~moca_sim.sim.render.box_pixel_bound`)."""
        lo, hi = self.instance_boxes()
        return box_pixel_bound(pose.view(self.config.eye_height), lo[index], hi[index],
                               self.config.width // PROBE_SCALE, self.config.height // PROBE_SCALE,
                               float(self.built.model.vis.global_.fovy))

    def teleport(self, pose: AgentPose) -> Event:
        """Stand the agent at a grid pose (for experts and scripted tests; not an agent action)."""
        if pose.cell not in self.grid:
            raise InvalidValueError(f"agent cell {pose.cell} is not on the navigation grid of {self.spec.scene_id}")
        if not HORIZON_MIN <= pose.horizon <= HORIZON_MAX or pose.rotation not in (0, 90, 180, 270):
            raise InvalidValueError(
                f"pose {pose} needs a rotation in 0/90/180/270 and a horizon in {HORIZON_MIN}..{HORIZON_MAX}"
            )
        self.pose = pose
        self.state_changed()
        self._place_agent()
        return self._event("Teleport", True, "")

    @property
    def doors(self) -> tuple[str, ...]:
        """The objectIds of the scene's doors (a house's, in its door ways; none in a room)."""
        return self._doors

    def door_states(self) -> dict[str, bool]:
        """Whether each door is open now (objectId -> open)."""
        return {d: self.states[d].isOpen for d in self._doors}

    def set_doors(self, states: bool | Mapping[str, bool]) -> None:
        """Stand doors open or closed at once, without physics (for experts, environments and scripted tests; not
        an agent action): every door as ``states`` says when it is a bool, else those it names (objectId -> open).
        The grid follows. A door that would close on the agent (its cell among those the closed door takes) is
        refused, and nothing changes."""
        wanted = dict.fromkeys(self._doors, states) if isinstance(states, bool) else dict(states)
        unknown = sorted(set(wanted) - set(self._doors))
        if unknown:
            raise UnknownNameError("door", unknown[0], self._doors)
        for door, is_open in wanted.items():
            if not is_open and self.pose.cell in closed_door_cells(self.open_grid, self.spec, door):
                raise InvalidValueError(f"{door} cannot close: the agent stands in its way at cell {self.pose.cell}")
        model, data = self.built.model, self.data
        for j in self.built.joints:
            if j.object_id in wanted:
                data.qpos[j.qpos_adr] = data.ctrl[j.actuator_id] = j.range[1] if wanted[j.object_id] else j.range[0]
                data.qvel[j.dof_adr] = 0.0
        for door, is_open in wanted.items():
            self.states[door].isOpen = bool(is_open)
        mujoco.mj_forward(model, data)
        self._refresh_grid()
        self.state_changed()

    def _refresh_grid(self) -> None:
        """The grid of the doors as they are now: the open grid less what each closed door takes."""
        self.grid = with_doors(self.open_grid, self.spec, self.door_states())

    # --- observation -------------------------------------------------------------------------
    def rgb(self) -> np.ndarray:
        """The egocentric colour frame of the current state (H×W×3 uint8)."""
        def render() -> np.ndarray:
            frame = self.renderer.rgb(self.data, self.pose.view(self.config.eye_height))
            frame.flags.writeable = False  # shared by the event and the cache: copy it to draw on it
            return frame

        return self.cached("rgb", render)

    def depth(self) -> np.ndarray:
        """The egocentric depth frame in metres (H×W float32)."""
        return self.cached("depth", lambda: self.renderer.depth(self.data, self.pose.view(self.config.eye_height)))

    def instance_segmentation(self) -> np.ndarray:
        """H×W int32 instance indices into ``built.object_ids`` (−1: walls, floor, nothing)."""
        return self.cached("instances",
                           lambda: self.renderer.instances(self.data, self.pose.view(self.config.eye_height)))

    def class_map(self) -> tuple[np.ndarray, list[str]]:
        """H×W int32 class indices into the returned class list (−1 where no instance)."""
        seg = self.instance_segmentation()
        classes = sorted(set(self.built.object_types))
        lookup = np.array([classes.index(t) for t in self.built.object_types] + [-1], dtype=np.int32)
        return lookup[seg], classes

    def metadata(self) -> dict:
        """AI2-THOR-style metadata: the agent, the held object and every object's state."""
        from moca_sim.sim.metadata import scene_metadata

        return self.cached("metadata", lambda: scene_metadata(self))

    # --- acting ----------------------------------------------------------------------------
    def step(self, action: str, mask: np.ndarray | None = None, object_id: str | None = None) -> Event:
        """Apply one action; interactions need a ``mask`` or an ``object_id``."""
        if self.built is None:
            raise MocaSimError("call reset(spec) before step()")
        if self.finished:
            raise EpisodeFinishedError("the episode has ended with Stop; call reset() to start another")
        action = canonical_action(action)
        if action not in INTERACTION and (mask is not None or object_id is not None):
            raise InvalidValueError(f"{action} takes no mask or object id (only {', '.join(INTERACTION)} do)")
        if mask is not None:
            check_mask(mask, (self.config.height, self.config.width))
        self.steps += 1
        self.state_changed()
        if action == STOP:
            self.finished = True
            return self._event(action, True, "")
        if action in INTERACTION:
            return self._interact(action, mask, object_id)
        ok, err = self._navigate(action)
        return self._event(action, ok, err)

    def _navigate(self, action: str) -> tuple[bool, str]:
        pose = self.pose
        if action == "MoveAhead":
            target = pose.after(action)
            if target.cell not in self.grid:
                return False, "MoveAhead blocked: no floor to stand on there"
            blocker = self._blocked_at(target)
            if blocker:
                return False, f"MoveAhead blocked by {blocker}"
            self.pose = target
        elif action in ("RotateLeft", "RotateRight"):
            self.pose = pose.after(action)
        else:
            horizon = pose.horizon + (HORIZON_STEP if action == "LookDown" else -HORIZON_STEP)
            if not HORIZON_MIN <= horizon <= HORIZON_MAX:
                return False, f"{action}: the horizon must stay within {HORIZON_MIN}..{HORIZON_MAX} degrees"
            self.pose = pose.tilted(horizon - pose.horizon)
        self._place_agent()
        return True, ""

    def _blocked_at(self, pose: AgentPose) -> str:
        """What the agent's body would touch at ``pose`` (an open door, say), or ''."""
        model, data = self.built.model, self.data
        saved = data.mocap_pos[self._agent_mocap].copy()
        data.mocap_pos[self._agent_mocap, :2] = pose.position
        model.geom_contype[self._agent_geom] = model.geom_conaffinity[self._agent_geom] = 1
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        hit = ""
        for c in data.contact[: data.ncon]:
            if self._agent_geom in (c.geom1, c.geom2) and c.dist < 0:
                other = c.geom2 if c.geom1 == self._agent_geom else c.geom1
                k = self.built.geom_instance[other]
                if k >= 0 and self.built.object_ids[k] != self.held:
                    hit = self.built.object_ids[k]
                    break
        model.geom_contype[self._agent_geom] = model.geom_conaffinity[self._agent_geom] = 0
        data.mocap_pos[self._agent_mocap] = saved
        mujoco.mj_kinematics(model, data)
        return hit

    def _place_agent(self) -> None:
        if self._arm is not None:  # arm mode hook: the robot stands there, with what it holds
            self._arm.place_agent()
            return
        x, y = self.pose.position
        self.data.mocap_pos[self._agent_mocap] = (x, y, 0.0)
        if self.held is not None:  # the agent's own body is invisible: only what it holds must be redrawn
            effects.carry(self, self.held)
            mujoco.mj_kinematics(self.built.model, self.data)

    def _interact(self, action: str, mask: np.ndarray | None, object_id: str | None) -> Event:
        if (mask is None) == (object_id is None):
            raise InvalidValueError(f"{action} needs exactly one of mask= or object_id=")
        if mask is not None:
            idx, err = select_by_mask(mask, self.instance_segmentation(), action, self.built.object_types,
                                      self.distances(), self._held_index(), self.config.visibility_distance,
                                      self.config.interaction_rule)
            if idx is None:
                return self._event(action, False, err)
            object_id = self.built.object_ids[idx]
        elif object_id not in self.states.states:
            return self._event(action, False, f"no object {object_id!r} in this scene", object_id)
        else:
            cls = get_class(self.built.type_of(object_id))
            if not applies(action, cls):
                return self._event(action, False, f"{action} cannot apply to a {cls.name}", object_id)
            dist = self.distances()[self.built.instance_index(object_id)]
            if dist > self.config.visibility_distance:
                return self._event(action, False, f"{object_id} is too far away ({dist:.2f} m)", object_id)
        door = object_id in self._doors
        if (door and action == "CloseObject" and self.states[object_id].isOpen
                and self.pose.cell in closed_door_cells(self.open_grid, self.spec, object_id)):
            return self._event(action, False, f"{object_id} cannot close: the agent stands in its way", object_id)
        ok, err = effects.apply(self, action, object_id) if self._arm is None else self._arm.apply(action, object_id)
        if door and ok:  # a door that opened or closed changes where the agent can stand
            self._refresh_grid()
        self.state_changed()
        return self._event(action, ok, err, object_id)

    # --- the state, as the effects change it -------------------------------------------------
    @property
    def robot(self):
        """Arm mode's robot (:class:`moca_sim.sim.arm_mode.ArmMode`: its controller ``arm``, its ``ik``);
        None in abstract mode."""
        return self._arm

    @property
    def held(self) -> str | None:
        """The objectId in the hand, or None."""
        return self._held

    @property
    def riders(self) -> Mapping[str, tuple[np.ndarray, np.ndarray]]:
        """What rides in the held receptacle: objectId -> (position, quaternion) relative to it."""
        return MappingProxyType(self._riders)

    def grasp(self, object_id: str, riders: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Record ``object_id`` as held, with what rides in it (the effects move the bodies)."""
        if self._held is not None:
            raise MocaSimError(f"the hand already holds {self._held}")
        self._held, self._riders = object_id, dict(riders)
        self.state_changed()

    def release(self) -> tuple[str | None, dict[str, tuple[np.ndarray, np.ndarray]]]:
        """Empty the hand; return what it held and what rode in it."""
        held, riders = self._held, self._riders
        self._held, self._riders = None, {}
        self.state_changed()
        return held, riders

    def state_changed(self) -> None:
        """Drop what was derived from the state (frames, distances, metadata): the world moved."""
        self._cache = {}

    def cached(self, key: str, compute: Callable[[], Any]) -> Any:
        """``compute()``, kept until the state changes (for what several queries of one state share)."""
        if key not in self._cache:
            self._cache[key] = compute()
        return self._cache[key]

    def contact_masks(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """``object_id``'s geoms' own contype and conaffinity, as built (kept while it is held)."""
        if object_id not in self._collision:
            model, built = self.built.model, self.built
            geoms = np.flatnonzero(built.geom_instance == built.instance_index(object_id))
            self._collision[object_id] = (model.geom_contype[geoms].copy(), model.geom_conaffinity[geoms].copy())
        return self._collision[object_id]

    # --- helpers ---------------------------------------------------------------------------
    def _held_index(self) -> int | None:
        return None if self.held is None else self.built.instance_index(self.held)

    def instance_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """World-axis bounding boxes (low, high corners) of every instance in the current state
        (:func:`moca_sim.sim.metadata.instance_boxes`, computed once per state)."""
        from moca_sim.sim.metadata import instance_boxes

        return self.cached("boxes", lambda: instance_boxes(self))

    def distances(self) -> np.ndarray:
        """Distance from the agent to the nearest point of each instance's bounding box (metres).

        Measured from the agent's body, the vertical line from the floor up to the camera, so
        that what lies low in a cabinet is as near as it is across the floor (the agent reaches
        down; it does not have to bring its eyes within reach).
        """
        def compute() -> np.ndarray:
            lo, hi = self.instance_boxes()
            x, y = self.pose.position
            dx = np.maximum(0.0, np.maximum(lo[:, 0] - x, x - hi[:, 0]))
            dy = np.maximum(0.0, np.maximum(lo[:, 1] - y, y - hi[:, 1]))
            dz = np.maximum(0.0, np.maximum(lo[:, 2] - self.config.eye_height, -hi[:, 2]))
            return np.sqrt(dx * dx + dy * dy + dz * dz)

        return self.cached("distances", compute)

    def _event(self, action: str, ok: bool, err: str, target: str | None = None) -> Event:
        return Event(self.rgb() if self._frames else None, action, ok, err, self.pose, target)

    @contextmanager
    def without_frames(self):
        """Steps inside this block return no RGB frame (for experts that plan on masks and
        metadata: a frame costs a render). ``rgb()`` still renders on request."""
        before, self._frames = self._frames, False
        try:
            yield self
        finally:
            self._frames = before


def _with_robot(add_robot: Callable[[mujoco.MjSpec], None]) -> Callable[[mujoco.MjSpec], None]:
    """Arm mode's ``extend`` hook: the agent's body and the robot."""
    def extend(mj: mujoco.MjSpec) -> None:
        _add_agent_body(mj)
        add_robot(mj)

    return extend


def _add_agent_body(mj: mujoco.MjSpec) -> None:
    """The agent's body: a mocap cylinder that collides only while a move is being checked."""
    body = mj.worldbody.add_body(name=AGENT_BODY, mocap=True, pos=[0.0, 0.0, 0.0])
    body.add_geom(name=f"{AGENT_BODY}/body", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[AGENT_RADIUS, 0.8, 0.0],
                  pos=[0.0, 0.0, 0.9], contype=0, conaffinity=0, group=4, rgba=[0, 0, 0, 0])
