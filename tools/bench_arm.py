"""Arm mode benchmark: how often each primitive works, what it costs, and an episode against abstract mode.

For ``--scenes`` generated rooms (room types in turn, seeds from ``--seed``), in arm mode
(``SimConfig(interaction_mode="arm")``), the agent is stood at the expert's interaction pose of
each target (``moca_sim.expert.planner.interaction_pose``) and acts by object id:

  pickup   PickupObject on up to ``--per-scene`` loose objects (by object class)
  put      after each pickup that worked, PutObject on a receptacle that accepts it, another than
           the one it came from where there is one (by receptacle class)
  open     OpenObject, then close (CloseObject) on up to ``--per-scene`` doors and drawers (by fixture class)
  toggle   ToggleObjectOn or Off (whichever applies) on up to ``--per-scene`` switches (by class)
  slice    pick up a knife, then SliceObject, the knife in hand, on up to ``--per-scene`` sliceable objects
           that can be reached (by object class)

Each attempt records success, the error message, the simulated seconds of robot motion and the
wall-clock seconds of the step, and the IK's QP solves and their time. The same attempts are made
in abstract mode (a second simulator, the same scenes and poses) for the cost ratio.

Episodes: ``--episodes`` sampled tasks (``sample_episode``) are solved by the expert in abstract
mode, and its recorded actions and masks replayed in both modes: the wall-clock ratio of a whole
episode, and whether the arm-mode replay still reaches the goal (the expert's plan executed by
the arm; a step that fails ends the replay there).

Prints the tables and writes them as JSON (``--out``). Each room and each episode is one unit, a pure function
of (``--seed``, its index): ``--workers`` processes share them, and with ``--out`` every finished unit is
appended to a log beside it (``<out>.units.jsonl``) at once, so a run stopped part way continues where it
stopped when started again with the same settings (more ``--scenes`` or ``--episodes`` add units; other
settings are refused).

    python tools/bench_arm.py --scenes 4 --per-scene 3 --episodes 2
    python tools/bench_arm.py --scenes 52 --per-scene 4 --episodes 100 --workers 2 --out out/bench_arm.json
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import json
import multiprocessing
import time
from collections import defaultdict
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from moca_sim.catalog import ROOM_TYPES, get_class
from moca_sim.errors import MocaSimError
from moca_sim.expert.planner import PlanningError, interaction_pose, solve
from moca_sim.scene import generate_scene
from moca_sim.sim.rle import decode_mask
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.episode import sample_episode
from moca_sim.tasks.goals import goal_conditions

KNIVES = ("Knife", "ButterKnife")


def _option(default, help: str):
    """A field of :class:`Args`: its default and its ``--help`` line."""
    return field(default=default, metadata={"help": help})


@dataclass
class Args:
    """The benchmark's settings, one command-line option each."""

    scenes: int = _option(4, "rooms to try the primitives in (room types in turn)")
    per_scene: int = _option(3, "attempts of each primitive per room")
    seed: int = _option(0, "first scene seed")
    episodes: int = _option(2, "expert episodes replayed in both modes")
    size: int = _option(96, "frame side (pixels)")
    abstract: bool = _option(True, "also make the same attempts in abstract mode (the baseline)")
    workers: int = _option(1, "processes sharing the rooms and episodes")
    out: Path | None = _option(None, "where to write the JSON results (and, beside it, the log of finished units a "
                                     "rerun resumes from)")


@dataclass
class Attempt:
    primitive: str
    target_class: str
    ok: bool
    message: str
    wall_s: float
    sim_s: float
    ik_solves: int
    ik_s: float
    mode: str = "arm"


@dataclass
class Recorder:
    attempts: list[Attempt] = field(default_factory=list)

    def step(self, sim: Simulator, primitive: str, action: str, object_id: str, cls: str) -> bool:
        arm = sim.robot.arm if sim.robot is not None else None
        before = (arm.stats.sim_seconds, sim.robot.ik.stats.solves, sim.robot.ik.stats.seconds) if arm else (0, 0, 0.0)
        start = time.perf_counter()
        ev = sim.step(action, object_id=object_id)
        wall = time.perf_counter() - start
        arm = sim.robot.arm if sim.robot is not None else None  # a slice rebuilt the model: the same stats carry on
        after = (arm.stats.sim_seconds, sim.robot.ik.stats.solves, sim.robot.ik.stats.seconds) if arm else (0, 0, 0.0)
        self.attempts.append(Attempt(primitive, cls, ev.last_action_success, ev.error_message, wall,
                                     after[0] - before[0], after[1] - before[1], after[2] - before[2],
                                     "arm" if arm else "abstract"))
        return ev.last_action_success


def _pose_for(sim: Simulator, object_id: str):
    try:
        return interaction_pose(sim, object_id)
    except PlanningError:
        return None


def _reachable(sim: Simulator, object_ids, n: int):
    """The first ``n`` of ``object_ids`` that have an interaction pose, with it (each pose found only when the
    attempts before it are over, in the state they left)."""
    done = 0
    for oid in object_ids:
        if done == n:
            return
        pose = _pose_for(sim, oid)
        if pose is not None:
            done += 1
            yield oid, pose


def _empty_hand(sim: Simulator, spec) -> None:
    """After an attempt that left something in the hand: start the room again."""
    if sim.held is not None:
        sim.reset(spec, pose=sim.pose)


def bench_scene(sim: Simulator, spec, rng: np.random.Generator, per_scene: int, rec: Recorder) -> None:
    """Every primitive's attempts in one room (the same draws in either mode for the same ``rng`` seed)."""
    sim.reset(spec, seed=0)
    built = sim.built
    loose = [o for o in built.free_qpos if get_class(built.type_of(o)).pickupable and built.type_of(o) not in KNIVES]
    rng.shuffle(loose)
    for oid, pose in _reachable(sim, loose, per_scene):
        sim.teleport(pose)
        cls = built.type_of(oid)
        if rec.step(sim, "pickup", "PickupObject", oid, cls):
            from moca_sim.sim.metadata import receptacle_chain

            came_from = set(receptacle_chain(sim, oid))
            takers = [r for r in built.object_ids if r != oid and cls in get_class(built.type_of(r)).accepts
                      and not (get_class(built.type_of(r)).openable and not sim.states[r].isOpen)]
            takers.sort(key=lambda r: (r in came_from, rng.random()))
            for r in takers[:3]:
                pose = _pose_for(sim, r)
                if pose is not None:
                    sim.teleport(pose)
                    rec.step(sim, "put", "PutObject", r, built.type_of(r))
                    break
        _empty_hand(sim, spec)
        built = sim.built
    doors = sorted({j.object_id for j in built.joints if get_class(built.type_of(j.object_id)).openable})
    rng.shuffle(doors)
    for oid, pose in _reachable(sim, doors, per_scene):
        sim.teleport(pose)
        cls = built.type_of(oid)
        if not sim.states[oid].isOpen:
            if rec.step(sim, "open", "OpenObject", oid, cls):
                rec.step(sim, "close", "CloseObject", oid, cls)
        elif rec.step(sim, "close", "CloseObject", oid, cls):
            rec.step(sim, "open", "OpenObject", oid, cls)
    switches = [o for o in built.object_ids if get_class(built.type_of(o)).toggleable]
    rng.shuffle(switches)
    for oid, pose in _reachable(sim, switches, per_scene):
        sim.teleport(pose)
        action = "ToggleObjectOff" if sim.states[oid].isToggled else "ToggleObjectOn"
        if sim.built.type_of(oid) == "Microwave" and sim.states[oid].isOpen:
            continue
        rec.step(sim, "toggle", action, oid, built.type_of(oid))
    knives = [o for o in built.free_qpos if built.type_of(o) in KNIVES]
    food = [o for o in built.free_qpos if get_class(built.type_of(o)).sliceable and not sim.states[o].isSliced]
    rng.shuffle(food)
    for knife in knives[:1]:
        pose = _pose_for(sim, knife)
        if pose is None or not food:
            continue
        sim.teleport(pose)
        if not rec.step(sim, "pickup", "PickupObject", knife, built.type_of(knife)):
            continue
        for oid, pose in _reachable(sim, food, per_scene):
            sim.teleport(pose)
            rec.step(sim, "slice", "SliceObject", oid, sim.built.type_of(oid))
        _empty_hand(sim, spec)


def replay(sim: Simulator, episode, demo) -> tuple[bool, int, float, float, str]:
    """Run a demonstration's actions and masks: (goal reached, steps that succeeded, wall s, robot sim s,
    first error)."""
    sim.reset(episode.spec, pose=demo.start)
    shape = (sim.config.height, sim.config.width)
    arm0 = sim.robot.arm.stats.sim_seconds if sim.robot else 0.0
    start = time.perf_counter()
    ok_steps, error = 0, ""
    for k, step in enumerate(demo.steps):
        mask = None if step.mask_runs is None else decode_mask(step.mask_runs, shape)
        ev = sim.step(step.action, mask=mask)
        if not ev.last_action_success:
            error = f"step {k} {step.action}: {ev.error_message}"
            break
        ok_steps += 1
    wall = time.perf_counter() - start
    robot = (sim.robot.arm.stats.sim_seconds - arm0) if sim.robot else 0.0
    return goal_conditions(episode.task, sim.metadata()).goal_satisfied, ok_steps, wall, robot, error


def summarise(attempts: list[Attempt]) -> dict:
    """Success rates by primitive and by class, and mean costs, per mode."""
    out: dict = {}
    groups: dict = defaultdict(list)
    for a in attempts:
        groups[(a.mode, a.primitive)].append(a)
    for (mode, prim), items in sorted(groups.items()):
        by_class: dict = defaultdict(lambda: [0, 0])
        for a in items:
            by_class[a.target_class][0] += a.ok
            by_class[a.target_class][1] += 1
        solves = sum(a.ik_solves for a in items)
        out.setdefault(mode, {})[prim] = {
            "attempts": len(items),
            "successes": sum(a.ok for a in items),
            "success_rate": sum(a.ok for a in items) / len(items),
            "by_class": {c: {"ok": v[0], "of": v[1]} for c, v in sorted(by_class.items())},
            "mean_wall_s": float(np.mean([a.wall_s for a in items])),
            "mean_sim_s": float(np.mean([a.sim_s for a in items])),
            "ik_ms_per_solve": 1e3 * sum(a.ik_s for a in items) / max(1, solves),
            "ik_solves_per_attempt": solves / len(items),
            "failures": sorted({a.message for a in items if not a.ok})[:12],
        }
    return out


#: The settings a unit's result depends on: a log made with others is refused.
UNIT_SETTINGS = ("per_scene", "seed", "size", "abstract")
_SIMS: dict[str, Simulator] = {}


def _modes(abstract: bool) -> list[str]:
    return ["arm", "abstract"] if abstract else ["arm"]


def _start_worker(size: int, abstract: bool) -> None:
    """A worker's simulators, one per mode, kept for all its units."""
    for mode in _modes(abstract):
        _SIMS[mode] = Simulator(SimConfig(width=size, height=size, interaction_mode=mode))


def scene_unit(args: Args, k: int) -> dict:
    """Room ``k``'s attempts in every mode, and each mode's wall clock."""
    room = ROOM_TYPES[k % len(ROOM_TYPES)]
    spec = generate_scene(room, args.seed + k)
    rec, wall = Recorder(), {}
    for mode in _modes(args.abstract):
        start = time.perf_counter()
        bench_scene(_SIMS[mode], spec, np.random.default_rng([args.seed, k]), args.per_scene, rec)
        wall[mode] = time.perf_counter() - start
    return {"unit": "scene", "k": k, "scene": spec.scene_id, "wall_s": wall,
            "attempts": [asdict(a) for a in rec.attempts]}


def episode_unit(args: Args, k: int) -> dict:
    """Episode ``k``: the expert's demonstration (abstract mode) replayed in every mode."""
    room = ROOM_TYPES[k % len(ROOM_TYPES)]
    episode = sample_episode(room, scene_seed=args.seed + k, trial_seed=k)
    with Simulator(SimConfig(width=args.size, height=args.size)) as planner:
        planner.reset(episode.spec, seed=episode.start_seed)
        try:
            demo = solve(planner, episode.task)
        except (PlanningError, MocaSimError) as exc:
            return {"unit": "episode", "k": k, "task": str(episode.task), "expert": f"failed: {exc}"}
    row = {"unit": "episode", "k": k, "task": str(episode.task), "task_type": episode.task.task_type,
           "steps": len(demo.steps), "interactions": sum(s.mask_runs is not None for s in demo.steps)}
    for mode in _modes(args.abstract):
        goal, ok_steps, wall, robot, error = replay(_SIMS[mode], episode, demo)
        row[mode] = {"goal": goal, "steps_ok": ok_steps, "wall_s": wall, "robot_sim_s": robot, "error": error}
    if args.abstract:
        row["wall_ratio_arm_over_abstract"] = row["arm"]["wall_s"] / max(1e-9, row["abstract"]["wall_s"])
    return row


def _unit(task: tuple[str, Args, int]) -> dict:
    kind, args, k = task
    return scene_unit(args, k) if kind == "scene" else episode_unit(args, k)


def _log_path(out: Path) -> Path:
    return out.with_name(out.stem + ".units.jsonl")


def read_log(path: Path, args: Args) -> list[dict]:
    """The finished units of a log made with ``args``' settings (none if there is no log); SystemExit if it was
    made with other settings."""
    if not path.is_file():
        return []
    lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    settings = {k: str(getattr(args, k)) for k in UNIT_SETTINGS}
    if lines and lines[0].get("settings") != settings:
        raise SystemExit(f"{path} was made with other settings ({lines[0].get('settings')}, not {settings}); use "
                         "those, or another --out")
    return lines[1:]


def run(args: Args) -> dict:
    """The benchmark; returns the results it prints."""
    if args.workers < 1 or args.scenes < 0 or args.episodes < 0:
        raise SystemExit(f"--workers must be at least 1 and --scenes, --episodes at least 0; got {args.workers}, "
                         f"{args.scenes}, {args.episodes}")
    log = _log_path(args.out) if args.out is not None else None
    units = read_log(log, args) if log is not None else []
    done = {(u["unit"], u["k"]) for u in units}
    todo = [(kind, args, k) for kind, n in (("scene", args.scenes), ("episode", args.episodes)) for k in range(n)
            if (kind, k) not in done]
    if done:
        print(f"{len(done)} units already in {log}; {len(todo)} to run", flush=True)
    if log is not None and not log.exists():
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(json.dumps({"settings": {k: str(getattr(args, k)) for k in UNIT_SETTINGS}}) + "\n")
    pool = None
    try:
        if args.workers > 1:
            pool = multiprocessing.get_context("spawn").Pool(args.workers, _start_worker, (args.size, args.abstract))
            results = pool.imap_unordered(_unit, todo)
        else:
            _start_worker(args.size, args.abstract)
            results = map(_unit, todo)
        for n, unit in enumerate(results, 1):
            units.append(unit)
            if log is not None:
                with log.open("a") as f:
                    f.write(json.dumps(unit) + "\n")
            what = (f"{len(unit['attempts'])} attempts" if unit["unit"] == "scene"
                    else f"goal {unit.get('arm', {}).get('goal')} in arm mode")
            print(f"{n}/{len(todo)}: {unit['unit']} {unit['k']}: {what}", flush=True)
    finally:
        if pool is not None:
            pool.terminate()
        for sim in _SIMS.values():
            sim.close()
        _SIMS.clear()
    result = summary(args, units)
    _print(result)
    if args.out is not None:
        tmp = args.out.with_suffix(".tmp")
        tmp.write_text(json.dumps(result, indent=1))
        tmp.replace(args.out)
    return result


def _stops(replayed: list[dict]) -> dict[str, int]:
    """How many arm-mode replays stopped at each action (the action of their first failed step)."""
    stops: dict[str, int] = defaultdict(int)
    for e in replayed:
        if e["arm"]["error"]:
            stops[e["arm"]["error"].split(":")[0].split()[-1]] += 1
    return dict(stops)


def summary(args: Args, units: list[dict]) -> dict:
    """The tables of the first ``args.scenes`` rooms and ``args.episodes`` episodes of ``units``, in index order."""
    scenes = sorted((u for u in units if u["unit"] == "scene" and u["k"] < args.scenes), key=lambda u: u["k"])
    episodes = sorted((u for u in units if u["unit"] == "episode" and u["k"] < args.episodes), key=lambda u: u["k"])
    attempts = [Attempt(**a) for u in scenes for a in u["attempts"]]
    arm_attempts = [a for a in attempts if a.mode == "arm"]
    wall = {m: sum(u["wall_s"][m] for u in scenes) for m in _modes(args.abstract)}
    replayed = [e for e in episodes if "arm" in e]
    result = {
        "args": {k: str(v) for k, v in vars(args).items()},
        "primitives": summarise(attempts),
        "ik_ms_per_solve": 1e3 * sum(a.ik_s for a in arm_attempts) / max(1, sum(a.ik_solves for a in arm_attempts)),
        "scene_wall_s": wall,
        "episodes": episodes,
        "episode_goals": {m: {"reached": sum(e[m]["goal"] for e in replayed), "of": len(replayed)}
                          for m in _modes(args.abstract)},
        "expert_failed": len(episodes) - len(replayed),
        "arm_replay_stops": dict(sorted(_stops(replayed).items(), key=lambda kv: -kv[1])),
    }
    if args.abstract:
        result["scene_wall_ratio_arm_over_abstract"] = wall["arm"] / max(1e-9, wall["abstract"])
    return result


def _print(result: dict) -> None:
    for mode, prims in result["primitives"].items():
        print(f"\n{mode} mode")
        print(f"{'primitive':10s} {'ok/of':>8s} {'rate':>6s} {'sim s':>7s} {'wall s':>7s} {'IK ms':>6s}  by class")
        for prim, row in prims.items():
            classes = ", ".join(f"{c} {v['ok']}/{v['of']}" for c, v in row["by_class"].items())
            print(f"{prim:10s} {row['successes']:>3d}/{row['attempts']:<4d} {row['success_rate']:6.0%} "
                  f"{row['mean_sim_s']:7.2f} {row['mean_wall_s']:7.2f} {row['ik_ms_per_solve']:6.2f}  {classes}")
            for msg in row["failures"]:
                print(f"{'':12s}- {msg}")
    print(f"\nIK: {result['ik_ms_per_solve']:.3f} ms per QP solve")
    if "scene_wall_ratio_arm_over_abstract" in result:
        print(f"same attempts, arm over abstract wall clock: {result['scene_wall_ratio_arm_over_abstract']:.1f}x "
              f"({result['scene_wall_s']})")
    for row in result["episodes"]:
        print("episode", row)
    goals = ", ".join(f"{m} {g['reached']}/{g['of']}" for m, g in result["episode_goals"].items())
    print(f"\nexpert demonstrations replayed, goal reached: {goals} (the expert failed to plan "
          f"{result['expert_failed']}); arm-mode replays stopped at: {result['arm_replay_stops']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    for f in fields(Args):
        flag, kind = f"--{f.name.replace('_', '-')}", type(f.default) if f.default is not None else Path
        if kind is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default, help=f.metadata["help"])
        else:
            parser.add_argument(flag, type=kind, default=f.default, help=f.metadata["help"])
    run(Args(**vars(parser.parse_args())))


if __name__ == "__main__":
    main()
