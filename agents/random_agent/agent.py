"""The random agent: the floor of every results table.

Each step it draws one of ALFRED's twelve actions uniformly (never ``Stop``: its episodes end at
the failure or step limit); an interaction gets a disc-shaped mask of radius ``MASK_RADIUS`` (of
the frame's shorter side) at a uniformly drawn point, so it acts on whatever lies there. Its
draws come from ``seed`` and the task id, so an evaluation repeats exactly.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from moca_sim.eval.agent import AgentAction, EpisodeStart, Observation
from moca_sim.sim.actions import INTERACTION, NAVIGATION

MASK_RADIUS = 0.1
CHOICES = NAVIGATION + INTERACTION


class RandomAgent:
    """Uniformly random actions and masks, seeded per episode."""

    def __init__(self, seed: int = 0, data: Path | None = None):
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self, start: EpisodeStart) -> None:
        self.rng = np.random.default_rng([self.seed, zlib.crc32(start.task_id.encode()), start.subgoal])

    def act(self, observation: Observation) -> AgentAction:
        action = str(CHOICES[int(self.rng.integers(len(CHOICES)))])
        if action not in INTERACTION:
            return AgentAction(action)
        h, w = observation.rgb.shape[:2]
        cy, cx = self.rng.uniform(0, h), self.rng.uniform(0, w)
        ys, xs = np.ogrid[:h, :w]
        return AgentAction(action, (ys - cy) ** 2 + (xs - cx) ** 2 <= (MASK_RADIUS * min(h, w)) ** 2)
