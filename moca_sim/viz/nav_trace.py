"""A navigation episode with its questions as a video: each step's frame with the action, the question asked, the
oracle's answer (or the agent's self-answer) and the gate's probability of asking.

A trace is a JSON file (:func:`write_nav_trace`): the episode's SceneSpec and
:class:`~moca_sim.tasks.navigation.NavigationEpisode`, the frame size, the instruction, and one entry per step
(``action``: a navigation action name or ``Stop``; optionally ``question``, ``answer``, ``self_answer``,
``yes_probability``, ``gate_probability``). :func:`nav_trace_video` re-simulates the walk from the episode's
start (the simulator is deterministic) and writes the video; ``moca-sim viz --nav-trace FILE --out x.mp4``
calls it. Any agent can write a trace; SCoA's evaluation does (``tools/results_scoa.py``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from moca_sim.errors import InvalidValueError
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import NAVIGATION, STOP
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import NavigationEpisode
from moca_sim.viz.video import annotate, write_video

TRACE_VERSION = 1


def write_nav_trace(path: str | os.PathLike, spec: SceneSpec, episode: NavigationEpisode, size: tuple[int, int],
                    instruction: str, steps: Sequence[dict]) -> Path:
    """Write a trace (see the module doc) atomically; its path. ``size`` is (width, height)."""
    for k, step in enumerate(steps):
        if step.get("action") not in (*NAVIGATION, STOP):
            raise InvalidValueError(f"trace step {k}: action must be one of {', '.join((*NAVIGATION, STOP))}, "
                                    f"got {step.get('action')!r}")
    path = Path(path)
    data = {"version": TRACE_VERSION, "scene": spec.to_json(), "episode": episode.to_json(),
            "width": int(size[0]), "height": int(size[1]), "instruction": instruction, "steps": list(steps)}
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)
    return path


def _lines(k: int, n: int, step: dict, instruction: str) -> list[str]:
    lines = [instruction, f"step {k + 1}/{n}: {step['action']}"]
    if step.get("gate_probability") is not None:
        lines.append(f"ask probability {step['gate_probability']:.2f}")
    if step.get("question"):
        lines.append(f"Q: {step['question']}")
        answer = step.get("answer") or ""
        if step.get("self_answer"):
            p = step.get("yes_probability")
            answer = f"(self) {answer}" + (f" p(yes)={p:.2f}" if p is not None else "")
        lines.append(f"A: {answer}")
    return lines


def nav_trace_video(trace: str | os.PathLike, out: str | os.PathLike, fps: float = 4) -> Path:
    """Write the video of a trace file to ``out``; the path written."""
    trace = Path(trace)
    if not trace.is_file():
        raise InvalidValueError(f"navigation trace {trace} does not exist")
    data = json.loads(trace.read_text())
    if data.get("version") != TRACE_VERSION:
        raise InvalidValueError(f"{trace}: trace version {data.get('version')!r}, expected {TRACE_VERSION}")
    spec, episode = SceneSpec.from_json(data["scene"]), NavigationEpisode.from_json(data["episode"])
    steps = data["steps"]
    frames: list[np.ndarray] = []
    with Simulator(SimConfig(width=data["width"], height=data["height"])) as sim:
        sim.reset(spec, pose=episode.start)
        for k, step in enumerate(steps):
            frames.append(annotate(sim.rgb().copy(), _lines(k, len(steps), step, data["instruction"]), None))
            if step["action"] != STOP:
                sim.step(step["action"])
        frames.append(annotate(sim.rgb().copy(), [data["instruction"], "end"], None))
    return write_video(out, frames, fps=fps)
