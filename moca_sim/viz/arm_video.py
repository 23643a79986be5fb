"""An arm-mode trial as the robot carries it out: the trial replayed in arm mode, filmed while the arm moves.

A trial's own video (:mod:`moca_sim.viz.trial_video`) has one frame per action, so an interaction that the
arm spends ten simulated seconds on is one cut. :func:`arm_trial_video` replays the trial in the mode it was
recorded in (it must be arm mode) and, through the arm's observer (:meth:`moca_sim.sim.arm_mode.ArmMode.watch`),
draws a frame every ``1 / fps`` seconds of simulated motion as well as one per navigation step: the
egocentric view on the left, on the right a view from behind and above the robot (stepped in towards the
robot until it stands over a free grid cell, so that it is not drawn from inside a wall). Each frame is
captioned with the goal, the action and, at its end, its outcome.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from moca_sim.data.alfred_format import read_traj
from moca_sim.errors import InvalidValueError
from moca_sim.sim.render import View
from moca_sim.viz.video import annotate, write_video

#: How far behind the robot (metres, the first that stands over a free grid cell), how high and how steeply
#: down (degrees) the chase camera looks.
CHASE_BACK, CHASE_HEIGHT, CHASE_PITCH = (1.2, 0.9, 0.6, 0.3, 0.0), 2.1, 40.0


def chase_view(sim) -> View:
    """A view from behind and above the agent, looking where it looks, from over a free grid cell."""
    x, y = sim.pose.position
    yaw = 90.0 - sim.pose.rotation
    forward = np.array([math.cos(math.radians(yaw)), math.sin(math.radians(yaw))])
    step = sim.grid.step
    for back in CHASE_BACK:
        px, py = np.array([x, y]) - back * forward
        if (round(px / step), round(py / step)) in sim.grid:
            break
    return View((float(px), float(py), CHASE_HEIGHT), yaw, CHASE_PITCH)


def arm_trial_video(trial: str | Path, out: str | Path | None = None, fps: float = 10, annotation: int = 0) -> Path:
    """Write ``<trial>/arm_video.mp4`` (or ``out``) of an arm-mode trial replayed from its actions and masks
    (see the module doc); the path written. A trial recorded in abstract mode is refused by name."""
    from moca_sim.data.trajectory import load_episode, replay_config
    from moca_sim.sim.simulator import Simulator

    trial = Path(trial)
    traj = read_traj(trial / "traj_data.json")
    if traj.interaction_mode != "arm":
        raise InvalidValueError(f"{trial} was recorded in {traj.interaction_mode} mode: it has no arm motion to film "
                                "(its own video: moca_sim.viz.trial_video)")
    if fps <= 0:
        raise InvalidValueError(f"fps must be positive, got {fps}")
    episode, start = load_episode(traj)
    goal = traj.annotations[annotation % len(traj.annotations)].task_desc if traj.annotations else str(episode.task)
    frames: list[np.ndarray] = []
    with Simulator(replay_config(traj)) as sim:
        caption = {"text": "start"}

        def shoot(ok: bool | None = None) -> None:
            ego = sim.renderer.rgb(sim.data, sim.pose.view(sim.config.eye_height))
            chase = sim.renderer.rgb(sim.data, chase_view(sim))
            frames.append(annotate(np.concatenate([ego, chase], axis=1), [f"Goal: {goal}", caption["text"]], ok))

        clock = {"next": 0.0}

        def observe(arm) -> None:
            if arm.stats.sim_seconds >= clock["next"]:
                clock["next"] = arm.stats.sim_seconds + 1.0 / fps
                shoot()

        sim.reset(episode.spec, pose=start)
        sim.robot.watch(observe)
        shoot()
        for k, step in enumerate(traj.expert().low_actions):
            caption["text"] = f"{k}: {step.action}"
            event = sim.step(step.action, mask=step.mask(traj.frame_size))
            shoot(event.last_action_success)
            if not event.last_action_success:
                caption["text"] = f"{k}: {step.action} failed: {event.error_message}"
                shoot(False)
                break
        sim.robot.watch(None)
    return write_video(Path(out) if out else trial / "arm_video.mp4", frames, fps=fps)
