"""The environment the navigation trainers use, and the shortest-path teacher.

:class:`EnvConfig` makes ``MocaSim/VDN-v0`` (unchanged: its own episode sampler, reward and metrics) with
the scenes of a split: its floor plans' seeds (:data:`moca_sim.data.splits.SCENE_SEEDS`, or
``scene_seeds``), its room types (or, with ``rooms``, houses of that many rooms), frame size, episode
cap and instruction style. Training draws from ``train`` (or another split's seeds); validation and the
results table from ``valid_seen`` and ``valid_unseen``.

With a navigation dataset (``moca-sim generate --task-family navigation``; ``make(data=DIR)``),
:class:`DatasetEpisodes` wraps the environment so that it poses the dataset's episodes of ``split``, each in
its own scene (``reset(options={"episode": ..., "scene": ...})``), instead of drawing its own: episode ``k``
of seed ``s`` is record ``order[k mod n]`` of the split, ``order`` a permutation seeded by
``(s, k div n)`` (every record once per pass, in a fixed order per seed). The reward, metrics and language
are the environment's, unchanged.

:func:`teacher_action` is the shortest-path teacher at any state, as R2R's: the first action of a shortest
path from the agent's pose to the goal (:func:`moca_sim.tasks.navigation.shortest_path`, walked by
:func:`~moca_sim.tasks.navigation.path_actions`), ``Stop`` at a goal cell, and first a tilt back to the
episode's starting horizon if the agent looked up or down. It never asks.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import gymnasium
import numpy as np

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

    def make(self, data: str | None = None) -> gymnasium.Env:
        """``gymnasium.make("MocaSim/VDN-v0", ...)`` with these scenes and sizes; with ``data`` (a navigation
        dataset folder) wrapped in :class:`DatasetEpisodes`, posing that dataset's episodes of ``split``."""
        if data is not None:
            episodes = DatasetEpisodes.read(data, self.split)  # a bad folder is named before a simulator starts
            return DatasetEpisodes(self.make(), *episodes)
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


def check_dataset_split(data: str, split: str) -> int:
    """The number of episodes of ``split`` in the navigation dataset ``data``, or an error naming the problem: the
    folder is not a navigation dataset (another task family's is named), a test split (no reference paths to
    train on), a split the dataset lacks or holds no episode of."""
    from moca_sim.data.navigation import check_navigation_dataset, episode_dirs
    from moca_sim.data.splits import TEST_SPLITS

    root = check_navigation_dataset(data)
    if split in TEST_SPLITS:
        raise InvalidValueError(f"--data {data}: split {split!r} is a test split; its answers are for evaluation "
                                "(moca-sim eval --task-family navigation), not training")
    folders = episode_dirs(root, split)
    if not folders:
        raise InvalidValueError(f"--data {data}: split {split!r} holds no episode")
    return len(folders)


def valid_env(env_config: EnvConfig, split: str, data: str | None = None) -> gymnasium.Env:
    """The environment validation runs on: the dataset's episodes of ``split`` where ``data`` has that split,
    else (no ``data``, or a dataset without it) the sampler's on ``split``'s scenes."""
    env_config = env_config.with_split(split)
    if data is not None:
        try:
            check_dataset_split(data, split)
        except InvalidValueError:
            data = None
    return env_config.make(data)


class DatasetEpisodes(gymnasium.Wrapper):
    """VDN-v0 posing a navigation dataset's episodes of a split (see the module doc) instead of its own
    sampler's; ``reset(seed=s)`` starts seed ``s``'s order at episode 0, ``options={"episode_index": k}``
    picks episode ``k`` of it (``info["episode_index"]``, and ``info["record_id"]`` names the record).
    Observations, actions, rewards and metrics are the environment's."""

    def __init__(self, env: gymnasium.Env, root: str, records: list[dict]):
        super().__init__(env)
        self.root, self.records = root, records
        self._seed: int | None = None
        self._next = 0
        self._order: tuple[tuple[int, int], np.ndarray] | None = None

    @staticmethod
    def read(data: str, split: str) -> tuple[str, list[dict]]:
        """The dataset's folder and its whole records of ``split`` (in index order), checked."""
        from moca_sim.data.navigation import navigation_records

        check_dataset_split(data, split)
        return str(Path(data).resolve()), navigation_records(data, split)

    def __len__(self) -> int:
        return len(self.records)

    def record_at(self, index: int) -> dict:
        """Episode ``index`` of the current seed's order."""
        n = len(self.records)
        epoch, position = divmod(index, n)
        key = (self._seed, epoch)
        if self._order is None or self._order[0] != key:
            self._order = (key, np.random.default_rng((self._seed, epoch, 29)).permutation(n))
        return self.records[int(self._order[1][position])]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        from moca_sim.data.navigation import record_episode, record_scene
        from moca_sim.envs.vdn import check_int

        options = dict(options or {})
        if "episode" in options or "scene" in options:
            return self.env.reset(seed=seed, options=options)  # a given episode: as the environment takes it
        if seed is not None:
            self._seed, self._next = int(seed), 0
        elif self._seed is None:
            self._seed, self._next = int(np.random.SeedSequence().entropy % 2**31), 0
        index = self._next
        if "episode_index" in options:
            index = check_int("reset option 'episode_index'", options.pop("episode_index"), 0)
        self._next = index + 1
        record = self.record_at(index)
        options |= {"episode": record_episode(record), "scene": record_scene(self.root, record)}
        obs, info = self.env.reset(seed=seed, options=options)
        return obs, info | {"episode_index": index, "record_id": record["id"]}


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
