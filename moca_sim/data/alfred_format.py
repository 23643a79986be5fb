"""The one reader of trajectory files in ALFRED's ``traj_data.json`` format (real ALFRED files and moca_sim's).

:func:`read_traj` reads a file and checks it as it parses it into a :class:`Trajectory`: the
language, the frames' names, the task, the high-level plan, the low-level actions with their
run-length masks (checked against the frame size) and what moca_sim records of the scene. A file
that cannot be read, is not JSON (a truncated write, say), lacks a field or holds a value of the
wrong kind raises :class:`TrajectoryFileError`, naming the file, the field and the value.
:func:`read_answers` finds a trial's expert plan, which a test split keeps apart under ``answers/``.

A test split's trial holds only what an agent may see (``images``, ``scene``, ``task_id``,
``turk_annotations``, ``moca_sim``): its :attr:`Trajectory.plan` and :attr:`Trajectory.task` are None.
"""

from __future__ import annotations

import json
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from moca_sim.sim.rle import check_runs, decode_mask
from moca_sim.errors import InvalidValueError, MocaSimError
from moca_sim.scene.builder import MAX_FRAME
from moca_sim.sim.actions import INTERACTION, STOP, canonical_action
from moca_sim.sim.agent import HORIZON_MAX, HORIZON_MIN, HORIZON_STEP, AgentPose
from moca_sim.tasks.alfred import TASK_TYPES
from moca_sim.tasks.types import Task

#: ALFRED's frame size (height, width), for files that do not record theirs.
FRAME = (300, 300)
#: How errors name the JSON kinds a value must have.
_KIND_NAMES = {dict: "an object", list: "a list", str: "a string", int: "an integer", bool: "true or false"}
#: ALFRED's last high-level action, which does nothing (and names no object).
NO_OP = "NoOp"
#: The agent's rotations in degrees; a GotoLocation's ``loc|i|j|r|h`` holds r = rotation / 90.
ROTATIONS = (0, 90, 180, 270)


class TrajectoryFileError(InvalidValueError):
    """A ``traj_data.json`` that cannot be read or does not hold what the format says; ``field`` is the
    dotted path of the bad value (empty when the file as a whole is bad)."""

    def __init__(self, path: Path, field: str, problem: str):
        self.path, self.field = path, field
        super().__init__(f"{path}: {field}: {problem}" if field else f"{path}: {problem}")


@dataclass(frozen=True)
class Annotation:
    """One annotator's language: the goal (``task_desc``) and one instruction per subgoal."""

    task_desc: str
    high_descs: tuple[str, ...]


@dataclass(frozen=True)
class Image:
    """One ``images`` entry: frame ``image_name`` in ``raw_images/``, seen before low action ``low_idx``."""

    low_idx: int
    high_idx: int
    image_name: str


@dataclass(frozen=True)
class HighAction:
    """One subgoal of ``plan.high_pddl``: its action (``GotoLocation``, ``PickupObject``, ...), the
    objectIds of its planner action, and for a GotoLocation the pose it ends at. Every subgoal but
    a GotoLocation and ALFRED's closing ``NoOp`` has an ``object_id``; a PutObject a ``receptacle_id``."""

    action: str
    object_id: str | None = None
    receptacle_id: str | None = None
    location: AgentPose | None = None


@dataclass(frozen=True)
class LowAction:
    """One low-level step: the canonical action, its subgoal, its objectIds and its mask runs (None for navigation)."""

    action: str
    high_idx: int
    object_id: str | None
    receptacle_id: str | None
    mask_runs: list | None

    @property
    def target(self) -> str | None:
        """The instance the mask selects: the receptacle of a ``PutObject``, else the object."""
        return self.receptacle_id or self.object_id

    def mask(self, shape: tuple[int, int]) -> np.ndarray | None:
        """The interaction mask for frames of ``shape`` (height, width); None for navigation."""
        return None if self.mask_runs is None else decode_mask(self.mask_runs, shape)


@dataclass(frozen=True)
class Plan:
    """The expert's demonstration: subgoals, and low actions grouped by subgoal in order."""

    high_pddl: tuple[HighAction, ...]
    low_actions: tuple[LowAction, ...]


@dataclass(frozen=True)
class RecordedScene:
    """What moca_sim records of a trial's scene besides ALFRED's keys: the SceneSpec as parsed JSON
    (:func:`moca_sim.data.trajectory.load_episode` checks it against its hash), the agent's start
    and the episode's seed."""

    spec: dict
    spec_hash: str
    start: AgentPose
    random_seed: int


@dataclass(frozen=True)
class Trajectory:
    """A checked ``traj_data.json``. ``task`` is its ``task_type`` and ``pddl_params``; ``frame_size``
    (height, width) is moca_sim's record of it, else ALFRED's 300×300; ``interaction_mode`` is how its
    interactions were executed (``moca_sim.interaction_mode``: ``"arm"`` for a dataset generated in arm
    mode, else ``"abstract"``); ``object_ids`` index instance masks (empty in ALFRED's files);
    ``recorded`` is None for a file not written by moca_sim."""

    path: Path
    task_id: str
    annotations: tuple[Annotation, ...]
    images: tuple[Image, ...]
    frame_size: tuple[int, int]
    floor_plan: str
    object_ids: tuple[str, ...]
    recorded: RecordedScene | None
    task: Task | None
    plan: Plan | None
    interaction_mode: str = "abstract"

    @property
    def subgoals(self) -> list[str]:
        """The high-level actions (``GotoLocation``, ``PickupObject``, ...), in order (none without a plan)."""
        return [h.action for h in self.plan.high_pddl] if self.plan else []

    def expert(self) -> Plan:
        """The plan; a test split's trial, which has none, is an error naming the file."""
        if self.plan is None:
            raise TrajectoryFileError(self.path, "plan", "is missing: a test split's trial carries no expert actions "
                                      "(they are kept under answers/)")
        return self.plan


def read_traj(path: str | Path) -> Trajectory:
    """Read and check one ``traj_data.json`` (see the module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryFileError(path, "", f"cannot be read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise TrajectoryFileError(path, "", f"is not valid JSON (truncated or corrupt?): {exc}") from None
    return parse_traj(data, path)


def parse_traj(data: object, path: str | Path = "traj_data.json") -> Trajectory:
    """A :class:`Trajectory` from a parsed ``traj_data.json``; ``path`` names it in errors."""
    return _Reader(Path(path)).trajectory(data)


def read_answers(traj: Trajectory, data: str | Path | None, split: str) -> Trajectory:
    """The trajectory with the expert plan of a trial of ``split`` of dataset ``data``: ``traj`` itself,
    or for a test split's trial (no plan) its answers, ``<data>/answers/<split>/<trial folder>/``."""
    if traj.plan is not None:
        return traj
    if data is None:
        raise InvalidValueError(f"{traj.path} is a test-split trial: its answers are found from the dataset folder")
    answers = Path(data) / "answers" / split / traj.path.parent.name / "traj_data.json"
    if not answers.is_file():
        raise InvalidValueError(f"{traj.path.parent} is a test-split trial and {answers} (its answers) is missing")
    found = read_traj(answers)
    found.expert()
    return found


class _Reader:
    """Checks the values of one file as it parses them; every error names ``path`` and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, problem: str) -> TrajectoryFileError:
        return TrajectoryFileError(self.path, field, problem)

    def get(self, node: dict, field: str, kind: type | tuple[type, ...], optional: bool = False):
        """``node[key]`` (``key``: the last part of dotted ``field``) if it is of ``kind``; None if
        absent (or null) and ``optional``."""
        key = field.rsplit(".", 1)[-1]
        if optional and node.get(key) is None:
            return None
        if key not in node:
            raise self.fail(field, "is missing")
        return self.of(node[key], field, kind)

    def of(self, value: object, field: str, kind: type | tuple[type, ...]):
        """``value`` if it is of ``kind`` (a bool is no int), else an error naming ``field``."""
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            names = " or ".join(_KIND_NAMES[k] for k in kinds)
            raise self.fail(field, f"must be {names}, got {value!r:.80}")
        return value

    def index(self, node: dict, field: str) -> int:
        value = self.get(node, field, int)
        if value < 0:
            raise self.fail(field, f"must be a non-negative integer, got {value}")
        return value

    def trajectory(self, data: object) -> Trajectory:
        data = self.of(data, "<document>", dict)
        scene = self.get(data, "scene", dict)
        meta = self.get(data, "moca_sim", dict, optional=True) or {}
        frame_size = self.frame_size(meta) if "frame_size" in meta else FRAME
        plan = self.get(data, "plan", dict, optional=True)
        anns = self.get(self.get(data, "turk_annotations", dict), "turk_annotations.anns", list)
        images = self.get(data, "images", list, optional=True) or []
        return Trajectory(
            path=self.path,
            task_id=self.get(data, "task_id", str),
            annotations=tuple(self.annotation(a, f"turk_annotations.anns[{k}]") for k, a in enumerate(anns)),
            images=tuple(self.image(im, f"images[{k}]") for k, im in enumerate(images)),
            frame_size=frame_size,
            floor_plan=self.get(scene, "scene.floor_plan", str),
            object_ids=tuple(self.strings(self.get(scene, "scene.object_ids", list, optional=True) or [],
                                          "scene.object_ids")),
            recorded=self.recorded(scene) if "spec" in scene else None,
            task=self.task(data, required=plan is not None),
            plan=None if plan is None else self.plan(plan, frame_size),
            interaction_mode=self.interaction_mode(meta),
        )

    def interaction_mode(self, meta: dict) -> str:
        from moca_sim.sim.simulator import INTERACTION_MODES

        mode = self.get(meta, "moca_sim.interaction_mode", str, optional=True) or "abstract"
        if mode not in INTERACTION_MODES:
            raise self.fail("moca_sim.interaction_mode",
                            f"must be one of {', '.join(INTERACTION_MODES)}, got {mode!r:.40}")
        return mode

    def task(self, data: dict, required: bool) -> Task | None:
        """The task of ``task_type`` and ``pddl_params`` (a file with a plan must have both)."""
        task_type = self.get(data, "task_type", str, optional=not required)
        params = self.get(data, "pddl_params", dict, optional=not required)
        if task_type is None and params is None:
            return None
        if task_type is None or params is None:
            raise self.fail("task_type" if task_type is None else "pddl_params", "is missing (the other is there)")
        if task_type not in TASK_TYPES:
            raise self.fail("task_type", f"unknown task type {task_type!r}; valid task types: {', '.join(TASK_TYPES)}")
        kinds = {k: v for k, v in typing.get_type_hints(Task).items() if k != "task_type"}
        for key, value in params.items():
            if key not in kinds:
                raise self.fail(f"pddl_params.{key}", f"is not one of ALFRED's pddl_params: {', '.join(kinds)}")
            self.of(value, f"pddl_params.{key}", kinds[key])
        self.get(params, "pddl_params.object_target", str)
        return Task(task_type, **params)

    def strings(self, values: list, field: str) -> list[str]:
        return [self.of(v, f"{field}[{k}]", str) for k, v in enumerate(values)]

    def frame_size(self, meta: dict) -> tuple[int, int]:
        size = self.get(meta, "moca_sim.frame_size", list)
        if len(size) != 2 or not all(type(v) is int and 1 <= v <= MAX_FRAME for v in size):
            raise self.fail("moca_sim.frame_size",
                            f"must be [height, width] in pixels, each 1..{MAX_FRAME}, got {size!r:.80}")
        return size[0], size[1]

    def annotation(self, ann: object, field: str) -> Annotation:
        ann = self.of(ann, field, dict)
        descs = self.strings(self.get(ann, f"{field}.high_descs", list), f"{field}.high_descs")
        return Annotation(self.get(ann, f"{field}.task_desc", str), tuple(descs))

    def image(self, image: object, field: str) -> Image:
        image = self.of(image, field, dict)
        name = self.get(image, f"{field}.image_name", str)
        if not name or Path(name).name != name:
            raise self.fail(f"{field}.image_name", f"must be a file name in raw_images/, got {name!r}")
        return Image(self.index(image, f"{field}.low_idx"), self.index(image, f"{field}.high_idx"), name)

    def pose(self, cell: object, rotation: object, horizon: object, field: str) -> AgentPose:
        """An agent pose, checked: a grid cell, one of :data:`ROTATIONS` and a reachable horizon."""
        ok_cell = isinstance(cell, list) and len(cell) == 2 and all(type(v) is int for v in cell)
        if not ok_cell or rotation not in ROTATIONS or type(rotation) is not int or type(horizon) is not int \
                or not HORIZON_MIN <= horizon <= HORIZON_MAX or horizon % HORIZON_STEP:
            raise self.fail(field, f"must be a grid cell [i, j], a rotation in {list(ROTATIONS)} and a horizon in "
                            f"{HORIZON_MIN}..{HORIZON_MAX} by {HORIZON_STEP}; got cell {cell!r:.40}, rotation "
                            f"{rotation!r:.20}, horizon {horizon!r:.20}")
        return AgentPose((cell[0], cell[1]), rotation, horizon)

    def recorded(self, scene: dict) -> RecordedScene:
        init = self.get(scene, "scene.init_action", dict)
        start = self.pose(init.get("cell"), init.get("rotation"), init.get("horizon"), "scene.init_action")
        seed = self.get(scene, "scene.random_seed", int)
        return RecordedScene(self.get(scene, "scene.spec", dict), self.get(scene, "scene.spec_hash", str), start, seed)

    def plan(self, plan: dict, frame_size: tuple[int, int]) -> Plan:
        high = self.get(plan, "plan.high_pddl", list)
        subgoals = tuple(self.high_action(h, k, f"plan.high_pddl[{k}]") for k, h in enumerate(high))
        low, last = [], 0
        for k, step in enumerate(self.get(plan, "plan.low_actions", list)):
            action = self.low_action(step, f"plan.low_actions[{k}]", frame_size)
            if not last <= action.high_idx < len(subgoals):
                raise self.fail(f"plan.low_actions[{k}].high_idx", f"{action.high_idx} is not a subgoal at or after "
                                f"the previous step's ({last}) of the {len(subgoals)} in plan.high_pddl")
            last = action.high_idx
            low.append(action)
        return Plan(subgoals, tuple(low))

    def high_action(self, high: object, k: int, field: str) -> HighAction:
        high = self.of(high, field, dict)
        if self.index(high, f"{field}.high_idx") != k:
            raise self.fail(f"{field}.high_idx", f"must be its position {k}, got {high['high_idx']}")
        action = self.get(self.get(high, f"{field}.discrete_action", dict), f"{field}.discrete_action.action", str)
        planner = self.get(high, f"{field}.planner_action", dict, optional=True) or {}
        where = f"{field}.planner_action"
        location = self.get(planner, f"{where}.location", str, optional=action != "GotoLocation")
        object_id = self.get(planner, f"{where}.objectId", str, optional=action in ("GotoLocation", NO_OP))
        receptacle_id = self.get(planner, f"{where}.receptacleObjectId", str, optional=action != "PutObject")
        return HighAction(action, object_id, receptacle_id,
                          None if location is None else self.location(location, f"{where}.location"))

    def location(self, text: str, field: str) -> AgentPose:
        """ALFRED's ``loc|i|j|r|h``: cell (i, j), rotation r × 90 degrees, horizon h."""
        parts = text.split("|")
        try:
            i, j, r, h = (int(v) for v in parts[1:])
        except ValueError:
            raise self.fail(field, f"must be 'loc|i|j|r|h' with integers, got {text!r:.80}") from None
        if parts[0] != "loc":
            raise self.fail(field, f"must be 'loc|i|j|r|h' with integers, got {text!r:.80}")
        return self.pose([i, j], r * 90, h, field)

    def low_action(self, step: object, field: str, frame_size: tuple[int, int]) -> LowAction:
        step = self.of(step, field, dict)
        api = self.get(step, f"{field}.api_action", dict)
        disc = self.get(step, f"{field}.discrete_action", dict)
        action = self.action(self.get(disc, f"{field}.discrete_action.action", str), f"{field}.discrete_action.action")
        api_action = self.action(self.get(api, f"{field}.api_action.action", str), f"{field}.api_action.action")
        if api_action != action:
            raise self.fail(f"{field}.api_action.action",
                            f"{api['action']!r} is not the discrete action {disc['action']!r}")
        args = self.get(disc, f"{field}.discrete_action.args", (dict, list), optional=True) or {}
        runs = args.get("mask") if isinstance(args, dict) else None
        where = f"{field}.discrete_action.args.mask"
        if action in INTERACTION and runs is None:
            raise self.fail(where, f"is missing: {action} is an interaction and needs a mask")
        if action not in INTERACTION and runs is not None:
            raise self.fail(where, f"must be absent: {action} is a navigation action and takes no mask")
        if runs is not None:
            try:
                check_runs(runs, frame_size)
            except MocaSimError as exc:
                raise self.fail(where, str(exc)) from None
        low = LowAction(action, self.index(step, f"{field}.high_idx"),
                        self.get(api, f"{field}.api_action.objectId", str, optional=True),
                        self.get(api, f"{field}.api_action.receptacleObjectId", str, optional=True), runs)
        if action in INTERACTION and low.target is None:
            key = "receptacleObjectId" if action == "PutObject" else "objectId"
            raise self.fail(f"{field}.api_action.{key}", f"is missing: {action} needs the objectId it acts on")
        return low

    def action(self, name: str, field: str) -> str:
        try:
            action = canonical_action(name)
        except MocaSimError as exc:
            raise self.fail(field, str(exc)) from None
        if action == STOP:
            raise self.fail(field, f"{name!r}: a recorded plan ends without a Stop action")
        return action
