"""Rolling out and scoring agents on navigation episodes (:mod:`moca_sim.tasks.navigation`) in the
simulator, with the two baselines every navigation table is read against: the shortest-path agent
(the ceiling: it walks the reference path and stops) and a seeded random walker (the floor).

An agent here answers :meth:`act` with a navigation action name (``MoveAhead``, ``RotateLeft``,
``RotateRight``, ``LookUp``, ``LookDown``) or ``Stop``, after :meth:`reset` with the episode; it is
stepped in the simulator without frames (the baselines need none), for at most
:data:`MAX_NAV_STEPS` steps. Each walk becomes a :class:`~moca_sim.eval.metrics.NavigationRecord`,
scored by :func:`~moca_sim.eval.metrics.score_navigation_episode` and summarised by
:func:`~moca_sim.eval.metrics.summarize_navigation_episodes`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np

from moca_sim.catalog import ROOM_TYPES
from moca_sim.errors import InvalidValueError
from moca_sim.eval.metrics import (
    NavigationRecord,
    score_navigation_episode,
    summarize_navigation_episodes,
)
from moca_sim.scene.generate import generate_scene
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.simulator import Event, SimConfig, Simulator
from moca_sim.tasks.navigation import NavigationEpisode, sample_navigation_episodes

#: The most steps (``Stop`` not counted) an agent gets in a navigation episode.
MAX_NAV_STEPS = 200
NAV_ACTIONS = ("MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown")


class NavigationAgent(Protocol):
    def reset(self, episode: NavigationEpisode) -> None: ...

    def act(self, event: Event) -> str: ...


class ShortestPathAgent:
    """The ceiling: walks the episode's reference path (:attr:`NavigationEpisode.reference_actions`), then stops."""

    def reset(self, episode: NavigationEpisode) -> None:
        self.plan = [*episode.reference_actions, "Stop"]

    def act(self, event: Event) -> str:
        return self.plan.pop(0)


class RandomWalkAgent:
    """The floor: at each step ``Stop`` with ``stop_probability``, else ``MoveAhead``, ``RotateLeft`` or
    ``RotateRight`` uniformly, drawn from ``numpy.random.default_rng((seed, episode.seed))``."""

    def __init__(self, seed: int = 0, stop_probability: float = 0.05):
        if not 0.0 <= stop_probability <= 1.0:
            raise InvalidValueError(f"stop_probability must be in [0, 1], got {stop_probability!r}")
        self.seed, self.stop_probability = seed, stop_probability

    def reset(self, episode: NavigationEpisode) -> None:
        self.rng = np.random.default_rng((self.seed, episode.seed))

    def act(self, event: Event) -> str:
        if self.rng.random() < self.stop_probability:
            return "Stop"
        return NAV_ACTIONS[int(self.rng.integers(3))]


BASELINES = {"shortest_path": ShortestPathAgent, "random": RandomWalkAgent}


def rollout(sim: Simulator, spec: SceneSpec, episode: NavigationEpisode, agent: NavigationAgent,
            max_steps: int = MAX_NAV_STEPS) -> NavigationRecord:
    """Walk ``agent`` through ``episode`` in ``sim`` (reset on ``spec`` unless it is there already; the
    agent is stood at the start) until it says ``Stop`` or has taken ``max_steps`` steps."""
    if spec.scene_id != episode.scene_id or spec.hash() != episode.scene_hash:
        raise InvalidValueError(f"episode {episode.episode_id} is not in scene {spec.scene_id} (or the scene changed)")
    if sim.spec is None or sim.spec.scene_id != spec.scene_id or sim.finished:
        event = sim.reset(spec, episode.start)
    else:
        event = sim.teleport(episode.start)
    agent.reset(episode)
    cells = [sim.pose.cell]
    steps = 0
    with sim.without_frames():
        while steps < max_steps:
            action = agent.act(event)
            if action in ("Stop", "<<stop>>"):
                break
            if action not in NAV_ACTIONS:
                raise InvalidValueError(f"not a navigation action: {action!r}; valid: {', '.join(NAV_ACTIONS)}, Stop")
            event = sim.step(action)
            steps += 1
            cells.append(sim.pose.cell)
    return NavigationRecord(episode.episode_id, episode.task_type, tuple(cells), episode.goal_cells, episode.path,
                            episode.success_radius, steps)


def evaluate_navigation(scenes: Iterable[tuple[SceneSpec, Sequence[NavigationEpisode]]], agent: NavigationAgent,
                        sim: Simulator | None = None, max_steps: int = MAX_NAV_STEPS) -> tuple[list[dict], dict]:
    """Roll ``agent`` out on every episode of every scene and score it: the per-episode scores and their
    summary (:func:`~moca_sim.eval.metrics.summarize_navigation_episodes`)."""
    own = sim is None
    sim = Simulator(SimConfig(width=32, height=32)) if own else sim
    scores = []
    try:
        for spec, episodes in scenes:
            for episode in episodes:
                record = rollout(sim, spec, episode, agent, max_steps)
                scores.append(score_navigation_episode(record, sim.grid))
    finally:
        if own:
            sim.close()
    return scores, summarize_navigation_episodes(scores)


def navigation_baselines(room_types: Sequence[str] = ROOM_TYPES, scene_seeds: Sequence[int] = (0,),
                         episodes: int = 5, seed: int = 0) -> dict[str, dict]:
    """The baselines' summaries (:data:`BASELINES`: the shortest-path agent, the random walker seeded
    ``seed``) on ``episodes`` navigation episodes (seeds 0..episodes-1) in each generated scene of
    ``room_types`` × ``scene_seeds``."""
    scenes = []
    for room_type in room_types:
        for s in scene_seeds:
            spec = generate_scene(room_type, s)
            scenes.append((spec, sample_navigation_episodes(spec, range(episodes))))
    agents = {"shortest_path": ShortestPathAgent(), "random": RandomWalkAgent(seed)}
    with Simulator(SimConfig(width=32, height=32)) as sim:
        return {name: evaluate_navigation(scenes, agent, sim)[1] for name, agent in agents.items()}


def main(argv: Sequence[str] | None = None) -> None:  # pragma: no cover - a printout
    """Print the baselines' navigation metrics: ``python -m moca_sim.eval.navigation [EPISODES]``."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    results = navigation_baselines(episodes=int(args[0]) if args else 5)
    keys = ("episodes", "success", "oracle_success", "spl", "navigation_error", "goal_progress", "ndtw", "sdtw",
            "steps")
    print("| agent | " + " | ".join(keys) + " |")
    print("|---|" + "---:|" * len(keys))
    for name, summary in results.items():
        print(f"| {name} | " + " | ".join(f"{summary[k]:.3g}" for k in keys) + " |")


if __name__ == "__main__":  # pragma: no cover
    main()
