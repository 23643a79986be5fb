"""House benchmark: generation and build time, physical validity, reachability, and what a step costs.

For each house size (``--sizes``, default 2 4 6 8 rooms) over ``--seeds`` seeds of both style
splits: the median and slowest time to generate a house and to build + settle it, its rooms,
instances and geoms, and how many houses fail each check: a free object penetrating another body
by more than 5 mm, one below the floor or outside the house, one drifting more than 1 cm over
2 s, a door or drawer that cannot sweep its range (``moca_sim.scene.validate``), a room the
navigation grid (every door open) does not reach, a door way the agent cannot walk through
(``moca_sim.scene.house.check_house``), a door that once opened does not join its two rooms on the
grid (the other doors as the house starts), one that shut does not block its door way, and any that
raised; with how many doors the houses have and how many start open.

Then the cost of a navigation step (``Simulator.step`` of a random MoveAhead / Rotate / Look, its
frame rendered) in ``--step-houses`` 6-room houses against single rooms of each of ALFRED's four
types (the same seeds), measured in the same run in alternating rounds, since these machines are
noisy; the house is also timed with culling off (``SceneRenderer.cull = False``: every room drawn),
to show what culling saves. The target is a house step at most 1.5× the rooms' median step.

    python tools/bench_houses.py --seeds 40
    python tools/bench_houses.py --seeds 4 --step-houses 2 --steps 60    # a quick look
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import statistics
import time

import numpy as np
from tqdm import tqdm

from moca_sim.catalog import ROOM_TYPES
from moca_sim.scene import build_nav_grid, build_settled, generate_scene
from moca_sim.scene.doors import doors, doorway_of
from moca_sim.scene.house import check_house, generate_house
from moca_sim.scene.navgrid import open_nav_grid
from moca_sim.scene.validate import validate
from moca_sim.sim.simulator import SimConfig, Simulator

CHECKS = ("penetrating", "below_floor", "drifting", "blocked_joints", "unreachable", "blocked_door",
          "impassable_door", "leaky_door", "error")
NAV = ("MoveAhead", "MoveAhead", "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown")
TARGET = 1.5


def check_one(rooms: int, seed: int, split: str, physics: bool) -> dict:
    """Generate, build, settle and check one house; its timings, sizes and failed checks."""
    out = {"bad": dict.fromkeys(CHECKS, 0)}
    try:
        t0 = time.perf_counter()
        spec = generate_house(seed, rooms, split)
        t1 = time.perf_counter()
        built, data, _ = build_settled(spec)
        t2 = time.perf_counter()
    except Exception as exc:  # a house that cannot be made is a failure to count, not the end of the run
        out["bad"]["error"] = 1
        out["message"] = f"House{rooms}_{seed}_{split}: {type(exc).__name__}: {exc}"
        return out
    out.update(gen=t1 - t0, build=t2 - t1, instances=len(spec.instances), geoms=built.model.ngeom)
    grid = open_nav_grid(spec)
    house = check_house(spec, grid)
    out["bad"]["unreachable"] = int(bool(house.unreachable_rooms))
    out["bad"]["blocked_door"] = int(bool(house.blocked_doorways))
    out["cells"] = len(grid.cells)
    out["doors"] = len(doors(spec))
    out["open"] = sum(bool(d.state.get("isOpen")) for d in doors(spec))
    out["bad"]["impassable_door"], out["bad"]["leaky_door"] = door_checks(spec)
    if physics:
        report = validate(built, data)
        for key in ("penetrating", "drifting", "blocked_joints"):
            out["bad"][key] = int(bool(getattr(report, key)))
        out["bad"]["below_floor"] = int(bool(report.below_floor or report.outside))
        out["penetrations"] = len(report.penetrating)
    return out


def door_checks(spec) -> tuple[int, int]:
    """How many of a house's doors, once opened (the others as the house starts), leave their door way
    impassable (its two rooms not joined through it on the grid), and how many, shut, do not block it."""
    impassable = leaky = 0
    for door in doors(spec):
        rooms = doorway_of(spec, door.object_id).rooms
        if rooms in check_house(spec, build_nav_grid(spec, doors={door.object_id: True})).blocked_doorways:
            impassable += 1
        if rooms not in check_house(spec, build_nav_grid(spec, doors={door.object_id: False})).blocked_doorways:
            leaky += 1
    return impassable, leaky


def table(args) -> list[str]:
    """The generation and validity table, one row per house size; returns the messages of houses that failed."""
    print(f"{'rooms':>5} {'houses':>6} {'gen ms':>7} {'max':>6} {'build+settle ms':>15} {'max':>6} "
          f"{'instances':>9} {'geoms':>5} {'cells':>5} {'doors':>5} {'open':>4} | "
          + " ".join(f"{c:>12}" for c in CHECKS))
    messages = []
    for rooms in args.sizes:
        rows = [check_one(rooms, seed, split, not args.no_validate)
                for seed, split in tqdm([(s, sp) for s in range(args.seeds) for sp in args.splits],
                                        desc=f"{rooms} rooms", leave=False)]
        good = [r for r in rows if "gen" in r]
        messages += [r["message"] for r in rows if "message" in r]
        bad = {c: sum(r["bad"][c] for r in rows) for c in CHECKS}
        med = statistics.median
        if good:
            print(f"{rooms:5d} {len(rows):6d} {med(r['gen'] for r in good) * 1e3:7.0f} "
                  f"{max(r['gen'] for r in good) * 1e3:6.0f} {med(r['build'] for r in good) * 1e3:15.0f} "
                  f"{max(r['build'] for r in good) * 1e3:6.0f} {med(r['instances'] for r in good):9.0f} "
                  f"{med(r['geoms'] for r in good):5.0f} {med(r['cells'] for r in good):5.0f} "
                  f"{sum(r['doors'] for r in good):5d} {sum(r['open'] for r in good):4d} | "
                  + " ".join(f"{bad[c]:12d}" for c in CHECKS))
        elif rows:
            print(f"{rooms:5d} {len(rows):6d} every house failed | " + " ".join(f"{bad[c]:12d}" for c in CHECKS))
        if rows and not args.no_validate:
            print(f"{'':>5} penetrations in all: {sum(r.get('penetrations', 0) for r in good)}")
    return messages


def walk(sim: Simulator, spec, steps: int, seed: int, cull: bool = True) -> list[float]:
    """Seconds per step of ``steps`` random navigation actions from a seeded start."""
    sim.reset(spec, seed=seed)
    sim.renderer.cull = cull
    rng = np.random.default_rng(seed)
    times = []
    for _ in range(steps):
        action = NAV[int(rng.integers(len(NAV)))]
        t = time.perf_counter()
        sim.step(action)
        times.append(time.perf_counter() - t)
    sim.renderer.cull = True
    return times


def step_costs(args) -> None:
    """The navigation step in 6-room houses against single rooms, in alternating rounds."""
    houses = [generate_house(seed, 6, "seen") for seed in range(args.step_houses)]
    rooms = {rt: [generate_scene(rt, seed, "seen") for seed in range(args.step_houses)] for rt in ROOM_TYPES}
    times: dict[str, list[float]] = {"house": [], "house, no culling": [], **{rt: [] for rt in ROOM_TYPES}}
    drawn: dict[str, list[int]] = {k: [] for k in times}
    with Simulator(SimConfig(width=args.size, height=args.size)) as sim:
        for k in tqdm(range(args.step_houses), desc="steps", leave=False):
            for rnd in range(args.rounds):
                seed = 1000 * k + rnd
                times["house"] += walk(sim, houses[k], args.steps, seed)
                drawn["house"].append(sim.renderer.scene.ngeom)
                times["house, no culling"] += walk(sim, houses[k], args.steps, seed, cull=False)
                drawn["house, no culling"].append(sim.renderer.scene.ngeom)
                for rt in ROOM_TYPES:
                    times[rt] += walk(sim, rooms[rt][k], args.steps, seed)
                    drawn[rt].append(sim.renderer.scene.ngeom)
    med = {k: statistics.median(v) for k, v in times.items()}
    room = statistics.median(med[rt] for rt in ROOM_TYPES)
    print(f"\nnavigation step at {args.size}x{args.size} ({args.step_houses} houses and rooms, "
          f"{args.rounds} x {args.steps} steps each):")
    print(f"{'scene':>20} {'ms/step':>8} {'x rooms':>8} {'geoms drawn':>11}")
    for key, value in med.items():
        print(f"{key:>20} {value * 1e3:8.2f} {value / room:8.2f} {statistics.median(drawn[key]):11.0f}")
    ratio = med["house"] / room
    print(f"6-room house step / single-room step (median of the four types): {ratio:.2f}x, target <= {TARGET}x: "
          f"{'PASS' if ratio <= TARGET else 'MISS'} (the houses' {sum(len(doors(h)) for h in houses)} doors as they "
          f"start, {sum(bool(d.state.get('isOpen')) for h in houses for d in doors(h))} open)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=40, help="seeds per house size and split (default 40)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 6, 8], help="house sizes in rooms (default 2 4 6 8)")
    ap.add_argument("--splits", nargs="+", default=["seen", "unseen"], help="style splits (default seen unseen)")
    ap.add_argument("--no-validate", action="store_true", help="skip the physical checks (time and reachability only)")
    ap.add_argument("--step-houses", type=int, default=4, help="6-room houses (and rooms) whose steps are timed")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds per house (default 2)")
    ap.add_argument("--steps", type=int, default=100, help="random navigation steps per round (default 100)")
    ap.add_argument("--size", type=int, default=300, help="frame size in pixels (default 300)")
    args = ap.parse_args()
    messages = table(args)
    for message in messages:
        print(message)
    if args.step_houses > 0:
        step_costs(args)


if __name__ == "__main__":
    main()
