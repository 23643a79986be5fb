"""Reading trajectory files in ALFRED's ``traj_data.json`` format (real ALFRED files and moca_sim's).

:func:`read_traj` parses a file into plain records: the task, the high-level plan, the
low-level actions with their decoded interaction masks, the images and the language.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from moca_sim.data.rle import decode_mask
from moca_sim.errors import InvalidValueError
from moca_sim.sim.actions import canonical_action

FRAME = (300, 300)


@dataclass(frozen=True)
class LowAction:
    """One low-level step: the canonical action, its subgoal, its target objectId, and its mask runs."""

    action: str
    high_idx: int
    object_id: str | None
    mask_runs: list | None

    def mask(self, shape: tuple[int, int] = FRAME) -> np.ndarray | None:
        """The interaction mask (None for navigation)."""
        return None if self.mask_runs is None else decode_mask(self.mask_runs, shape)


@dataclass(frozen=True)
class Trajectory:
    """The parts of a ``traj_data.json`` an agent and the evaluation need."""

    task_id: str
    task_type: str
    pddl_params: dict
    high_pddl: list[dict]
    low_actions: list[LowAction]
    images: list[dict]
    annotations: list[dict]
    scene: dict = field(default_factory=dict)

    @property
    def subgoals(self) -> list[str]:
        """The high-level actions (``GotoLocation``, ``PickupObject``, ...), in order."""
        return [h["discrete_action"]["action"] for h in self.high_pddl]


def _require(data: dict, path: str):
    node = data
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise InvalidValueError(f"traj_data.json lacks {path!r}")
        node = node[key]
    return node


def parse_traj(data: dict) -> Trajectory:
    """A :class:`Trajectory` from a parsed ``traj_data.json``; a missing key is named in the error."""
    low = []
    for step in _require(data, "plan.low_actions"):
        api, disc = step["api_action"], step["discrete_action"]
        args = disc.get("args") or {}
        low.append(LowAction(canonical_action(disc["action"]), int(step["high_idx"]), api.get("objectId"),
                             args.get("mask") if isinstance(args, dict) else None))
    return Trajectory(
        task_id=_require(data, "task_id"),
        task_type=_require(data, "task_type"),
        pddl_params=_require(data, "pddl_params"),
        high_pddl=_require(data, "plan.high_pddl"),
        low_actions=low,
        images=data.get("images", []),
        annotations=_require(data, "turk_annotations.anns"),
        scene=_require(data, "scene"),
    )


def read_traj(path: str | Path) -> Trajectory:
    """Read one ``traj_data.json``."""
    return parse_traj(json.loads(Path(path).read_text()))
