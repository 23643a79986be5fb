"""Simulator benchmark: what one step costs against a bare MuJoCo render and against robosuite, and memory.

For 300×300 and 128×128 frames, in Kitchen_0_seen and LivingRoom_0_seen:

  bare        frames/s of ``mujoco.Renderer`` (update_scene + render, no simulator) of the same
              settled scene, drawn with the simulator's look (``SimConfig``'s multisampling and
              curve detail), from the viewpoints the navigation run visits: the baseline, measured
              in the same run so that the ratios do not depend on this machine's speed today
  nav         ``Simulator.step`` steps/s over random MoveAhead/Rotate/Look actions (seeded)
  open/close  steps/s alternating CloseObject/OpenObject by objectId on the nearest openable that
              opens, the agent standing in front of it
  pick/put    steps/s alternating PickupObject/PutObject by objectId: a loose object and the
              receptacle it lies on, both within reach

Each rate is the median of three blocks; each navigation step is timed next to a bare render of
the view it ends at, and every bare frame must equal the simulator's. A step's cost is
printed in bare renders against the targets (a navigation step ≤ 1.1, an interaction step ≤ 4),
with PASS or MISS; ``ok`` counts the steps that succeeded.

Merged geoms: for seed 0 of every room type, the geoms drawn (``mjvScene.ngeom``) and the ms of a
bare render, the scene built with its look-alike boxes merged (the default) and without
(``build_scene(merge_static=False)``), the two renders of each viewpoint taken one after the other.

robosuite: ``Simulator.step`` navigation steps/s in Kitchen_0 against robosuite's Lift
``env.step`` with one camera observation of the same size (Panda, ``agentview``, offscreen EGL),
in alternating rounds, and their ratio against the target (≥ 5×). robosuite needs MuJoCo 3.3,
so it runs in its own environment, ``.venv-robosuite`` at the repository's root, made on first
use (``python -m venv`` and ``pip install robosuite mujoco==3.3.*``); where it cannot be made or
run, the comparison is skipped with the reason (``--no-robosuite`` skips it outright).

Resets: resets/s at 64×64 through ``--rooms`` scenes, ``--rounds`` times; the rounds after the first start
from the simulator's kept compiled models (``moca_sim.sim.simulator.BUILD_CACHE``), against the same rounds
compiling every scene again, in the same run.

Then, in a fresh process at 300×300: peak (VmHWM) and current (VmRSS) resident memory after
building both scenes once, after ``--steps`` random actions and after ``--resets`` scene
resets, then as many again (a leak grows in both; a pool the allocator keeps does not); growth over
50 MB in a phase is flagged.

    python tools/bench_sim.py --quick
    python tools/bench_sim.py
"""

from __future__ import annotations

import moca_sim  # noqa: F401  (chooses MuJoCo's GL backend before mujoco is first imported)

import argparse
import math
import multiprocessing
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from moca_sim.catalog import ROOM_TYPES, get_class
from moca_sim.scene import build_nav_grid, build_scene, generate_scene
from moca_sim.scene.settle import settle
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import INTERACTION, NAVIGATION
from moca_sim.sim.agent import AgentPose
from moca_sim.sim.metadata import instance_boxes
from moca_sim.sim.render import View, set_look
from moca_sim.sim.simulator import SimConfig, Simulator

SIZES = (300, 128)
ROOMS = ("Kitchen", "LivingRoom")
NAV_TARGET, INTERACTION_TARGET = 1.1, 4.0
#: How many times robosuite's Lift camera step rate a navigation step's must be.
ROBOSUITE_TARGET = 5.0
GROWTH_LIMIT_MB = 50.0
BLOCKS = 3
#: Untimed navigation steps and bare renders first (the software rasteriser's first frames are slow).
WARM_UP = 20
#: Share of the memory run's random actions that are navigation (the rest: an interaction on a random object).
NAV_SHARE = 0.8
#: robosuite's own environment, at the repository's root (git ignores it), and what is installed in it.
ROBOSUITE_VENV = Path(__file__).resolve().parents[1] / ".venv-robosuite"
ROBOSUITE_PACKAGES = ("robosuite", "mujoco==3.3.*")
ROBOSUITE_LOG = ROBOSUITE_VENV / "worker.log"
#: The robosuite side of the side-by-side, run by that environment's Python with the frame size as its
#: argument: it makes Lift with one camera observation, prints ``ready``, then for every number n
#: read from stdin steps the env n times with random actions and prints ``seconds <time in env.step>``.
ROBOSUITE_WORKER = r"""
import sys, time
import numpy as np
import robosuite

size = int(sys.argv[1])
env = robosuite.make("Lift", robots="Panda", has_renderer=False, has_offscreen_renderer=True, use_camera_obs=True,
                     camera_names="agentview", camera_heights=size, camera_widths=size)
low, high = env.action_spec
rng = np.random.default_rng(0)
obs = env.reset()
assert obs["agentview_image"].shape == (size, size, 3), obs["agentview_image"].shape
print("ready", flush=True)
for line in sys.stdin:
    seconds = 0.0
    for _ in range(int(line)):
        action = rng.uniform(low, high)
        t0 = time.perf_counter()
        obs, reward, done, info = env.step(action)
        seconds += time.perf_counter() - t0
        if done:
            env.reset()
    print("seconds", seconds, flush=True)
"""


class BareRenderer:
    """A plain ``mujoco.Renderer`` with a free camera, set up as the simulator's: no shadows, and the
    look of ``config`` (multisampling and curve detail are set on the model before the renderer is made,
    as :class:`~moca_sim.sim.render.SceneRenderer` does)."""

    def __init__(self, model: mujoco.MjModel, size: int, config: SimConfig):
        set_look(model, **config.look)
        self.renderer = mujoco.Renderer(model, height=size, width=size)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 1.0

    def render(self, data: mujoco.MjData, view: View) -> np.ndarray:
        """One RGB frame from ``view``."""
        yaw, pitch = math.radians(view.yaw), math.radians(view.pitch)
        forward = (math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch))
        self.camera.lookat[:] = [e + f for e, f in zip(view.eye, forward)]
        self.camera.azimuth, self.camera.elevation = view.yaw, -view.pitch
        self.renderer.update_scene(data, self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def _rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def time_nav_and_bare(sim: Simulator, n: int, seed: int, desc: str) -> tuple[float, float, bool, int]:
    """Median (nav steps/s, bare frames/s) over blocks of ``n`` random navigation steps, each step
    timed next to a bare render of the view it ends at (so that a slow spell of the machine hits
    both alike); whether the bare frames equal the simulator's, and how many steps succeeded."""
    rng = np.random.default_rng(seed)
    bare = BareRenderer(sim.built.model, sim.config.width, sim.config)
    eye_height = sim.config.eye_height
    nav_rates, bare_rates, ok, same = [], [], 0, True
    for _ in range(WARM_UP):
        sim.step(str(rng.choice(NAVIGATION)))
        bare.render(sim.data, sim.pose.view(eye_height))
    with tqdm(total=BLOCKS * n, desc=desc, leave=False, file=sys.stderr) as bar:
        for _ in range(BLOCKS):
            nav_s = bare_s = 0.0
            for action in rng.choice(NAVIGATION, size=n):
                t0 = time.perf_counter()
                event = sim.step(str(action))
                t1 = time.perf_counter()
                frame = bare.render(sim.data, event.pose.view(eye_height))
                t2 = time.perf_counter()
                nav_s, bare_s = nav_s + t1 - t0, bare_s + t2 - t1
                ok += event.last_action_success
                same &= bool(np.array_equal(frame, event.rgb))
                bar.update()
            nav_rates.append(_rate(n, nav_s))
            bare_rates.append(_rate(n, bare_s))
    bare.close()
    return statistics.median(nav_rates), statistics.median(bare_rates), same, ok


def _facing_poses(
    sim: Simulator, lo: np.ndarray, hi: np.ndarray, k: int, reach: float
) -> list[tuple[float, AgentPose]]:
    """(distance, pose) of every grid pose within ``reach`` of instance ``k``'s box (corners ``lo``,
    ``hi``) and facing it, nearest first."""
    out = []
    for cell in sim.grid.cells:
        for rotation in (0, 90, 180, 270):
            pose = AgentPose(cell, rotation)
            eye = pose.eye(sim.config.eye_height)
            dist = float(np.linalg.norm(np.clip(eye, lo[k], hi[k]) - eye))
            to_box = (lo[k] + hi[k])[:2] / 2 - eye[:2]
            if dist <= reach and np.dot(to_box, pose.forward) >= 0.7 * np.linalg.norm(to_box):
                out.append((dist, pose))
    return sorted(out, key=lambda dp: dp[0])


def setup_open_close(sim: Simulator) -> str | None:
    """Stand the agent in front of the nearest openable that opens (left open); return its id."""
    reach = sim.config.visibility_distance
    built = sim.built
    lo, hi = instance_boxes(sim)
    candidates = []
    for oid in dict.fromkeys(j.object_id for j in built.joints):
        k = built.instance_index(oid)
        if get_class(built.object_types[k]).openable and not sim.states[oid].isOpen:
            poses = _facing_poses(sim, lo, hi, k, reach)
            if poses:
                candidates.append((*poses[0], oid))
    for _, pose, oid in sorted(candidates, key=lambda c: c[0])[:10]:
        sim.teleport(pose)
        if sim.step("OpenObject", object_id=oid).last_action_success:
            return oid
    return None


def setup_pick_put(sim: Simulator) -> tuple[str, str] | None:
    """Stand the agent where a loose object and the open receptacle it lies on are both in reach,
    preferring a receptacle small enough that every spot on it is in reach; return (object, receptacle)."""
    reach = sim.config.visibility_distance
    spec, built = sim.spec, sim.built
    lo, hi = instance_boxes(sim)
    candidates = []
    for obj in spec.objects:
        if obj.parent is None or not get_class(obj.object_type).pickupable:
            continue
        rec = spec.instance(obj.parent)
        rec_cls = get_class(rec.object_type)
        if rec_cls.openable or obj.object_type not in rec_cls.accepts:
            continue
        r = built.instance_index(rec.object_id)
        for dist, pose in _facing_poses(sim, lo, hi, built.instance_index(obj.object_id), reach):
            eye = pose.eye(sim.config.eye_height)
            if np.linalg.norm(np.clip(eye, lo[r], hi[r]) - eye) > reach:
                continue
            far = np.linalg.norm(np.maximum(np.abs(lo[r] - eye), np.abs(hi[r] - eye)))
            candidates.append((far > reach, dist, pose, obj.object_id, rec.object_id))
            break
    for _, _, pose, obj, rec in sorted(candidates, key=lambda c: c[:2])[:10]:
        sim.teleport(pose)
        if sim.step("PickupObject", object_id=obj).last_action_success:
            if sim.step("PutObject", object_id=rec).last_action_success:
                return obj, rec
            return None  # it is held now; put failing again would only time failures
    return None


def time_alternating(sim: Simulator, pairs: list[tuple[str, str]], n: int, desc: str) -> tuple[float, str]:
    """Median steps/s of about ``n`` steps cycling through (action, object id) ``pairs``, and
    'succeeded/run'."""
    rates, ok = [], 0
    per_block = max(2, n // BLOCKS)
    for _ in tqdm(range(BLOCKS), desc=desc, leave=False, file=sys.stderr):
        t0 = time.perf_counter()
        for k in range(per_block):
            action, oid = pairs[k % len(pairs)]
            ok += sim.step(action, object_id=oid).last_action_success
        rates.append(_rate(per_block, time.perf_counter() - t0))
    return statistics.median(rates), f"{ok}/{BLOCKS * per_block}"


def _verdict(cost: float, target: float) -> str:
    return "PASS" if cost <= target else "MISS"


def speed_table(specs: dict[str, SceneSpec], frames: int, interactions: int, seed: int) -> None:
    """Print the speed table for every frame size and room."""
    print(
        f"{'size':>7} {'room':>10} {'bare f/s':>8} | {'step':>10} {'steps/s':>8} {'ok':>9} {'cost':>6} "
        f"{'target':>6}  target met  object"
    )
    for size in SIZES:
        for room, spec in specs.items():
            with Simulator(SimConfig(width=size, height=size)) as sim:
                sim.reset(spec, seed=seed)
                nav, bare, same, nav_ok = time_nav_and_bare(sim, frames, seed, f"{room} {size}px nav+bare")
                rows = [
                    (
                        "nav",
                        nav,
                        f"{nav_ok}/{BLOCKS * frames}",
                        NAV_TARGET,
                        "frames equal bare's" if same else "FRAMES DIFFER from bare's",
                    )
                ]
                oid = setup_open_close(sim)
                if oid is None:
                    rows.append(("open/close", None, "", INTERACTION_TARGET, "no openable opens"))
                else:
                    rate, ok = time_alternating(
                        sim, [("CloseObject", oid), ("OpenObject", oid)], interactions, f"{room} {size}px open/close"
                    )
                    rows.append(("open/close", rate, ok, INTERACTION_TARGET, oid))
                pair = setup_pick_put(sim)
                if pair is None:
                    rows.append(("pick/put", None, "", INTERACTION_TARGET, "no loose object to pick up and put back"))
                else:
                    obj, rec = pair
                    rate, ok = time_alternating(
                        sim, [("PickupObject", obj), ("PutObject", rec)], interactions, f"{room} {size}px pick/put"
                    )
                    rows.append(("pick/put", rate, ok, INTERACTION_TARGET, f"{obj} on {rec}"))
            for k, (name, rate, ok, target, note) in enumerate(rows):
                lead = f"{size:>4}px {room:>10} {bare:8.1f}" if k == 0 else f"{'':>7} {'':>10} {'':>8}"
                if rate is None:
                    print(f"{lead} | {name:>10} {'n/a':>8} {'':>9} {'':>6} {target:6.1f}  {'n/a':>10}  {note}")
                else:
                    cost = bare / rate
                    print(
                        f"{lead} | {name:>10} {rate:8.1f} {ok:>9} {cost:6.2f} {target:6.1f}  "
                        f"{_verdict(cost, target):>10}  {note}"
                    )


def _grid_views(spec: SceneSpec, n: int, seed: int, eye_height: float) -> list[View]:
    """``n`` seeded agent viewpoints on the scene's navigation grid: a cell, a rotation and a horizon each."""
    grid = build_nav_grid(spec)
    rng = np.random.default_rng(seed)
    return [AgentPose(grid.cells[int(rng.integers(len(grid.cells)))], int(rng.choice([0, 90, 180, 270])),
                      int(rng.choice([0, 30]))).view(eye_height) for _ in range(n)]


def reset_table(rooms: int, rounds: int, seed: int) -> None:
    """Resets per second at 64×64 through ``rooms`` scenes (seeds 0.. of every room type in turn), ``rounds``
    times: the first round compiles every scene; the later ones start from the simulator's kept copies
    (``BUILD_CACHE``), against the same later rounds with nothing kept (``BUILD_CACHE = 0``), in this run."""
    from moca_sim.sim import simulator as simulator_module

    specs = [generate_scene(ROOM_TYPES[k % len(ROOM_TYPES)], k // len(ROOM_TYPES)) for k in range(rooms)]
    kept = simulator_module.BUILD_CACHE
    rates = {}
    for label, cache in (("kept", kept), ("compiled", 0)):
        simulator_module.BUILD_CACHE = cache
        try:
            with Simulator(SimConfig(width=64, height=64)) as sim:
                for spec in specs:  # the first round: every scene compiled (and kept, where the cache is on)
                    sim.reset(spec, seed=seed)
                start = time.perf_counter()
                for _ in range(rounds - 1):
                    for spec in specs:
                        sim.reset(spec, seed=seed)
                rates[label] = (rounds - 1) * rooms / (time.perf_counter() - start)
        finally:
            simulator_module.BUILD_CACHE = kept
    print(f"\nresets/s at 64x64 over {rooms} rooms, rounds 2..{rounds}: compiled each time {rates['compiled']:.1f}, "
          f"from the kept models (BUILD_CACHE {kept}) {rates['kept']:.1f}: {rates['kept'] / rates['compiled']:.2f}x")


def merge_table(frames: int, seed: int) -> None:
    """Print, for every frame size and room type (seed 0), the geoms drawn and the median ms of a bare render
    of the settled scene built without and with merged geoms, over ``frames`` viewpoints, each drawn by both
    one after the other (in turns, the first alternating)."""
    print("\ngeoms drawn and bare render ms, built without -> with merged geoms (build_scene(merge_static=...)):")
    print(f"{'size':>7} {'room':>10} {'geoms drawn':>12} {'render ms':>16} {'ratio':>6}")
    for size in SIZES:
        config = SimConfig(width=size, height=size)
        for room in ROOM_TYPES:
            spec = generate_scene(room, 0)
            views = _grid_views(spec, WARM_UP + frames, seed, config.eye_height)
            scenes = []
            for merge in (False, True):
                built = build_scene(spec, merge_static=merge)
                data = mujoco.MjData(built.model)
                mujoco.mj_forward(built.model, data)
                settle(built.model, data)
                scenes.append((BareRenderer(built.model, size, config), data))
            seconds: list[list[float]] = [[], []]
            for k, view in enumerate(tqdm(views, desc=f"{room} {size}px merged or not", leave=False, file=sys.stderr)):
                for m in (0, 1) if k % 2 == 0 else (1, 0):
                    bare, data = scenes[m]
                    t0 = time.perf_counter()
                    bare.render(data, view)
                    if k >= WARM_UP:
                        seconds[m].append(time.perf_counter() - t0)
            drawn = [bare.renderer.scene.ngeom for bare, _ in scenes]
            plain, merged = (1e3 * statistics.median(t) for t in seconds)
            for bare, _ in scenes:
                bare.close()
            print(
                f"{size:>5}px {room:>10} {drawn[0]:>5} -> {drawn[1]:<4} {plain:7.2f} -> "
                f"{merged:<6.2f} {merged / plain:6.2f}"
            )


def robosuite_python() -> tuple[Path | None, str]:
    """The Python of robosuite's environment (:data:`ROBOSUITE_VENV`), made on first use; or None and why it
    cannot be had."""
    python = ROBOSUITE_VENV / "bin" / "python"
    probe = [
        str(python),
        "-c",
        "import mujoco, robosuite; assert mujoco.__version__.startswith('3.3.'), mujoco.__version__",
    ]
    if python.exists() and subprocess.run(probe, check=False, capture_output=True).returncode == 0:
        return python, ""
    print(
        f"making {ROBOSUITE_VENV} (pip install {' '.join(ROBOSUITE_PACKAGES)}); this takes minutes once",
        file=sys.stderr,
    )
    for command in ([sys.executable, "-m", "venv", str(ROBOSUITE_VENV)],
                    [str(python), "-m", "pip", "install", "--quiet", *ROBOSUITE_PACKAGES], probe):
        run = subprocess.run(command, check=False, capture_output=True, text=True)
        if run.returncode != 0:
            lines = (run.stderr or run.stdout).strip().splitlines()
            return None, f"`{' '.join(command)}` failed: {lines[-1] if lines else f'exit status {run.returncode}'}"
    return python, ""


class RobosuiteFailed(RuntimeError):
    """robosuite's worker could not start or stopped early; the message is the last line of its stderr."""


class RobosuiteLift:
    """robosuite's Lift with one ``size``² camera observation, in a process of robosuite's environment
    (:data:`ROBOSUITE_WORKER`), stepped on request. Its stderr goes to :data:`ROBOSUITE_LOG`, read back if it fails."""

    def __init__(self, python: Path, size: int):
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        env.update(MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
        with open(ROBOSUITE_LOG, "w") as log:  # the worker keeps its own handle
            self.proc = subprocess.Popen([str(python), "-c", ROBOSUITE_WORKER, str(size)], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, stderr=log, text=True, env=env)
        self._expect("ready")

    def _expect(self, word: str) -> str:
        """The rest of the worker's next stdout line that starts with ``word`` (other lines are its libraries'
        chatter)."""
        for line in self.proc.stdout:
            if line.startswith(word):
                return line[len(word):].strip()
        self.proc.wait()
        lines = ROBOSUITE_LOG.read_text().strip().splitlines()
        raise RobosuiteFailed(f"the robosuite worker ended (exit status {self.proc.returncode}): "
                              f"{lines[-1] if lines else 'no message'}")

    def time_steps(self, n: int) -> float:
        """Seconds that ``n`` random-action ``env.step`` calls took (resets not counted)."""
        self.proc.stdin.write(f"{n}\n")
        self.proc.stdin.flush()
        return float(self._expect("seconds"))

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def side_by_side(python: Path, spec: SceneSpec, size: int, steps: int, seed: int) -> tuple[float, float]:
    """Median (navigation steps/s, robosuite Lift steps/s) at ``size``² over three rounds of ``steps`` each,
    in turns."""
    lift = RobosuiteLift(python, size)
    rng = np.random.default_rng(seed)
    nav_rates, lift_rates = [], []
    try:
        with Simulator(SimConfig(width=size, height=size)) as sim:
            sim.reset(spec, seed=seed)
            for action in rng.choice(NAVIGATION, size=WARM_UP):
                sim.step(str(action))
            lift.time_steps(WARM_UP)  # robosuite's controllers compile on their first steps
            for _ in tqdm(range(BLOCKS), desc=f"{size}px nav and robosuite Lift", leave=False, file=sys.stderr):
                t0 = time.perf_counter()
                for action in rng.choice(NAVIGATION, size=steps):
                    sim.step(str(action))
                nav_rates.append(_rate(steps, time.perf_counter() - t0))
                lift_rates.append(_rate(steps, lift.time_steps(steps)))
    finally:
        lift.close()
    return statistics.median(nav_rates), statistics.median(lift_rates)


def robosuite_table(steps: int, seed: int) -> None:
    """Print, for every frame size, :func:`side_by_side`'s rates and their ratio against :data:`ROBOSUITE_TARGET`,
    or why robosuite could not be run."""
    python, why = robosuite_python()
    if python is None:
        print(f"\nrobosuite side-by-side skipped: {why}")
        return
    print(
        "\nnavigation steps/s in Kitchen_0 against robosuite Lift's with one camera observation of the same size, "
        "in turns:"
    )
    print(f"{'size':>7} {'nav steps/s':>11} {'Lift steps/s':>12} {'ratio':>6} {'target':>6}  target met")
    spec = generate_scene("Kitchen", 0)
    for size in SIZES:
        try:
            nav, lift = side_by_side(python, spec, size, steps, seed)
        except RobosuiteFailed as exc:
            print(f"robosuite side-by-side skipped: {exc}")
            return
        ratio = nav / lift
        print(
            f"{size:>5}px {nav:11.1f} {lift:12.1f} {ratio:6.2f} {ROBOSUITE_TARGET:6.1f}  "
            f"{'PASS' if ratio >= ROBOSUITE_TARGET else 'MISS':>10}"
        )


def _memory_mb() -> tuple[float, float]:
    """(peak, current) resident memory of this process in MB, from /proc/self/status.

    VmHWM rather than ``getrusage``'s ru_maxrss: Linux carries ru_maxrss over from the parent
    across fork and exec, so a spawned worker would report its parent's peak.
    """
    fields = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            fields[key] = value
    return int(fields["VmHWM"].split()[0]) / 1024, int(fields["VmRSS"].split()[0]) / 1024


def memory_run(steps: int, resets: int, seed: int) -> list[tuple[str, float, float]]:
    """(phase, peak MB, current MB) of one 300×300 simulator: after both scenes are built once
    (warming the mesh and texture caches), after ``steps`` random actions, after ``resets`` resets
    and after as many again."""
    specs = [generate_scene(room, 0) for room in ROOMS]
    rows = []
    rng = np.random.default_rng(seed)
    with Simulator(SimConfig(width=300, height=300)) as sim:
        for spec in specs:
            sim.reset(spec, seed=seed)
        rows.append(("after warm-up", *_memory_mb()))
        ids = sim.built.object_ids
        for _ in tqdm(range(steps), desc="memory: random steps", leave=False, file=sys.stderr):
            if rng.random() < NAV_SHARE:
                sim.step(str(rng.choice(NAVIGATION)))
            else:
                sim.step(str(rng.choice(INTERACTION)), object_id=ids[int(rng.integers(len(ids)))])
        rows.append((f"after {steps} steps", *_memory_mb()))
        for half in (1, 2):  # a second run of resets tells a leak (it grows again) from a bounded pool (it does not)
            for k in tqdm(range(resets), desc="memory: resets", leave=False, file=sys.stderr):
                sim.reset(specs[k % len(specs)], seed=seed + k)
            rows.append((f"after {half * resets} resets", *_memory_mb()))
    return rows


def memory_table(steps: int, resets: int, seed: int) -> None:
    """Run :func:`memory_run` in a fresh process and print its figures."""
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = pool.submit(memory_run, steps, resets, seed).result()
    print(f"\nmemory of one simulator process at 300x300 (the resets alternate {' and '.join(ROOMS)}):")
    print(f"{'phase':>22} {'peak MB':>8} {'RSS MB':>8} {'growth MB':>10}")
    for k, (phase, peak, current) in enumerate(rows):
        growth = "" if k == 0 else f"{current - rows[k - 1][2]:+10.1f}"
        flag = "  GROWS (> 50 MB)" if k and current - rows[k - 1][2] > GROWTH_LIMIT_MB else ""
        print(f"{phase:>22} {peak:8.1f} {current:8.1f} {growth:>10}{flag}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--frames",
        type=int,
        default=150,
        help="navigation steps and bare renders per timed block, viewpoints of the "
        "merged-geoms table, steps per robosuite round (default 150)",
    )
    ap.add_argument("--interactions", type=int, default=30, help="interaction steps timed per kind (default 30)")
    ap.add_argument("--steps", type=int, default=5000, help="random actions of the memory run (default 5000)")
    ap.add_argument("--resets", type=int, default=50, help="scene resets of the memory run (default 50)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the agent's start and the random actions (default 0)")
    ap.add_argument("--rooms", type=int, default=8, help="scenes of the reset table (default 8)")
    ap.add_argument("--rounds", type=int, default=4, help="rounds through them (default 4; the first compiles)")
    ap.add_argument(
        "--quick", action="store_true",
        help="a short smoke run: 30 frames, 6 interactions, 200 steps, 3 resets, 4 rooms twice",
    )
    ap.add_argument("--no-robosuite", action="store_true", help="skip the side-by-side with robosuite's Lift")
    args = ap.parse_args()
    if args.quick:
        args.frames, args.interactions, args.steps, args.resets, args.rooms, args.rounds = 30, 6, 200, 3, 4, 2

    print(f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}; cost = one step's time in bare renders of the same frame size, "
          "scene and look")
    specs = {room: generate_scene(room, 0) for room in ROOMS}
    speed_table(specs, args.frames, args.interactions, args.seed)
    merge_table(args.frames, args.seed)
    reset_table(args.rooms, args.rounds, args.seed)
    if not args.no_robosuite:
        robosuite_table(args.frames, args.seed)
    memory_table(args.steps, args.resets, args.seed)


if __name__ == "__main__":
    main()
