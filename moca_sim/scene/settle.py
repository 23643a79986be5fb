"""Settling: run the physics from a freshly built scene until every free object is at rest."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class SettleReport:
    """How settling went: simulated seconds, steps, and the fastest free body at the end (m/s)."""

    sim_time: float
    steps: int
    max_speed: float
    at_rest: bool


def free_positions(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(N, 3) positions of every free joint's body."""
    free = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    adr = model.jnt_qposadr[free][:, None] + np.arange(3)
    return data.qpos[adr].reshape(-1, 3)


def settle(model: mujoco.MjModel, data: mujoco.MjData, max_time: float = 3.0, tol: float = 0.005,
           min_time: float = 0.2, window: float = 0.1) -> SettleReport:
    """Step until no free body moves faster than ``tol`` m/s on average over ``window`` seconds
    (after ``min_time``), at most ``max_time``.

    Speed is measured as displacement over the window rather than instantaneous velocity, so
    that contact chatter of a body that stays put (a towel on its bar) counts as rest.
    """
    chunk = max(1, int(round(window / model.opt.timestep)))
    limit = int(round(max_time / model.opt.timestep))
    least = int(round(min_time / model.opt.timestep))
    steps, speed = 0, 0.0
    before = free_positions(model, data).copy()
    while steps < limit:
        mujoco.mj_step(model, data, nstep=chunk)
        steps += chunk
        after = free_positions(model, data).copy()
        speed = float(np.linalg.norm(after - before, axis=1).max(initial=0.0)) / (chunk * model.opt.timestep)
        before = after
        if steps >= least and speed < tol:
            break
    data.qvel[:] = 0.0
    data.qacc_warmstart[:] = 0.0
    mujoco.mj_forward(model, data)
    return SettleReport(steps * model.opt.timestep, steps, speed, speed < tol)


def build_settled(spec):
    """Build ``spec`` (a SceneSpec) and settle it: returns (BuiltScene, MjData, SettleReport)."""
    from moca_sim.scene.builder import build_scene, set_initial_joints

    built = build_scene(spec)
    data = mujoco.MjData(built.model)
    set_initial_joints(built, data)
    mujoco.mj_forward(built.model, data)
    return built, data, settle(built.model, data)
