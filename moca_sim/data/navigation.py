"""Navigation datasets: R2R/CVDN-like episode records in houses (or single rooms), generated resumably.

``moca-sim generate --task-family navigation`` (:func:`generate_navigation_dataset`) writes one folder per
episode, ``<out>/<split>/nav_<split>_<index>/episode.json`` (plus ``rgb/`` with ``--frames``), and each
scene once, ``<out>/scenes/<scene_id>.json`` (a 4-room house's SceneSpec is about 110 kB: the records name
it and carry its hash instead of a copy). It runs on the machinery ALFRED's datasets use
(:func:`moca_sim.data.generate.run_generation`: ``progress.jsonl``, ``generation.json``, the local or Ray
workers of :func:`moca_sim.jobs.run_jobs`), so a run that is interrupted resumes to the same files.

Episode ``index`` of a split is a pure function of (split, index) and the dataset's
:class:`NavigationOptions` (:func:`navigation_seeds`): the task types take turns (object and region goals
in houses; object goals in single rooms, which have one region), the scene cycles through the split's
scene seeds (:data:`moca_sim.data.splits.SCENE_SEEDS`: the seen splits share train's houses, the unseen
ones have houses of their own, in the unseen style), and the episode seed is distinct for every
(split, index). An episode is sampled (:func:`~moca_sim.tasks.navigation.sample_navigation_episode`),
its reference path walked in the simulator from the start pose (every move must succeed and end on a
goal cell, else the draw is discarded and the next one tried), worded in the three styles (R2R-like
route instructions, REVERIE-like goal descriptions, a CVDN-like hint and dialog from the oracle) and
written. Test splits keep the answers apart as ALFRED's do: ``<split>/<id>/episode.json`` holds what an
agent may see (:data:`AGENT_VISIBLE`), ``answers/<split>/<id>/episode.json`` the whole record.

Readers: :func:`episode_dirs`, :func:`read_navigation_record`, :func:`navigation_records` (a split's
whole records, the answers for a test split), :func:`record_episode` (a record's
:class:`~moca_sim.tasks.navigation.NavigationEpisode`) and :func:`record_scene` (its SceneSpec, checked
against the hash); ``moca_sim.data.datasets.NavigationDataset`` serves them to torch.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections import Counter, defaultdict
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

from moca_sim.catalog import ROOM_TYPES
from moca_sim.data.generate import DatasetKind, run_generation, summarize
from moca_sim.data.splits import SCENE_SEEDS, SPLITS, TEST_SPLITS, check_scene_seeds, check_split, is_unseen
from moca_sim.errors import InvalidValueError

#: The format tag of every record.
FORMAT = "moca_sim.navigation/1"
#: An episode folder's record.
EPISODE_FILE = "episode.json"
#: How many episode seeds one index draws before it is recorded as failed.
MAX_DRAWS = 6
#: How many instructions of each style (R2R's three per path).
INSTRUCTIONS = 3
#: The keys of a test split's record, what an agent may see: the scene, the start, the language. The path,
#: the goal, its distance and what the instructions name are answers (``answers/<split>/``).
AGENT_VISIBLE = ("format", "id", "split", "index", "path_id", "scan", "scene", "start", "heading", "instructions",
                 "goal_descriptions", "target", "hint", "dialog_history", "frames")
#: Keys every whole record has (a test split's agent view has :data:`AGENT_VISIBLE`).
RECORD_KEYS = AGENT_VISIBLE + ("episode_id", "task_type", "seed", "grid_step", "distance", "path",
                               "reference_actions", "goal", "instruction_mentions", "hint_object_id")
#: ``rooms=1`` poses episodes in single rooms; 2..8 in houses of that many rooms.
SINGLE_ROOM = 1


def check_scene_rooms(rooms: object) -> int:
    """``rooms`` if it is 1 (single rooms) or a house's number of rooms, else an error naming the choices."""
    from moca_sim.scene.house import MAX_ROOMS, MIN_ROOMS

    if isinstance(rooms, bool) or not isinstance(rooms, int) or not (rooms == SINGLE_ROOM
                                                                      or MIN_ROOMS <= rooms <= MAX_ROOMS):
        raise InvalidValueError(f"--rooms must be {SINGLE_ROOM} (single rooms of the room types "
                                f"{', '.join(ROOM_TYPES)}) or {MIN_ROOMS} to {MAX_ROOMS} (a house of that many rooms, "
                                f"its hallway included), got {rooms!r}")
    return rooms


@dataclass(frozen=True)
class NavigationOptions:
    """What every episode of a navigation dataset is drawn and written with (fixed for the dataset's
    lifetime; ``generation.json`` records it): the scenes (``rooms``: 1 for single rooms, 2–8 for houses),
    their seeds per split, whether the reference path's RGB frames are written and their size, and how many
    exchanges the dialog history records."""

    rooms: int = 4
    frames: bool = False
    width: int = 300
    height: int = 300
    dialog_turns: int = 2
    scene_seeds: dict[str, tuple[int, int]] = field(default_factory=lambda: dict(SCENE_SEEDS), hash=False)

    def __post_init__(self) -> None:
        from moca_sim.scene.builder import MAX_FRAME

        check_scene_rooms(self.rooms)
        if not isinstance(self.frames, bool):
            raise InvalidValueError(f"frames must be True or False, got {self.frames!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_FRAME:
                raise InvalidValueError(f"--size ({name}) must be 1 to {MAX_FRAME} pixels, got {value!r}")
        if isinstance(self.dialog_turns, bool) or not isinstance(self.dialog_turns, int) or self.dialog_turns < 0:
            raise InvalidValueError(f"dialog_turns must be a non-negative integer, got {self.dialog_turns!r}")
        check_scene_seeds(self.scene_seeds)


def navigation_settings(options: NavigationOptions) -> dict:
    """What ``generation.json`` records for a navigation dataset: its family and its options."""
    return {"task_family": "navigation", **asdict(options)}


def episode_name(split: str, index: int) -> str:
    return f"nav_{split}_{index:06d}"


def navigation_seeds(split: str, index: int, options: NavigationOptions) -> tuple[str, tuple, int]:
    """What episode ``index`` of ``split`` is: (task type, scene, episode seed), a pure function of its inputs.

    The scene is ``("house", rooms, seed, style)`` or ``("room", room_type, seed, style)``. The task types
    take turns (:data:`~moca_sim.tasks.navigation.NAVIGATION_TYPES` in houses, object goals alone in single
    rooms); the scene changes every turn of the types (single rooms: the room types take turns, then the
    floor plan), cycling through the split's scene seeds; the episode seed is distinct for every (split, index).
    """
    from moca_sim.tasks.navigation import NAVIGATION_TYPES

    check_split(split)
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise InvalidValueError(f"index must be a non-negative integer, got {index!r}")
    style = "unseen" if is_unseen(split) else "seen"
    types = NAVIGATION_TYPES if options.rooms > SINGLE_ROOM else NAVIGATION_TYPES[:1]
    task_type, k = types[index % len(types)], index // len(types)
    start, stop = options.scene_seeds[split]
    if options.rooms == SINGLE_ROOM:
        room_type = ROOM_TYPES[k % len(ROOM_TYPES)]
        scene = ("room", room_type, start + (k // len(ROOM_TYPES)) % (stop - start), style)
    else:
        scene = ("house", options.rooms, start + k % (stop - start), style)
    return task_type, scene, 1_000_003 * SPLITS.index(split) + index


@lru_cache(maxsize=8)
def make_scene(scene: tuple):
    """The SceneSpec of a :func:`navigation_seeds` scene (kept for the next episodes in this process)."""
    from moca_sim.scene.generate import generate_scene
    from moca_sim.scene.house import generate_house

    kind, what, seed, style = scene
    return generate_house(seed, what, style) if kind == "house" else generate_scene(what, seed, style)


def scene_file(spec) -> str:
    """Where a dataset keeps a scene's SceneSpec, relative to its folder."""
    return f"scenes/{spec.scene_id}.json"


def _write_scene(out: Path, spec) -> None:
    """Write the scene's SceneSpec once (atomically: two workers may write the same house)."""
    path = out / scene_file(spec)
    if path.is_file():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f"{path.name}.{os.getpid()}.partial")
    partial.write_text(spec.to_json())
    os.replace(partial, path)


def _walk(sim, episode, frames: bool) -> tuple[list, str | None]:
    """Walk the reference path in ``sim`` (stood at the start): the frames before each action and after the last
    (with ``frames``), and why the walk does not verify (None when every action succeeded, each door it opens
    being the one the episode names, and it ends on a goal cell)."""
    from moca_sim.tasks.navigation import OPEN_DOOR, step_navigation

    rgb = [sim.rgb().copy()] if frames else []
    cells = [sim.pose.cell]
    doors = iter(door for _, door in episode.doors)
    with nullcontext() if frames else sim.without_frames():
        for k, action in enumerate(episode.reference_actions):
            event = step_navigation(sim, action)
            if event.last_action_success and action == OPEN_DOOR and event.target != next(doors, None):
                return rgb, f"reference action {k} ({action}) opened {event.target}, not the door on the path"
            if not event.last_action_success:
                return rgb, f"reference action {k} ({action}) failed: {event.error_message}"
            cells.append(sim.pose.cell)
            if frames:
                rgb.append(sim.rgb().copy())
    walked = [c for k, c in enumerate(cells) if k == 0 or c != cells[k - 1]]
    if walked != [tuple(c) for c in episode.path] or sim.pose.cell not in episode.goal_cells:
        return rgb, f"the reference path walked to {sim.pose.cell}, not to its goal {episode.path[-1]}"
    return rgb, None


def build_record(spec, episode, sim, split: str, index: int, options: NavigationOptions) -> dict:
    """The whole record of an episode (the simulator stood in its scene): R2R-, REVERIE- and CVDN-like language."""
    from moca_sim.dialog.history import dialog_start
    from moca_sim.dialog.questions import noun
    from moca_sim.language.route import goal_description, route_instruction

    routes = [route_instruction(spec, episode, episode.seed, k) for k in range(INSTRUCTIONS)]
    goals = [goal_description(spec, episode, episode.seed, k) for k in range(INSTRUCTIONS)]
    start = dialog_start(sim, episode, episode.seed, options.dialog_turns)
    history = []
    for e in start.history:
        history += [{"nav_idx": e.pose_index, "cell": list(e.cell), "role": "navigator", "message": e.question_text},
                    {"nav_idx": e.pose_index, "cell": list(e.cell), "role": "oracle", "message": e.answer_text}]
    hint = episode.hint_object_id
    goal_type = spec.instance(episode.goal_object_id).object_type if episode.goal_object_id else None
    opens = {"doors": [[k, door] for k, door in episode.doors]} if episode.doors else {}
    return {
        "format": FORMAT,
        "id": episode_name(split, index),
        "split": split,
        "index": index,
        "path_id": index,
        "scan": spec.scene_id,
        "scene": {"file": scene_file(spec), "hash": spec.hash(), "style_split": spec.style_split,
                  "rooms": [r.name for r in spec.rooms] or [spec.room_type],
                  "doorways": [list(d.rooms) for d in spec.doorways]},
        "episode_id": episode.episode_id,
        "task_type": episode.task_type,
        "seed": episode.seed,
        "grid_step": episode.grid_step,
        "start": {"cell": list(episode.start_cell), "rotation": episode.start_rotation,
                  "horizon": episode.start.horizon},
        "heading": episode.start_rotation,
        "distance": round(episode.geodesic_distance, 4),
        "path": [list(c) for c in episode.path],
        "reference_actions": episode.reference_actions,
        "goal": {"object_id": episode.goal_object_id, "object_type": goal_type, "room": episode.goal_room,
                 "cells": [list(c) for c in episode.goal_cells], "success_radius": episode.success_radius},
        "instructions": [r.text for r in routes],
        "instruction_mentions": [list(r.mentions) for r in routes],
        "goal_descriptions": [g.text for g in goals],
        "target": noun(spec.instance(hint).object_type) if hint else None,
        "hint": start.hint.text,
        "hint_object_id": hint,
        "dialog_history": history,
        "frames": [],
        **opens,
    }


def agent_view(record: dict) -> dict:
    """A test split's record: the keys of :data:`AGENT_VISIBLE`, its dialog without the cells it was recorded
    at (they lie on the reference path)."""
    view = {k: v for k, v in record.items() if k in AGENT_VISIBLE}
    view["dialog_history"] = [{k: v for k, v in turn.items() if k != "cell"} for turn in record["dialog_history"]]
    return view


def _write_folder(folder: Path, record: dict, rgb: list) -> None:
    """Write an episode folder atomically: into ``<folder>.partial``, then renamed to ``folder``."""
    import cv2

    partial = folder.with_name(folder.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    if rgb:
        (partial / "rgb").mkdir()
        for name, frame in zip(record["frames"], rgb, strict=True):
            cv2.imwrite(str(partial / name), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
    (partial / EPISODE_FILE).write_text(json.dumps(record, indent=1, sort_keys=True))
    shutil.rmtree(folder, ignore_errors=True)
    partial.rename(folder)


def generate_navigation_episode(out: Path, split: str, index: int, options: NavigationOptions) -> dict:
    """Generate, verify and write episode ``index`` of ``split`` under ``out``; its progress record."""
    from moca_sim.data.generate import _simulator
    from moca_sim.scene.navgrid import open_nav_grid
    from moca_sim.sim.simulator import SimConfig
    from moca_sim.tasks.navigation import sample_navigation_episode

    t0 = time.perf_counter()
    out = Path(out)
    task_type, scene, base_seed = navigation_seeds(split, index, options)
    spec = make_scene(scene)
    grid = open_nav_grid(spec)
    sim = _simulator(SimConfig(width=options.width, height=options.height))
    discarded = []
    for draw in range(MAX_DRAWS):
        seed = base_seed * MAX_DRAWS + draw
        try:
            episode = sample_navigation_episode(spec, seed, task_type, grid)
        except InvalidValueError as e:
            discarded.append({"seed": seed, "reason": str(e)})
            continue
        sim.reset(spec, episode.start)  # afresh for every episode: its files do not depend on what ran before
        start_doors = sim.door_states()
        if start_doors:  # the oracle answers as if every door were open: the path opens the shut ones
            sim.set_doors(True)
        record = build_record(spec, episode, sim, split, index, options)
        sim.teleport(episode.start)
        if start_doors:
            sim.set_doors(start_doors)
        test = split in TEST_SPLITS
        rgb, problem = _walk(sim, episode, options.frames and not test)
        if problem:
            discarded.append({"seed": seed, "reason": problem})
            continue
        record["frames"] = [f"rgb/{k:09d}.jpg" for k in range(len(rgb))]
        _write_scene(out, spec)
        rel = Path(split) / episode_name(split, index)
        if test:  # agents see the scene, the start and the language; the answers are kept apart
            _write_folder(out / "answers" / rel, record, [])
            record = agent_view(record)
        _write_folder(out / rel, record, rgb)
        return {"split": split, "index": index, "status": "saved", "path": str(rel), "task_type": episode.task_type,
                "scene_id": spec.scene_id, "steps": len(episode.reference_actions),
                "distance": round(episode.geodesic_distance, 4), "frames": len(rgb), "discarded": discarded,
                "seconds": round(time.perf_counter() - t0, 2)}
    return {"split": split, "index": index, "status": "failed",
            "error": f"no episode verified in {MAX_DRAWS} draws", "discarded": discarded,
            "seconds": round(time.perf_counter() - t0, 2)}


def _saved(out: Path, counts: dict[str, int] | None) -> list[dict]:
    from moca_sim.data.generate import latest_progress

    records = [r for r in latest_progress(out).values()
               if r["status"] == "saved" and (counts is None or r["index"] < counts.get(r["split"], 0))]
    return sorted(records, key=lambda r: (SPLITS.index(r["split"]), r["index"]))


def summarize_navigation_dataset(out: str | Path, counts: dict[str, int] | None = None) -> dict:
    """:func:`moca_sim.data.generate.summarize` (counts per split and task type, the reference paths' mean
    length in actions as ``mean_low_actions``, the draws discarded), with the mean geodesic distance and the
    scenes of each split."""
    out = Path(out)
    summary = summarize(out, counts)
    saved = _saved(out, counts)
    summary["task_family"] = "navigation"
    summary["mean_distance_m"] = round(sum(r["distance"] for r in saved) / len(saved), 2) if saved else 0.0
    scenes: dict = defaultdict(Counter)
    for r in saved:
        scenes[r["split"]][r["scene_id"]] += 1
    summary["scenes"] = {s: dict(sorted(c.items())) for s, c in sorted(scenes.items())}
    return summary


def write_navigation_splits(out: Path, counts: dict[str, int]) -> None:
    """``splits.json``: each split's episode folders (relative to ``out``), in index order."""
    by_split: dict = defaultdict(list)
    for r in _saved(out, counts):
        by_split[r["split"]].append(r["path"])
    (out / "splits.json").write_text(json.dumps(dict(sorted(by_split.items())), indent=1))


def generate_navigation_dataset(out: str | Path, counts: dict[str, int], workers: int | None = 1,
                                options: NavigationOptions | None = None, progress: bool = True,
                                backend: str = "local", address: str | None = None) -> dict:
    """Generate ``counts[split]`` navigation episodes of each split into ``out`` (or resume it); the summary.
    The same files from the local workers and from Ray, and from a run interrupted and started again."""
    options = options or NavigationOptions()
    kind = DatasetKind("navigation", generate_navigation_episode, navigation_settings(options),
                       navigation_settings(NavigationOptions()), summarize_navigation_dataset,
                       write_navigation_splits, "episodes")
    return run_generation(out, counts, workers, options, kind, progress, backend, address)


def format_navigation_summary(summary: dict) -> str:
    """A readable table of a navigation dataset's summary."""
    lines = [f"{'split':<14}{'episodes':>9}  scenes  task types"]
    for split, types in summary["per_split"].items():
        lines.append(f"{split:<14}{sum(types.values()):>9}  {len(summary['scenes'].get(split, {})):>6}  "
                     + ", ".join(f"{t} {n}" for t, n in types.items()))
    lines.append(f"saved {summary['saved']}, reference paths of {summary['mean_low_actions']} actions and "
                 f"{summary['mean_distance_m']} m on average; {summary['expert_discarded']} of "
                 f"{summary['expert_tasks_tried']} draws discarded")
    run = summary.get("this_run")
    if run:
        retried = f" ({run['retried']} of them tried again after failing before)" if run.get("retried") else ""
        backend = " on Ray" if run.get("backend") == "ray" else ""
        lines.append(f"this run: {run['episodes']} episodes{retried} in {run['seconds']} s with {run['workers']} "
                     f"worker(s){backend}" + (f", {run['frames_per_second']} frames/s" if run["frames_per_second"]
                                               else ""))
    lines += [f"failed: {f}" for f in summary["failed"]]
    return "\n".join(lines)


# --- reading ---------------------------------------------------------------------------------
def check_navigation_dataset(root: str | Path) -> Path:
    """``root`` as a Path if it is a navigation dataset folder, else an error saying what it is."""
    from moca_sim.data.generate import dataset_family

    root = Path(root)
    if not root.is_dir():
        raise InvalidValueError(f"dataset folder {root} does not exist")
    family = dataset_family(root)
    if family is None:
        raise InvalidValueError(f"{root} is not a dataset folder (no generation.json): give the --out of "
                                "moca-sim generate --task-family navigation")
    if family != "navigation":
        raise InvalidValueError(f"{root} is a dataset of the {family} task family, not navigation episodes")
    return root


def episode_dirs(root: str | Path, split: str, answers: bool = False) -> list[Path]:
    """The episode folders of ``split`` of a navigation dataset (``answers``: a test split's whole records), sorted."""
    root = check_navigation_dataset(root)
    check_split(split)
    base = root / "answers" if answers else root
    if not (base / split).is_dir():
        present = [s for s in SPLITS if (root / s).is_dir()]
        raise InvalidValueError(f"dataset {root} has no {'answers of ' if answers else ''}split {split!r}; "
                                f"splits present: {', '.join(present) or 'none'}")
    return sorted(p.parent for p in (base / split).glob(f"nav_*/{EPISODE_FILE}"))


def read_navigation_record(path: str | Path) -> dict:
    """An episode's record from its folder or its ``episode.json``; a file that is not one is an error naming
    it and what is wrong."""
    path = Path(path)
    if path.is_dir():
        path = path / EPISODE_FILE
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidValueError(f"{path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InvalidValueError(f"{path} is not valid JSON ({e})") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        got = record.get("format") if isinstance(record, dict) else type(record).__name__
        raise InvalidValueError(f"{path} is not a navigation episode record (format {got!r}, expected {FORMAT!r})")
    keys = RECORD_KEYS if "path" in record else AGENT_VISIBLE
    missing = [k for k in keys if k not in record]
    if missing:
        raise InvalidValueError(f"{path} lacks {', '.join(missing)}")
    return record


def navigation_records(root: str | Path, split: str) -> list[dict]:
    """Every whole record of a split, in index order (a test split's from its answers)."""
    folders = episode_dirs(root, split, answers=split in TEST_SPLITS)
    return [read_navigation_record(f) for f in folders]


def record_episode(record: dict):
    """The :class:`~moca_sim.tasks.navigation.NavigationEpisode` of a whole record (not a test split's agent view)."""
    from moca_sim.tasks.navigation import NavigationEpisode

    if "path" not in record:
        raise InvalidValueError(f"record {record.get('id')} is a test split's agent view: its episode is in the "
                                "dataset's answers/ folder")
    cells = lambda v: tuple(tuple(int(x) for x in c) for c in v)  # noqa: E731
    goal = record["goal"]
    return NavigationEpisode(
        episode_id=record["episode_id"], task_type=record["task_type"], scene_id=record["scan"],
        scene_hash=record["scene"]["hash"], seed=int(record["seed"]), grid_step=float(record["grid_step"]),
        start_cell=tuple(record["start"]["cell"]), start_rotation=int(record["start"]["rotation"]),
        goal_object_id=goal["object_id"], goal_room=goal["room"], goal_cells=cells(goal["cells"]),
        path=cells(record["path"]), success_radius=float(goal["success_radius"]),
        hint_object_id=record["hint_object_id"], doors=tuple((int(k), str(d)) for k, d in record.get("doors", ())))


def record_scene(root: str | Path, record: dict):
    """The SceneSpec a record is in (``<root>/scenes/<scene_id>.json``), refused if its hash is not the record's."""
    return _read_scene(str(Path(root).resolve() / record["scene"]["file"]), record["scene"]["hash"])


@lru_cache(maxsize=16)
def _read_scene(path: str, digest: str):
    from moca_sim.scene.spec import SceneSpec

    if not Path(path).is_file():
        raise InvalidValueError(f"scene file {path} is missing")
    spec = SceneSpec.read(path)
    if spec.hash() != digest:
        raise InvalidValueError(f"scene file {path} has hash {spec.hash()[:12]}..., not the record's {digest[:12]}...: "
                                "the scene changed since the episode was written")
    return spec

