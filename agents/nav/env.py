"""The environment the navigation trainers use, and the shortest-path teacher.

:class:`EnvConfig` makes ``MocaSim/VDN-v0`` (unchanged: its own episode sampler, reward and metrics) with
the scenes of a split: its floor plans' seeds (:data:`moca_sim.data.splits.SCENE_SEEDS`, or
``scene_seeds``), its room types (or, with ``rooms``, houses of that many rooms), frame size, episode
cap and instruction style. Training draws from ``train`` (or another split's seeds); validation and the
results table from ``valid_seen`` and ``valid_unseen``.

:func:`teacher_action` is the shortest-path teacher at any state, as R2R's: the first action of a shortest
path from the agent's pose to the goal (:func:`moca_sim.tasks.navigation.shortest_path`, walked by
:func:`~moca_sim.tasks.navigation.path_actions`), ``Stop`` at a goal cell, and first a tilt back to the
episode's starting horizon if the agent looked up or down. It never asks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import gymnasium

from moca_sim.errors import InvalidValueError

#: The Gymnasium id (:mod:`moca_sim.envs`).
ENV_ID = "MocaSim/VDN-v0"


@dataclass(frozen=True)
class EnvConfig:
    """How to make the environment: ``split`` (whose scene seeds episodes are drawn from), ``room_types``
    (None: all), ``scene_seeds`` ((start, stop); None: the split's), ``rooms`` (houses of that many rooms
    instead of single rooms; None: rooms), frame ``size``, ``max_steps`` per episode, ``instruction_style``."""

    split: str = "train"
    room_types: tuple[str, ...] | None = None
    scene_seeds: tuple[int, int] | None = None
    rooms: int | None = None
    size: int = 64
    max_steps: int = 60
    instruction_style: str = "dialog"

    def __post_init__(self) -> None:
        if self.room_types is not None:
            object.__setattr__(self, "room_types", tuple(self.room_types))
        if self.scene_seeds is not None:
            object.__setattr__(self, "scene_seeds", tuple(int(s) for s in self.scene_seeds))

    def with_split(self, split: str) -> EnvConfig:
        """The same environment on another split's scenes (its own seeds unless ``scene_seeds`` fixes them
        for a tiny setup: then those, which tests use to keep one scene)."""
        return replace(self, split=split)

    def to_dict(self) -> dict:
        d = asdict(self)
        return d | {k: list(d[k]) for k in ("room_types", "scene_seeds") if d[k] is not None}

    def make(self) -> gymnasium.Env:
        """``gymnasium.make("MocaSim/VDN-v0", ...)`` with these scenes and sizes."""
        import moca_sim.envs  # noqa: F401  (registers the id)
        from moca_sim.catalog.classes import ROOM_TYPES
        from moca_sim.envs.vdn import HouseScenes, RoomScenes

        if self.rooms is not None:
            if self.room_types is not None:
                raise InvalidValueError("give rooms (houses) or room_types (single rooms), not both")
            scenes = HouseScenes(self.rooms, self.split, self.scene_seeds)
        else:
            scenes = RoomScenes(self.room_types or ROOM_TYPES, self.split, self.scene_seeds)
        return gymnasium.make(ENV_ID, scenes=scenes, width=self.size, height=self.size, max_steps=self.max_steps,
                              instruction_style=self.instruction_style)


def teacher_action(env: gymnasium.Env) -> int:
    """The shortest-path teacher's action (a Discrete action of VDN-v0) at the environment's current state."""
    from moca_sim.envs.vdn import MOVES
    from moca_sim.tasks.navigation import path_actions, shortest_path

    base = env.unwrapped
    pose, episode = base.sim.pose, base.episode
    start_horizon = episode.start.horizon
    if pose.horizon != start_horizon:
        up = pose.after("LookUp").horizon
        toward = "LookUp" if abs(up - start_horizon) < abs(pose.horizon - start_horizon) else "LookDown"
        return MOVES.index(toward)
    if tuple(pose.cell) in {tuple(c) for c in episode.goal_cells}:
        return MOVES.index("Stop")
    path = shortest_path(base.sim.grid, pose.cell, pose.rotation, episode.goal_cells)
    return MOVES.index(path_actions(path, pose.rotation)[0])
