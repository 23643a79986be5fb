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


def free_speeds(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Linear speed of every free joint's body, and angular speed × 0.1 m, whichever is larger."""
    free = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    if free.size == 0:
        return np.zeros(0)
    adr = model.jnt_dofadr[free][:, None] + np.arange(6)
    v = data.qvel[adr]
    return np.maximum(np.linalg.norm(v[:, :3], axis=1), 0.1 * np.linalg.norm(v[:, 3:], axis=1))


def settle(model: mujoco.MjModel, data: mujoco.MjData, max_time: float = 3.0, tol: float = 0.005,
           min_time: float = 0.2, chunk: int = 25) -> SettleReport:
    """Step until all free bodies move slower than ``tol`` m/s (after ``min_time``), at most ``max_time``."""
    steps, limit = 0, int(round(max_time / model.opt.timestep))
    least = int(round(min_time / model.opt.timestep))
    speed = 0.0
    while steps < limit:
        mujoco.mj_step(model, data, nstep=chunk)
        steps += chunk
        speeds = free_speeds(model, data)
        speed = float(speeds.max()) if speeds.size else 0.0
        if steps >= least and speed < tol:
            break
    data.qvel[:] = 0.0
    data.qacc_warmstart[:] = 0.0
    mujoco.mj_forward(model, data)
    return SettleReport(steps * model.opt.timestep, steps, speed, speed < tol)


def build_settled(spec):
    """Build ``spec`` (a SceneSpec) and settle it: returns (BuiltScene, MjData, SettleReport)."""
    from moca_sim.scene.builder import build_scene

    built = build_scene(spec)
    data = mujoco.MjData(built.model)
    mujoco.mj_forward(built.model, data)
    return built, data, settle(built.model, data)
