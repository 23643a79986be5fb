"""One trial on disk: an expert demonstration written in ALFRED's ``traj_data.json`` format, and back.

:func:`record_trial` replays a demonstration in a fresh simulator from its actions and masks
alone — the check that it reaches its goal — while it renders the frames, and returns
everything a trial folder holds. :func:`write_trial` writes that folder (to a temporary name,
then renamed, so a half-written trial never appears). :func:`load_episode` rebuilds the episode of
a trial read by :func:`moca_sim.data.alfred_format.read_traj`, and :func:`replay_trial` replays a
trial from its file alone.

A trial folder (ALFRED's layout)::

    traj_data.json             images, pddl_params, plan.high_pddl, plan.low_actions, scene, task_id,
                               task_type, turk_annotations, and a ``moca_sim`` block
    raw_images/000000000.jpg   frame k: the observation before low action k; the last, after all of them
    depth_images/*.png         optional: uint16 depth in millimetres
    instance_masks/*.png       optional: uint16, 0 = nothing, k + 1 = ``scene.object_ids[k]``

``scene`` carries the SceneSpec itself and its hash, so a trajectory rebuilds exactly.
"""

from __future__ import annotations

from contextlib import nullcontext

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from moca_sim.catalog import get_class
from moca_sim.data.alfred_format import Trajectory, TrajectoryFileError, read_traj
from moca_sim.sim.rle import decode_mask, mask_bbox
from moca_sim.errors import MocaSimError
from moca_sim.expert.planner import Demonstration
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import ALFRED_NAMES
from moca_sim.sim.agent import STEP, AgentPose
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.sim.slicing import class_of, whole_of
from moca_sim.tasks.episode import Episode
from moca_sim.tasks.goals import GoalProgress, goal_conditions
from moca_sim.tasks.types import Task

FORMAT_VERSION = 1
#: The keys of a test split's ``traj_data.json``: only what an agent may see.
AGENT_VISIBLE = ("images", "scene", "task_id", "turk_annotations", "moca_sim")


class ReplayError(MocaSimError, RuntimeError):
    """A demonstration that does not replay to its goal from its actions and masks."""


@dataclass
class Trial:
    """A rendered trial, ready to be written: its ``traj_data.json`` and its frames."""

    traj: dict
    rgb: list[np.ndarray]
    depth: list[np.ndarray] = field(default_factory=list)
    instances: list[np.ndarray] = field(default_factory=list)


def class_word(object_id: str) -> str:
    """ALFRED's lower-case argument for an instance (``"countertop"``; a slice: ``"applesliced"``)."""
    return class_of(object_id).lower()


def _thor_position(x: float, y: float, z: float) -> dict:
    """AI2-THOR's axes (y up) from moca_sim's (z up)."""
    return {"x": round(float(x), 4), "y": round(float(z), 4), "z": round(float(y), 4)}


def _scene_block(episode: Episode, sim: Simulator, start: AgentPose) -> dict:
    spec = episode.spec
    x, y = start.position
    return {
        "floor_plan": spec.scene_id,
        "scene_num": spec.seed,
        "room_type": spec.room_type,
        "style_split": spec.style_split,
        "random_seed": episode.start_seed,
        "dirty_and_empty": False,
        "init_action": {"action": "TeleportFull", **_thor_position(x, y, sim.config.eye_height),
                        "rotation": start.rotation, "horizon": start.horizon, "rotateOnTeleport": True,
                        "cell": list(start.cell)},
        "object_poses": [{"objectName": o.object_id, "position": _thor_position(*o.pos),
                          "rotation": {"x": 0.0, "y": o.yaw, "z": 0.0}} for o in spec.objects],
        "object_toggles": [{"objectType": o.object_type, "objectId": o.object_id, "isOn": bool(o.state["isToggled"])}
                           for o in spec.instances if "isToggled" in o.state],
        "object_ids": list(sim.built.object_ids),
        "spec_hash": spec.hash(),
        "spec": json.loads(spec.to_json()),
    }


def _coordinate(spec: SceneSpec, object_id: str) -> list:
    """ALFRED's ``coordinateObjectId``: the class and where the instance (or, for a slice, its
    whole object) started, as [x, x, z, z, y, y] in AI2-THOR's axes."""
    p = _thor_position(*spec.instance(whole_of(object_id) or object_id).pos)
    name = class_of(object_id)
    return [name, [p["x"], p["x"], p["z"], p["z"], p["y"], p["y"]]]


def _high_pddl(demo: Demonstration, goto_poses: dict[int, AgentPose], spec: SceneSpec) -> list[dict]:
    out = []
    for k, sub in enumerate(demo.subgoals):
        args = [class_word(sub.object_id)] + ([class_word(sub.receptacle_id)] if sub.receptacle_id else [])
        planner = {"action": sub.action, "objectId": sub.object_id}
        if sub.receptacle_id:
            planner["receptacleObjectId"] = sub.receptacle_id
        if sub.action == "GotoLocation":
            p = goto_poses[k]
            planner["location"] = f"loc|{p.cell[0]}|{p.cell[1]}|{p.rotation // 90}|{p.horizon}"
        else:
            holder = sub.receptacle_id or spec.instance(whole_of(sub.object_id) or sub.object_id).parent
            planner.update(coordinateObjectId=_coordinate(spec, sub.object_id), forceVisible=True)
            if holder:
                planner["coordinateReceptacleObjectId"] = _coordinate(spec, holder)
        out.append({"discrete_action": {"action": sub.action, "args": args}, "high_idx": k, "planner_action": planner})
    return out


def record_trial(episode: Episode, demo: Demonstration, annotations: list[dict], task_id: str, meta: dict,
                 config: SimConfig | None = None, depth: bool = False, instances: bool = False,
                 sim: Simulator | None = None) -> Trial:
    """Replay ``demo`` from its actions and masks alone, rendering every frame: in ``sim`` (reset to
    the demonstration's start, ``config`` then being its own) or else in a simulator of its own.

    Raises :class:`ReplayError` if a step fails or the goal is not reached at the end: such a
    demonstration is never written.
    """
    config = sim.config if sim is not None else config or SimConfig()
    rgb, depths, segs, low, images = [], [], [], [], []
    goto_poses: dict[int, AgentPose] = {}
    with Simulator(config) if sim is None else nullcontext(sim) as sim:
        ev = sim.reset(episode.spec, pose=demo.start)
        shape = (config.height, config.width)

        def grab(low_idx: int, high_idx: int) -> None:
            images.append({"high_idx": high_idx, "low_idx": low_idx, "image_name": f"{low_idx:09d}.jpg"})
            rgb.append(ev.rgb.copy())
            if depth:
                depths.append(sim.depth().copy())
            if instances:
                segs.append(sim.instance_segmentation().copy())

        for k, step in enumerate(demo.steps):
            grab(k, step.high_idx)
            mask = None if step.mask_runs is None else decode_mask(step.mask_runs, shape)
            held = sim.held
            ev = sim.step(step.action, mask=mask)
            if not ev.last_action_success:
                raise ReplayError(f"{task_id}: replay step {k} {step.action} failed: {ev.error_message}")
            if step.mask_runs is None:
                api = {"action": step.action, "forceAction": True,
                       **({"moveMagnitude": STEP} if step.action == "MoveAhead" else {})}
                low.append({"api_action": api, "discrete_action": {"action": ALFRED_NAMES[step.action], "args": {}},
                            "high_idx": step.high_idx})
                if demo.subgoals[step.high_idx].action == "GotoLocation":
                    goto_poses[step.high_idx] = sim.pose
                continue
            api = {"action": step.action, "objectId": ev.target}
            if step.action == "PutObject":
                api = {"action": step.action, "objectId": held, "receptacleObjectId": ev.target, "forceAction": True,
                       "placeStationary": True}
            ys, xs = np.nonzero(mask)
            low.append({"api_action": api, "discrete_action": {"action": step.action, "args": {
                "bbox": mask_bbox(mask), "mask": step.mask_runs, "point": [int(xs.mean()), int(ys.mean())]}},
                "high_idx": step.high_idx})
        grab(len(demo.steps), demo.steps[-1].high_idx if demo.steps else 0)
        progress = goal_conditions(episode.task, sim.metadata())
        if not progress.goal_satisfied:
            raise ReplayError(f"{task_id}: the replay ends with {progress.satisfied} of {progress.total} "
                              "goal conditions")
        scene = _scene_block(episode, sim, demo.start)
    for k in range(len(demo.subgoals)):  # a GotoLocation with no move at all ends where it began
        if demo.subgoals[k].action == "GotoLocation" and k not in goto_poses:
            goto_poses[k] = _pose_before(demo, k)
    traj = {
        "images": images,
        "pddl_params": episode.task.pddl_params(),
        "plan": {"high_pddl": _high_pddl(demo, goto_poses, episode.spec), "low_actions": low},
        "scene": scene,
        "task_id": task_id,
        "task_type": episode.task.task_type,
        "turk_annotations": {"anns": annotations},
        "moca_sim": {"format_version": FORMAT_VERSION, "frame_size": [config.height, config.width],
                     "goal_conditions": [progress.satisfied, progress.total], **meta},
    }
    return Trial(traj, rgb, depths, segs)


def _pose_before(demo: Demonstration, k: int) -> AgentPose:
    """The agent's pose when subgoal ``k`` begins, from the navigation actions before it."""
    pose = demo.start
    for step in demo.steps:
        if step.high_idx >= k:
            break
        pose = pose.after(step.action)
    return pose


def task_folder(task: Task, scene_id: str) -> str:
    """ALFRED's task folder name: ``<task_type>-<Object>-<Mrecep>-<Parent>-<scene>``."""
    obj = get_class(task.object_target).sliced_form if task.object_sliced else task.object_target
    parent = task.parent_target or task.toggle_target or "None"
    return f"{task.task_type}-{obj}-{task.mrecep_target or 'None'}-{parent}-{scene_id}"


def write_trial(trial: Trial, folder: Path, agent_view: bool = False, frames: bool = True) -> None:
    """Write a trial folder atomically: into ``<folder>.partial``, then renamed to ``folder``.

    ``agent_view`` writes a test split's trial: only the keys an agent may see, and no frames;
    ``frames=False`` writes the whole ``traj_data.json`` alone (a test split's answers).
    """
    folder = Path(folder)
    partial = folder.with_name(folder.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    traj = {k: v for k, v in trial.traj.items() if k in AGENT_VISIBLE} if agent_view else trial.traj
    if agent_view:
        traj = {**traj, "images": []}
    (partial / "traj_data.json").write_text(json.dumps(traj, indent=1, sort_keys=True))
    if frames and not agent_view:
        _write_frames(partial, trial)
    shutil.rmtree(folder, ignore_errors=True)
    partial.rename(folder)


def _write_frames(folder: Path, trial: Trial) -> None:
    names = [im["image_name"] for im in trial.traj["images"]]
    (folder / "raw_images").mkdir()
    for name, frame in zip(names, trial.rgb, strict=True):
        cv2.imwrite(str(folder / "raw_images" / name), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR),
                    [cv2.IMWRITE_JPEG_QUALITY, 90])
    if trial.depth:
        (folder / "depth_images").mkdir()
        for name, d in zip(names, trial.depth, strict=True):
            mm = np.clip(np.nan_to_num(d) * 1000.0, 0, 65535).astype(np.uint16)
            cv2.imwrite(str(folder / "depth_images" / name.replace(".jpg", ".png")), mm)
    if trial.instances:
        (folder / "instance_masks").mkdir()
        for name, seg in zip(names, trial.instances, strict=True):
            cv2.imwrite(str(folder / "instance_masks" / name.replace(".jpg", ".png")), (seg + 1).astype(np.uint16))


def load_episode(traj: Trajectory) -> tuple[Episode, AgentPose]:
    """The episode a trajectory was recorded in, and the agent's start pose.

    The SceneSpec is checked against the recorded hash, so a file edited by hand or written by
    an incompatible version is refused rather than replayed in a different room.
    """
    if traj.recorded is None:
        raise TrajectoryFileError(traj.path, "scene.spec", "is missing: this trajectory was not written by moca_sim")
    try:
        spec = SceneSpec.from_data(traj.recorded.spec)
    except MocaSimError as exc:
        raise TrajectoryFileError(traj.path, "scene.spec", str(exc)) from None
    if spec.hash() != traj.recorded.spec_hash:
        raise TrajectoryFileError(traj.path, "scene.spec_hash", f"{traj.recorded.spec_hash!r:.20} is not the hash of "
                                  "scene.spec: the file was edited or written by another moca_sim version")
    if traj.task is not None:
        try:
            traj.task.check(spec.room_type)
        except MocaSimError as exc:
            raise TrajectoryFileError(traj.path, "pddl_params", str(exc)) from None
    return Episode(traj.task, spec, traj.recorded.random_seed), traj.recorded.start


def replay_config(traj: Trajectory) -> SimConfig:
    """The simulator a trajectory replays in: its frame size and its interaction mode (arm or abstract)."""
    h, w = traj.frame_size
    return SimConfig(width=w, height=h, interaction_mode=traj.interaction_mode)


def replay_trial(folder: str | Path, config: SimConfig | None = None) -> GoalProgress:
    """Replay a written trial from its ``traj_data.json`` alone (actions and masks), in the simulator it was
    recorded in (:func:`replay_config`) unless ``config`` says otherwise; the goal progress reached."""
    traj = read_traj(Path(folder) / "traj_data.json")
    plan = traj.expert()
    episode, start = load_episode(traj)
    config = config or replay_config(traj)
    with Simulator(config) as sim:
        sim.reset(episode.spec, pose=start)
        for k, step in enumerate(plan.low_actions):
            ev = sim.step(step.action, mask=step.mask(traj.frame_size))
            if not ev.last_action_success:
                raise ReplayError(f"{folder}: step {k} {step.action} failed: {ev.error_message}")
        return goal_conditions(episode.task, sim.metadata())
