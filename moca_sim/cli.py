"""``moca-sim <verb>``: the command line. Run ``moca-sim <verb> --help`` for each verb."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from moca_sim import plugins
from moca_sim.catalog.classes import ROOM_TYPES
from moca_sim.catalog.materials import STYLE_SPLITS
from moca_sim.data.splits import SPLITS
from moca_sim.errors import MocaSimError


def _backend_args(p: argparse.ArgumentParser) -> None:
    """--workers, --backend and --address: where a long job's workers run (moca_sim.jobs, docs/cluster.md)."""
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default 1; with --backend ray, one per CPU of the cluster)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local: worker processes on this machine (default); ray: actors on a Ray cluster "
                   "(pip install 'moca_sim[ray]'), the same files")
    p.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                   help="with --backend ray, the cluster to use: auto (the one started on this machine with "
                   "`ray start --head`), HOST:PORT of its head, or ray://HOST:PORT (default: RAY_ADDRESS, a "
                   "cluster running here, or else a new one for this run alone)")


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--size", type=int, default=300, help="egocentric frame size in pixels (default 300)")
    p.add_argument("--views", type=int, default=3, help="number of egocentric views to render (default 3)")
    p.add_argument("--shadows", action="store_true", help="render shadows (about 10x slower without a GPU)")


def write_scene(room_type: str | None, seed: int, split: str, out: Path, size: int, views: int, shadows: bool,
                rooms: int | None = None) -> dict:
    """Generate, build and settle one scene (a room of ``room_type``, or a house of ``rooms`` rooms when
    ``room_type`` is None); write its SceneSpec, pictures and a summary."""
    from moca_sim.errors import InvalidValueError
    from moca_sim.jobs import make_folder
    from moca_sim.scene import build_nav_grid, build_settled, generate_scene
    from moca_sim.scene.builder import MAX_FRAME
    from moca_sim.scene.house import check_room_count, generate_house
    from moca_sim.viz.scene_pictures import write_scene_pictures

    if room_type is None:
        check_room_count(rooms)

    if not 1 <= size <= MAX_FRAME // 2:  # the top-down map is rendered at twice the size
        raise InvalidValueError(f"--size must be 1 to {MAX_FRAME // 2} pixels, got {size}")
    if views < 0:
        raise InvalidValueError(f"--views must be 0 or more, got {views}")
    make_folder(out)
    t0 = time.perf_counter()
    spec = generate_house(seed, rooms, split) if room_type is None else generate_scene(room_type, seed, split)
    t1 = time.perf_counter()
    built, data, report = build_settled(spec)
    t2 = time.perf_counter()
    grid = build_nav_grid(spec)
    (out / "scene.json").write_text(spec.to_json())
    pictures = write_scene_pictures(built, data, grid, out, views=views, size=size, shadows=shadows, seed=seed)
    summary = {
        "scene_id": spec.scene_id,
        "hash": spec.hash(),
        "fixtures": len(spec.fixtures),
        "objects": len(spec.objects),
        "geoms": int(built.model.ngeom),
        "nav_cells": len(grid.cells),
        **({"rooms": [room.name for room in spec.rooms]} if spec.rooms else {}),
        "generate_s": round(t1 - t0, 3),
        "build_settle_s": round(t2 - t1, 3),
        "settled": report.at_rest,
        "pictures": [p.name for p in pictures],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def cmd_scene(args: argparse.Namespace) -> int:
    from moca_sim.errors import InvalidValueError

    if (args.room_type is None) == (not args.house):
        raise InvalidValueError("give either --room-type (one room) or --house (a house of --rooms rooms)")
    if args.rooms is not None and not args.house:
        raise InvalidValueError("--rooms is the number of rooms of a --house")
    rooms = (5 if args.rooms is None else args.rooms) if args.house else None
    summary = write_scene(args.room_type, args.seed, args.split, Path(args.out), args.size, args.views, args.shadows,
                          rooms=rooms)
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")
    return 0


def load_scene(text: str):
    """A SceneSpec from a scene.json path or a scene id such as ``Kitchen_17_unseen`` or ``House5_17_seen``."""
    from moca_sim.errors import InvalidValueError
    from moca_sim.scene import SceneSpec, generate_scene
    from moca_sim.scene.house import generate_house

    path = Path(text)
    if path.suffix == ".json" or path.exists():
        return SceneSpec.read(path)
    parts = text.split("_")
    if len(parts) != 3 or not parts[1].isdigit():
        raise InvalidValueError(f"--scene {text!r} is neither a scene.json file nor a scene id like Kitchen_17_unseen")
    if parts[0].startswith("House") and parts[0][5:].isdigit():
        return generate_house(int(parts[1]), int(parts[0][5:]), parts[2])
    return generate_scene(parts[0], int(parts[1]), parts[2])


def cmd_rollout(args: argparse.Namespace) -> int:
    from moca_sim.viz.rollout import parse_actions, rollout
    from moca_sim.sim.simulator import SimConfig

    spec = load_scene(args.scene)
    records = rollout(
        spec, parse_actions(args.actions), args.out, SimConfig(args.size, args.size, args.shadows), seed=args.seed
    )
    failed = sum(not r["success"] for r in records[1:])
    print(f"{spec.scene_id}: {len(records) - 1} actions, {failed} failed -> {Path(args.out) / 'video.mp4'}")
    return 0


def expert_demo(out: Path, index: int, size: int) -> Path:
    """The demo's expert trial: a task sampled in a fresh scene, solved by the expert, verified by
    replay, written in ALFRED's format under ``out``, and its video; the trial folder."""
    from moca_sim.data.generate import GenerationOptions, generate_trial
    from moca_sim.viz.trial_video import trial_video

    record = generate_trial(out, "train", index, GenerationOptions(width=size, height=size))
    if record["status"] != "saved":
        raise MocaSimError(f"the expert solved no task for demo index {index}: {record['error']}")
    trial = out / record["path"]
    trial_video(trial)
    return trial


#: The demo's first arm-mode index: with the default seed and 300×300 frames, train indices 0–2 draw only tasks
#: the arm does not carry out (measured), index 3 one it does.
ARM_DEMO_INDEX = 3


def arm_demo(out: Path, index: int, size: int, tries: int = 4) -> tuple[Path, Path]:
    """The demo's arm-mode trial: the first of train indices ``index`` .. ``index + tries - 1`` whose task the
    arm carries out (the expert's plan executed by the arm), written under ``out``, and its video of the arm at
    work; (the trial folder, the video)."""
    from moca_sim.data.generate import GenerationOptions, generate_trial
    from moca_sim.viz.arm_video import arm_trial_video

    options = GenerationOptions(width=size, height=size, interaction_mode="arm")
    for k in range(index, index + tries):
        record = generate_trial(out, "train", k, options)
        if record["status"] == "saved":
            trial = out / record["path"]
            return trial, arm_trial_video(trial)
    raise MocaSimError(f"the arm carried out none of the tasks of demo indices {index}..{index + tries - 1}")


def cmd_demo(args: argparse.Namespace) -> int:
    from moca_sim.data.alfred_format import read_traj

    out = Path(args.out)
    for room_type in ROOM_TYPES:
        s = write_scene(room_type, args.seed, args.split, out / room_type, args.size, args.views, args.shadows)
        print(f"{s['scene_id']:>22}: {s['fixtures']:3d} fixtures, {s['objects']:3d} objects, {s['geoms']:4d} geoms, "
              f"generate {s['generate_s']:.2f}s, build+settle {s['build_settle_s']:.2f}s -> {out / room_type}")
    trial = expert_demo(out / "expert", args.seed, args.size)
    traj = read_traj(trial / "traj_data.json")
    print(f"expert trial: {traj.task.task_type} in {traj.floor_plan}, {len(traj.expert().low_actions)} actions, "
          f"goal reached on replay\n  goal: {traj.annotations[0].task_desc}\n"
          f"  -> {trial / 'traj_data.json'}, {trial / 'video.mp4'}")
    arm_trial, arm_video = arm_demo(out / "arm", args.seed + ARM_DEMO_INDEX, args.size)
    arm_traj = read_traj(arm_trial / "traj_data.json")
    print(f"arm-mode trial: {arm_traj.task.task_type} in {arm_traj.floor_plan}, {len(arm_traj.expert().low_actions)} "
          f"actions executed by the robot arm (inverse kinematics, physics)\n"
          f"  goal: {arm_traj.annotations[0].task_desc}\n"
          f"  -> {arm_video} (the egocentric view and the robot from behind, as it moves)")
    print(f"demo written to {out.resolve()}")
    return 0


#: The task families ``moca-sim generate`` and ``moca-sim eval`` know (``--task-family``).
DATASET_FAMILIES = ("alfred", "navigation")
#: Flags of one family's datasets that the other's refuse, by family.
_FAMILY_FLAGS = {
    "alfred": {"depth": "--depth", "instance_masks": "--instance-masks", "distractors": "--distractors",
               "target_copies": "--target-copies", "room_scale": "--room-scale",
               "interaction_mode": "--interaction-mode"},
    "navigation": {"rooms": "--rooms", "frames": "--frames"},
}


def _check_family(args: argparse.Namespace) -> str:
    """``--task-family`` if it is one the verb knows, and no flag of the other family given with it."""
    from moca_sim.errors import InvalidValueError, check_choice

    check_choice("task family (--task-family)", args.task_family, DATASET_FAMILIES)
    for other, flags in _FAMILY_FLAGS.items():
        if other == args.task_family:
            continue
        given = [flag for name, flag in flags.items() if getattr(args, name, None) not in (None, False)]
        if given:
            raise InvalidValueError(f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for --task-family "
                                    f"{other} datasets, not {args.task_family}")
    return args.task_family


def cmd_generate(args: argparse.Namespace) -> int:
    from moca_sim.data.generate import GenerationOptions, format_summary, generate_dataset
    from moca_sim.data.splits import parse_scene_seeds
    from moca_sim.tasks.episode import Difficulty

    counts = {split: getattr(args, split) for split in SPLITS}
    if _check_family(args) == "navigation":
        from moca_sim.data.navigation import (
            NavigationOptions,
            format_navigation_summary,
            generate_navigation_dataset,
        )

        options = NavigationOptions(4 if args.rooms is None else args.rooms, args.frames, args.size, args.size,
                                    scene_seeds=parse_scene_seeds(args.scene_seeds))
        summary = generate_navigation_dataset(args.out, counts, args.workers, options, progress=not args.quiet,
                                              backend=args.backend, address=args.address)
        print(format_navigation_summary(summary))
        print(f"dataset in {Path(args.out).resolve()} (summary.json, splits.json, progress.jsonl)")
        return 0 if not summary["failed"] else 1
    options = GenerationOptions(args.size, args.size, args.depth, args.instance_masks,
                                parse_scene_seeds(args.scene_seeds),
                                Difficulty.parse(args.distractors, args.target_copies, args.room_scale),
                                args.interaction_mode or "abstract")
    summary = generate_dataset(args.out, counts, args.workers, options, progress=not args.quiet, backend=args.backend,
                               address=args.address)
    print(format_summary(summary))
    print(f"dataset in {Path(args.out).resolve()} (summary.json, splits.json, progress.jsonl)")
    return 0 if not summary["failed"] else 1


def cmd_perception_frames(args: argparse.Namespace) -> int:
    from moca_sim.data.perception import PerceptionFrames, generate_perception_frames

    for split in args.split:
        out = generate_perception_frames(args.data, split, args.per_trial, args.workers, args.seed,
                                         progress=not args.quiet)
        print(f"{split}: {len(PerceptionFrames(args.data, split))} frames in {out.resolve()}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from moca_sim.data.render import render_dataset

    result = render_dataset(args.data, tuple(args.split), args.workers, args.depth, args.instance_masks,
                            progress=not args.quiet)
    print(f"{args.data}: {result['rendered']} trials rendered, {result['complete']} already complete, "
          f"{len(result['failed'])} failed")
    return 1 if result["failed"] else 0


def cmd_replay(args: argparse.Namespace) -> int:
    from moca_sim.data.trajectory import replay_trial

    progress = replay_trial(args.trial)
    print(f"{args.trial}: {progress.satisfied} of {progress.total} goal conditions, "
          f"goal {'satisfied' if progress.goal_satisfied else 'NOT satisfied'}")
    return 0 if progress.goal_satisfied else 1


def cmd_catalog(args: argparse.Namespace) -> int:
    import cv2

    from moca_sim.viz.gallery import gallery

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.cvtColor(gallery(args.tile, args.columns, args.seed, args.split), cv2.COLOR_RGB2BGR))
    print(f"wrote {out}")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from moca_sim.data.generate import dataset_family
    from moca_sim.errors import InvalidValueError
    from moca_sim.eval.runner import EvalSettings, evaluate, results_table

    family = _check_family(args)
    recorded = dataset_family(args.data)
    if recorded is not None and recorded != family:
        raise InvalidValueError(f"{args.data} is a dataset of the {recorded} task family: "
                                f"give --task-family {recorded}")
    if family == "navigation":
        return _eval_navigation(args)
    # a file is made absolute (workers may start elsewhere); a name such as ``reference`` is the agent's to resolve
    checkpoint = args.checkpoint
    if checkpoint is not None and Path(checkpoint).is_file():
        checkpoint = str(Path(checkpoint).resolve())
    settings = EvalSettings(args.agent, str(Path(args.data)), args.split, args.seed,
                            0 if args.annotation is None else args.annotation, checkpoint, args.subgoals)
    summary = evaluate(settings, args.out, args.workers, args.max_episodes, progress=not args.quiet,
                       backend=args.backend, address=args.address)
    print(results_table(summary))
    run = summary["this_run"]
    print(f"{run['episodes']} episodes in {run['seconds']} s with {run['workers']} worker(s)"
          f"{' on Ray' if run['backend'] == 'ray' else ''} "
          f"({run['episodes_per_minute']} per minute), {run['errors']} errors; results in {Path(args.out).resolve()}")
    return 0 if not run["errors"] and not summary["missing"] else 1


def _eval_navigation(args: argparse.Namespace) -> int:
    from moca_sim.errors import InvalidValueError
    from moca_sim.eval.navigation import NavigationEvalSettings, evaluate_navigation_dataset, navigation_results_table

    given = [flag for flag, value in (("--checkpoint", args.checkpoint), ("--annotation", args.annotation),
                                      ("--subgoals", args.subgoals)) if value not in (None, False)]
    if given:
        raise InvalidValueError(f"{', '.join(given)}: for --task-family alfred evaluations, not navigation")
    settings = NavigationEvalSettings(args.agent, str(Path(args.data)), args.split, args.seed)
    summary = evaluate_navigation_dataset(settings, args.out, args.workers, args.max_episodes, progress=not args.quiet,
                                          backend=args.backend, address=args.address)
    print(navigation_results_table(summary))
    run = summary["this_run"]
    print(f"{run['episodes']} episodes in {run['seconds']} s with {run['workers']} worker(s)"
          f"{' on Ray' if run['backend'] == 'ray' else ''} "
          f"({run['episodes_per_minute']} per minute), {run['errors']} errors; results in {Path(args.out).resolve()}")
    return 0 if not run["errors"] and not summary["missing"] else 1


def cmd_viz(args: argparse.Namespace) -> int:
    from moca_sim.eval.runner import episode_record
    from moca_sim.viz.agent_plot import plot_agents
    from moca_sim.viz.episode_video import episode_video

    if args.nav_trace:
        from moca_sim.viz.nav_trace import nav_trace_sheet, nav_trace_video

        if Path(args.out).suffix.lower() == ".png":
            print(f"wrote {nav_trace_sheet(args.nav_trace, args.out)}")
        else:
            print(f"wrote {nav_trace_video(args.nav_trace, args.out, args.fps)}")
        return 0
    if args.compare:
        summaries = {}
        for folder in args.compare:
            summary = json.loads((Path(folder) / "summary.json").read_text())
            summaries[summary["agent"]] = summary
        print(f"wrote {plot_agents(summaries, args.out, args.metric)}")
        return 0
    if not args.run:
        raise MocaSimError(
            "give --run DIR (an evaluation folder) to draw an episode, or --compare DIR ... to plot agents"
        )
    if not (Path(args.run) / "eval.json").exists():
        raise MocaSimError(f"{args.run} is not an evaluation folder (no eval.json): give the --out of moca-sim eval")
    settings = json.loads((Path(args.run) / "eval.json").read_text())
    record = episode_record(args.run, args.episode)
    print(f"wrote {episode_video(record, settings['data'], args.out, args.fps)}")
    return 0


def parser() -> argparse.ArgumentParser:
    """The ``moca-sim`` argument parser."""
    top = argparse.ArgumentParser(prog="moca-sim", description="moca_sim: ALFRED-style household scenes on MuJoCo.")
    verbs = top.add_subparsers(dest="verb", required=True, metavar="VERB")

    p = verbs.add_parser("scene", help="generate one scene (a room or a house) and write its SceneSpec and pictures",
                         description="Generate one procedural room (--room-type) or house (--house --rooms N), build "
                         "and settle it in MuJoCo, and write scene.json (the SceneSpec), topdown.png (with the "
                         "navigation grid; a house's with its rooms' names), ego_<k>.png (egocentric views at 1.5 m) "
                         "and summary.json into --out.")
    p.add_argument("--room-type", choices=ROOM_TYPES, help="ALFRED room type (one room)")
    p.add_argument("--house", action="store_true", help="a house of several rooms instead of one room")
    p.add_argument("--rooms", type=int, default=None,
                   help="rooms of the --house, its hallway included: 2 to 8 (default 5)")
    p.add_argument("--seed", type=int, required=True, help="generation seed (non-negative integer)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS,
                   help="style split: 'unseen' draws held-out textures and colours (default seen)")
    p.add_argument("--out", required=True, help="output folder")
    _scene_args(p)
    p.set_defaults(func=cmd_scene)

    p = verbs.add_parser(
        "demo",
        help="the main job: one scene of each room type, and an expert trial with its video",
        description="Generate one scene of each ALFRED room type and write each into --out/<RoomType>/; "
        "then sample a task in a fresh scene, let the expert solve it, verify it by replay and write it "
        "in ALFRED's format (traj_data.json, raw_images/) with video.mp4 (goal and current instruction "
        "on every frame) under --out/expert/.",
    )
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--seed", type=int, default=0, help="seed for every room and the expert trial's index (default 0)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS, help="style split of the four rooms (default seen)")
    _scene_args(p)
    p.set_defaults(func=cmd_demo)

    p = verbs.add_parser("generate", help="generate a dataset of expert demonstrations in ALFRED's format",
                         description="Generate expert demonstrations with language into --out in ALFRED's layout "
                         "(<split>/<task>-<Object>-<Mrecep>-<Parent>-<scene>/trial_*/traj_data.json and raw_images/). "
                         "Every saved demonstration has been replayed to its goal from its actions and masks. With "
                         "--task-family navigation: R2R/CVDN-like navigation episodes "
                         "(<split>/nav_<split>_<index>/episode.json, the scenes in scenes/), each "
                         "reference path walked to its goal before it is saved. Trial k of a split always gives the "
                         "same files; an interrupted run resumes where it stopped.")
    p.add_argument("--out", required=True, help="dataset folder (created, or resumed if it exists)")
    p.add_argument("--task-family", default="alfred", metavar="|".join(DATASET_FAMILIES),
                   help="alfred: ALFRED's expert demonstrations (default); navigation: R2R/CVDN-like navigation "
                   "episodes in houses or rooms, one folder per episode (docs/datasets.md)")
    for split in SPLITS:
        p.add_argument(
            f"--{split.replace('_', '-')}",
            type=int,
            default=0,
            metavar="N",
            help=f"number of {split} trials or episodes (default 0)",
        )
    _backend_args(p)
    p.add_argument("--size", type=int, default=300, help="frame size in pixels (default 300, ALFRED's)")
    p.add_argument("--rooms", type=int, default=None,
                   help="navigation: 1 for single rooms, or 2 to 8 for houses of that many rooms, hallway included "
                   "(default 4)")
    p.add_argument("--frames", action="store_true",
                   help="navigation: also write the RGB frames along each reference path (rgb/; off by default)")
    p.add_argument("--depth", action="store_true", help="also write depth_images/ (uint16 millimetres)")
    p.add_argument(
        "--instance-masks", action="store_true", help="also write instance_masks/ (uint16, k+1 = scene.object_ids[k])"
    )
    p.add_argument("--scene-seeds", nargs="+", default=[], metavar="SPLIT=START:STOP",
                   help="the scene seeds (START to STOP-1) a split draws its floor plans from, per room type; "
                   "SPLIT is a split, or seen or unseen for all of that kind (default seen=0:20 unseen=1000:1004)")
    p.add_argument("--distractors", metavar="N|MIN:MAX",
                   help="small objects besides the task's in each scene, as many as fit (default: the room type's "
                   "usual number)")
    p.add_argument("--target-copies", metavar="N|MIN:MAX",
                   help="copies of the task's object class in each scene, no more (pick_two: at least 2; default "
                   "ALFRED's 1 to 4, and the distractors may add more)")
    p.add_argument("--room-scale", metavar="X|MIN:MAX",
                   help="factors on the low and high end of each room type's width and depth ranges, for smaller or "
                   "larger floor plans (default 1)")
    p.add_argument("--interaction-mode", choices=["abstract", "arm"], default=None,
                   help="abstract: interactions by ALFRED's rule (default); arm: the expert's demonstration executed "
                   "by the robot arm with inverse kinematics while it is recorded, kept only if the arm reaches the "
                   "goal (slower: about a second of wall clock per interaction; docs/arm.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_generate)

    p = verbs.add_parser(
        "perception-frames", help="render frames near objects of every class, for training a mask generator",
        description="For every trial of each split, render --per-trial frames of its scene (in a state the expert "
        "reaches) at poses facing an object, its class drawn uniformly among the scene's classes, with the "
        "ground-truth instance segmentation; into <data>/perception/<split>/. Trial k always gives the same frames; "
        "an interrupted run resumes where it stopped.")
    p.add_argument("--data", required=True, help="a dataset folder (moca-sim generate's)")
    p.add_argument("--split", nargs="+", default=["train"], choices=[s for s in SPLITS if not s.startswith("tests")],
                   help="the splits (default train)")
    p.add_argument("--per-trial", type=int, default=8, help="frames per trial (default 8)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_perception_frames)

    p = verbs.add_parser(
        "render", help="render a dataset's frames again from its traj_data.json files, as ALFRED re-renders its images",
        description="Replay every saved trial of a generated dataset from its traj_data.json (SceneSpec, start pose, "
        "actions and masks) and write its frames, byte for byte those moca-sim generate wrote, where they are missing: "
        "a dataset kept as its trajectories alone gets its frames back without planning again. Frames come at the "
        "size the trajectories were recorded at. An interrupted run resumes where it stopped.")
    p.add_argument("--data", required=True, help="a dataset folder (moca-sim generate's, its frames may be missing)")
    p.add_argument("--split", nargs="*", default=[], choices=[s for s in SPLITS if not s.startswith("tests")],
                   help="the splits (default: every split but the test splits, which have no frames)")
    p.add_argument("--depth", action="store_true", help="also write depth_images/")
    p.add_argument("--instance-masks", action="store_true", help="also write instance_masks/")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_render)

    p = verbs.add_parser(
        "replay",
        help="replay a written trial from its traj_data.json alone and check its goal",
        description="Rebuild a trial's scene from the SceneSpec in its traj_data.json, run its recorded "
        "actions with their masks, and report the goal conditions reached (exit 1 if not all).",
    )
    p.add_argument("--trial", required=True, help="a trial folder (holding traj_data.json)")
    p.set_defaults(func=cmd_replay)

    p = verbs.add_parser(
        "eval",
        help="evaluate an agent on a split with ALFRED's rules and metrics",
        description="Run an agent on every trial of --split of the dataset --data under ALFRED's leaderboard "
        "rules (1000 steps, 10 failed actions, Stop ends the episode) and write episodes.jsonl (one record "
        "per episode), summary.json and results.md (task and goal-condition success, path-length weighted, "
        "per task type) into --out. With --subgoals, ALFRED's subgoal evaluation (the expert up to each "
        "subgoal, then the agent) with navigation metrics for GotoLocation. With --task-family navigation, "
        "a navigation dataset's episodes (up to 200 steps, Stop ends them) with the navigation metrics per task "
        "type. An interrupted run resumes.",
    )
    p.add_argument("--task-family", default="alfred", metavar="|".join(DATASET_FAMILIES),
                   help="alfred: ALFRED's tasks and metrics (default); navigation: a navigation dataset's episodes "
                   "with the navigation metrics (SR with its Wilson interval, OSR, SPL, NE, goal progress, nDTW, SDTW)")
    p.add_argument("--agent", required=True,
                   help=f"an installed agent ({', '.join(plugins.installed(plugins.AGENTS))}; trained ones need "
                   "--checkpoint) or package.module:factory; with --task-family navigation: shortest-path, random "
                   "or package.module:factory")
    p.add_argument(
        "--checkpoint", help="a trained agent's checkpoint (moca-sim train moca|seq2seq --out DIR: DIR/checkpoint.pt)"
    )
    p.add_argument("--data", required=True, help="dataset folder written by moca-sim generate")
    p.add_argument("--split", required=True, choices=SPLITS, help="split to evaluate")
    p.add_argument("--out", required=True, help="output folder (created, or resumed if it exists)")
    _backend_args(p)
    p.add_argument("--seed", type=int, default=0, help="the agent's seed (default 0)")
    p.add_argument(
        "--annotation", type=int, default=None,
        help="which of a trial's language annotations the agent gets (default 0)"
    )
    p.add_argument("--max-episodes", type=int, default=None, help="evaluate only the first N trials of the split")
    p.add_argument("--subgoals", action="store_true", help="subgoal evaluation instead of whole tasks")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_eval)

    p = verbs.add_parser(
        "viz",
        help="draw an evaluated episode as a video, or compare agents in a plot",
        description="With --run: re-simulate one episode of an evaluation folder and write an mp4 with the "
        "goal, the current instruction, each action and its outcome, the interaction mask over the frame "
        "and a top-down map of the room with the agent's path. With --compare: a PNG bar chart of several "
        "evaluation folders' success per task type.",
    )
    p.add_argument("--run", help="an evaluation folder (moca-sim eval --out)")
    p.add_argument("--episode", default="0", help="the episode: its index in the split or its task_id (default 0)")
    p.add_argument("--compare", nargs="+", metavar="DIR", help="evaluation folders to compare in one plot")
    p.add_argument("--nav-trace", metavar="FILE", help="a navigation episode's trace (moca_sim.viz.nav_trace: each "
                   "step's action, and where the agent wrote them its question, the oracle's answer or self-answer, "
                   "ask probability, the speaker's instruction and scores) to draw as a video, or with an --out "
                   "ending in .png as a contact sheet of six of its steps (those with questions first)")
    p.add_argument("--metric", default="success_rate", help="metric to plot with --compare (default success_rate)")
    p.add_argument("--fps", type=float, default=4, help="video frames per second (default 4)")
    p.add_argument("--out", required=True, help="output file (.mp4 for --run, .png for --compare, .mp4 or .png for "
                   "--nav-trace)")
    p.set_defaults(func=cmd_viz)

    p = verbs.add_parser("train", help="train a model on a generated dataset",
                         description="Train a model with one of the installed trainers (entry points of the group "
                         "moca_sim.trainers); moca-sim train MODEL --help tells each one's options.")
    trainers = p.add_subparsers(dest="model", required=True, metavar="MODEL")
    for name, command in plugins.commands(plugins.TRAINERS).items():
        _add_command(trainers, name, command)

    p = verbs.add_parser(
        "rollout",
        help="run a list of actions in a scene and write frames, a video and a log",
        description="Reset the simulator on a scene, run the comma-separated --actions (navigation "
        "names, or Action:objectId for interactions, e.g. OpenObject:Fridge|+04.35|+00.00|+00.39), and "
        "write frames/NNN.png, video.mp4 (each frame annotated with the action and its success) and "
        "rollout.json into --out.",
    )
    p.add_argument("--scene", required=True, help="a scene.json file, or a scene id such as Kitchen_17_unseen")
    p.add_argument("--actions", required=True, help="comma-separated actions, e.g. MoveAhead,RotateLeft,LookDown")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0, help="seed of the agent's start on the grid (default 0)")
    p.add_argument("--size", type=int, default=300, help="frame size in pixels (default 300)")
    p.add_argument("--shadows", action="store_true", help="render shadows (about 10x slower without a GPU)")
    p.set_defaults(func=cmd_rollout)

    p = verbs.add_parser("catalog", help="render every catalog class alone into one contact sheet",
                         description="Render each catalog class on its own and write a labelled contact sheet (PNG).")
    p.add_argument("--out", default="out/catalog.png", help="output PNG (default out/catalog.png)")
    p.add_argument("--tile", type=int, default=160, help="tile size in pixels (default 160)")
    p.add_argument("--columns", type=int, default=10, help="tiles per row (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed for sizes, shapes and colours (default 0)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS, help="style split (default seen)")
    p.set_defaults(func=cmd_catalog)

    for name, command in plugins.commands(plugins.COMMANDS).items():  # verbs installed packages add
        if name in verbs.choices:
            raise MocaSimError(f"an installed package registers the verb {name!r} (group {plugins.COMMANDS}), "
                               "which moca-sim has already")
        _add_command(verbs, name, command)
    return top


def _add_command(subparsers, name: str, command: plugins.Command) -> None:
    """Add an installed package's sub-command (:mod:`moca_sim.plugins`) to a group of sub-commands."""
    p = subparsers.add_parser(name, help=command.help, description=command.description)
    command.add_arguments(p)
    p.set_defaults(func=command.run)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except MocaSimError as exc:
        print(f"moca-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
