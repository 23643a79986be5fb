"""A navigation episode as a video: each step's frame with the action, the question asked, the oracle's answer
(or the agent's self-answer) and the gate's probability of asking, or the instruction a speaker writes for the
path so far beside the given one.

A trace is a JSON file (:func:`write_nav_trace`): the episode's SceneSpec and
:class:`~moca_sim.tasks.navigation.NavigationEpisode`, the frame size, the instruction, and one entry per step
(``action``: a navigation action name or ``Stop``; optionally the fields of :data:`STEP_FIELDS`: ``question``,
``answer``, ``self_answer``, ``yes_probability``, ``gate_probability``, and ``synthesized``, the instruction a
speaker writes for the path up to and with this step's action, and ``scores``, names to numbers, e.g. the
chosen action's policy and speaker log-probabilities). A step with ``synthesized`` is drawn under
``given: <instruction>`` as ``speaker: <synthesized>``. :func:`nav_trace_frames` re-simulates the walk from
the episode's start (the simulator is deterministic) and annotates its frames; :func:`nav_trace_video` writes
them as a video, and ``moca-sim viz --nav-trace FILE --out x.mp4`` calls it; :func:`nav_trace_sheet` writes a few
of them (the steps with questions first) as one picture, ``--out x.png``. Any agent can write a trace:
SCoA's evaluation does (``tools/results_scoa.py``), and the speaker's explaining controller
(``moca-sim explain``). ``synthesized`` and ``scores`` were added to version 1 without changing it: a trace
without them is drawn as before.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from moca_sim.errors import InvalidValueError
from moca_sim.scene.spec import SceneSpec
from moca_sim.sim.actions import NAVIGATION, STOP
from moca_sim.sim.simulator import SimConfig, Simulator
from moca_sim.tasks.navigation import NavigationEpisode
from moca_sim.viz.video import annotate, write_video

TRACE_VERSION = 1
#: The optional fields of a trace step, each with what its value must be (a field may also be null).
STEP_FIELDS = {"question": "a string", "answer": "a string", "self_answer": "a boolean",
               "yes_probability": "a number", "gate_probability": "a number", "synthesized": "a string",
               "scores": "an object of names to numbers"}


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


_CHECKS = {"a string": lambda v: isinstance(v, str), "a boolean": lambda v: isinstance(v, bool), "a number": _is_number,
           "an object of names to numbers": lambda v: isinstance(v, dict) and all(
               isinstance(name, str) and _is_number(x) for name, x in v.items())}


def check_step(k: int, step: object) -> None:
    """Step ``k`` of a trace is an object with a known ``action`` and the fields of :data:`STEP_FIELDS`, each of
    its type; else an error naming the step, the field and the value."""
    if not isinstance(step, dict):
        raise InvalidValueError(f"trace step {k} must be an object, got {step!r}")
    if step.get("action") not in (*NAVIGATION, STOP):
        raise InvalidValueError(f"trace step {k}: action must be one of {', '.join((*NAVIGATION, STOP))}, "
                                f"got {step.get('action')!r}")
    for name, value in step.items():
        if name == "action":
            continue
        if name not in STEP_FIELDS:
            raise InvalidValueError(f"trace step {k}: unknown field {name!r} (value {value!r}); a step's fields are "
                                    f"action, {', '.join(STEP_FIELDS)}")
        if value is not None and not _CHECKS[STEP_FIELDS[name]](value):
            raise InvalidValueError(f"trace step {k}: {name} must be {STEP_FIELDS[name]} or null, got "
                                    f"{value!r} ({type(value).__name__})")


def write_nav_trace(path: str | os.PathLike, spec: SceneSpec, episode: NavigationEpisode, size: tuple[int, int],
                    instruction: str, steps: Sequence[dict]) -> Path:
    """Write a trace (see the module doc) atomically; its path. ``size`` is (width, height)."""
    for k, step in enumerate(steps):
        check_step(k, step)
    path = Path(path)
    data = {"version": TRACE_VERSION, "scene": spec.to_json(), "episode": episode.to_json(),
            "width": int(size[0]), "height": int(size[1]), "instruction": instruction, "steps": list(steps)}
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)
    return path


def _text(step: dict, instruction: str) -> list[str]:
    """The instruction, labelled ``given:`` above the step's ``speaker:`` line where it has ``synthesized``."""
    if step.get("synthesized") is None:
        return [instruction]
    return [f"given: {instruction}", f"speaker: {step['synthesized']}"]


def _lines(k: int, n: int, step: dict, instruction: str) -> list[str]:
    lines = [*_text(step, instruction), f"step {k + 1}/{n}: {step['action']}"]
    if step.get("scores"):
        lines.append("scores: " + ", ".join(f"{name} {value:.2f}" for name, value in step["scores"].items()))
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


def nav_trace_frames(trace: str | os.PathLike) -> list[np.ndarray]:
    """The annotated frames of a trace file: one per step (the view before its action), then the end's."""
    trace = Path(trace)
    if not trace.is_file():
        raise InvalidValueError(f"navigation trace {trace} does not exist")
    data = json.loads(trace.read_text())
    if data.get("version") != TRACE_VERSION:
        raise InvalidValueError(f"{trace}: trace version {data.get('version')!r}, expected {TRACE_VERSION}")
    steps = data["steps"]
    for k, step in enumerate(steps):
        try:
            check_step(k, step)
        except InvalidValueError as e:
            raise InvalidValueError(f"{trace}: {e}") from None
    spec, episode = SceneSpec.from_json(data["scene"]), NavigationEpisode.from_json(data["episode"])
    frames: list[np.ndarray] = []
    with Simulator(SimConfig(width=data["width"], height=data["height"])) as sim:
        sim.reset(spec, pose=episode.start)
        for k, step in enumerate(steps):
            frames.append(annotate(sim.rgb().copy(), _lines(k, len(steps), step, data["instruction"]), None))
            if step["action"] != STOP:
                sim.step(step["action"])
        last = _text(steps[-1], data["instruction"]) if steps else [data["instruction"]]
        frames.append(annotate(sim.rgb().copy(), [*last, "end"], None))
    return frames


def nav_trace_video(trace: str | os.PathLike, out: str | os.PathLike, fps: float = 4) -> Path:
    """Write the video of a trace file (:func:`nav_trace_frames`) to ``out``; the path written."""
    return write_video(out, nav_trace_frames(trace), fps=fps)


def sheet_steps(steps: Sequence[dict], count: int) -> list[int]:
    """Which steps a contact sheet shows: up to ``count`` of those with a question, spread evenly over them, or,
    where the agent asked fewer, evenly over all steps (always the first and the last)."""
    if count < 1:
        raise InvalidValueError(f"a contact sheet needs at least 1 step, got {count}")
    asked = [k for k, step in enumerate(steps) if step.get("question")]
    pool = asked if len(asked) >= count else list(range(len(steps)))
    if len(pool) <= count or count == 1:
        return pool[:count]
    return [pool[round(i * (len(pool) - 1) / (count - 1))] for i in range(count)]


def nav_trace_sheet(trace: str | os.PathLike, out: str | os.PathLike, count: int = 6, columns: int = 3) -> Path:
    """Write a PNG contact sheet of a trace file to ``out``: the annotated frames (:func:`nav_trace_frames`) of
    the steps :func:`sheet_steps` picks, in rows of ``columns``, the last row padded with black; the path
    written."""
    frames = nav_trace_frames(trace)
    picked = [frames[k] for k in sheet_steps(json.loads(Path(trace).read_text())["steps"], count)] or frames[-1:]
    columns = min(columns, len(picked))
    blank = np.zeros_like(picked[0])
    rows = [np.concatenate((picked + [blank] * columns)[r:r + columns], axis=1) for r in range(0, len(picked), columns)]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR)):
        raise InvalidValueError(f"could not write the contact sheet {out} (a .png path is expected)")
    return out
