"""Navigation traces with the speaker's instructions: the ``speaker:`` line is drawn under the ``given:`` one,
version-1 traces without it still draw as before, and a step field of the wrong type is a clear error."""

import json

import numpy as np
import pytest

from moca_sim.envs.vdn import RoomScenes, VdnEnv
from moca_sim.errors import InvalidValueError
from moca_sim.viz.nav_trace import nav_trace_frames, write_nav_trace

GIVEN = "walk to the fridge"


@pytest.fixture(scope="module")
def scene():
    with VdnEnv(scenes=RoomScenes(("Bathroom",), seeds=(2, 3)), width=32, height=32) as env:
        env.reset(seed=0)
        return env.unwrapped.sim.spec, env.unwrapped.episode


def frame(scene, tmp_path, name, **fields):
    """The first frame of a one-step trace whose step has ``fields``."""
    spec, episode = scene
    path = write_nav_trace(tmp_path / f"{name}.json", spec, episode, (32, 32), GIVEN,
                           [{"action": "RotateLeft", **fields}])
    return nav_trace_frames(path)[0]


def text_lines(rgb):
    """(first, last) rows of each line of text in the annotation band (the frame's top half): runs of rows with
    near-white pixels inside the frame's border, a gap of a few rows (a descender's) kept in its line."""
    inner = rgb[3:rgb.shape[0] // 2, 3:-3]
    rows = np.flatnonzero((inner.min(-1) > 200).sum(1) >= 3) + 3
    if not len(rows):
        return []
    breaks = np.flatnonzero(np.diff(rows) > 4)
    return list(zip(rows[np.r_[0, breaks + 1]], rows[np.r_[breaks, len(rows) - 1]]))


def test_the_speaker_line_is_drawn_under_the_given_one(scene, tmp_path):
    without = frame(scene, tmp_path, "without")
    with_a = frame(scene, tmp_path, "a", synthesized="turn left then stop")
    with_b = frame(scene, tmp_path, "b", synthesized="go ahead to the sink")
    assert len(text_lines(without)) == 2  # the instruction, the step
    lines = text_lines(with_a)
    assert len(lines) == 3 and len(text_lines(with_b)) == 3  # given, speaker, the step
    differ = np.flatnonzero((with_a != with_b).any(axis=(1, 2)))
    assert len(differ) > 0, "the two speaker lines draw the same pixels"
    first, last = lines[1]
    assert differ.min() >= first - 4 and differ.max() <= last + 4, (differ, lines)  # only the speaker line's rows
    # the given line moved down for the speaker's: the band differs from the unlabelled frame's there
    assert (with_a[first:last + 1] != without[first:last + 1]).any()
    # below the taller band the picture is untouched
    assert (with_a[lines[2][1] + 20:-3] == without[lines[2][1] + 20:-3]).all()


def test_scores_are_drawn_and_scoa_steps_still_draw(scene, tmp_path):
    plain = frame(scene, tmp_path, "plain", synthesized="turn left")
    scored = frame(scene, tmp_path, "scored", synthesized="turn left", scores={"policy": -0.5, "speaker": -2.25})
    assert len(text_lines(scored)) == len(text_lines(plain)) + 1
    scoa = frame(scene, tmp_path, "scoa", question="Which way now?", answer="left", self_answer=False,
                 yes_probability=None, gate_probability=0.75)
    assert len(text_lines(scoa)) == 5  # instruction, step, ask probability, Q, A


@pytest.mark.parametrize(("field", "value", "says"), [
    ("synthesized", 3, "synthesized must be a string or null, got 3 (int)"),
    ("scores", {"policy": "high"}, "scores must be an object of names to numbers or null, got {'policy': 'high'}"),
    ("self_answer", "yes", "self_answer must be a boolean or null, got 'yes'"),
    ("synthesised", "turn left", "unknown field 'synthesised' (value 'turn left')"),
])
def test_a_step_field_of_the_wrong_type_is_an_error_naming_it(scene, tmp_path, field, value, says):
    spec, episode = scene
    with pytest.raises(InvalidValueError, match="trace step 0: " + says.replace("(", r"\(").replace(")", r"\)")):
        write_nav_trace(tmp_path / "t.json", spec, episode, (32, 32), GIVEN, [{"action": "Stop", field: value}])
    good = write_nav_trace(tmp_path / "t.json", spec, episode, (32, 32), GIVEN, [{"action": "Stop"}])
    data = json.loads(good.read_text())
    data["steps"][0][field] = value
    good.write_text(json.dumps(data))
    with pytest.raises(InvalidValueError, match=f"{good}: trace step 0: {field}" if field != "synthesised" else
                       f"{good}: trace step 0: unknown field"):
        nav_trace_frames(good)


def test_the_sheet_picks_the_asked_steps_else_spreads_over_all():
    from moca_sim.viz.nav_trace import sheet_steps

    asked = [{"question": "Q?"} if k in (2, 5, 6, 9) else {} for k in range(12)]
    assert sheet_steps(asked, 3) == [2, 6, 9]  # first, middle, last of the four asked steps
    assert sheet_steps(asked, 4) == [2, 5, 6, 9]
    assert sheet_steps(asked, 5) == [0, 3, 6, 8, 11]  # fewer questions than tiles: over every step
    assert sheet_steps([{}, {}], 6) == [0, 1]
    with pytest.raises(InvalidValueError, match="at least 1 step, got 0"):
        sheet_steps(asked, 0)


def test_the_contact_sheet_tiles_the_picked_steps_frames(scene, tmp_path):
    import cv2

    from moca_sim.viz.nav_trace import nav_trace_sheet

    spec, episode = scene
    steps = [{"action": a} for a in ("RotateLeft", "MoveAhead", "RotateLeft", "RotateLeft")]
    steps[1] |= {"question": "Should I go left?", "answer": "Yes.", "gate_probability": 0.9}
    steps[3] |= {"question": "Should I go right?", "answer": "No.", "gate_probability": 0.8}
    path = write_nav_trace(tmp_path / "t.json", spec, episode, (32, 32), GIVEN, steps + [{"action": "Stop"}])
    frames = nav_trace_frames(path)
    sheet = cv2.cvtColor(cv2.imread(str(nav_trace_sheet(path, tmp_path / "sheet.png", count=2))), cv2.COLOR_BGR2RGB)
    h, w = frames[0].shape[:2]
    assert sheet.shape == (h, 2 * w, 3)  # one row of the two asked steps
    assert (sheet[:, :w] == frames[1]).all() and (sheet[:, w:] == frames[3]).all()
    three = cv2.imread(str(nav_trace_sheet(path, tmp_path / "three.png", count=5, columns=3)))
    assert three.shape == (2 * h, 3 * w, 3) and not three[h:, 2 * w:].any()  # 5 tiles, the sixth black
    from moca_sim.cli import main

    assert main(["viz", "--nav-trace", str(path), "--out", str(tmp_path / "cli.png")]) == 0  # six tiles: all five
    assert cv2.imread(str(tmp_path / "cli.png")).shape == (2 * h, 3 * w, 3)
