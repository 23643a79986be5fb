"""tools/bench_arm.py resumes: finished rooms and episodes come from its log, not run again, and a log made with
other settings is refused (the benchmark itself runs at full size by hand)."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import bench_arm  # noqa: E402


def _attempt(primitive: str, cls: str, ok: bool, mode: str) -> dict:
    return {"primitive": primitive, "target_class": cls, "ok": ok, "message": "" if ok else "it slipped",
            "wall_s": 1.0, "sim_s": 2.0, "ik_solves": 10, "ik_s": 0.01, "mode": mode}


def _log(args: bench_arm.Args) -> Path:
    settings = {k: str(getattr(args, k)) for k in bench_arm.UNIT_SETTINGS}
    scene = {"unit": "scene", "k": 0, "scene": "Kitchen_0", "wall_s": {"arm": 8.0, "abstract": 2.0},
             "attempts": [_attempt("pickup", "Mug", True, "arm"), _attempt("pickup", "Pillow", False, "arm"),
                          _attempt("pickup", "Mug", True, "abstract"), _attempt("pickup", "Pillow", True, "abstract")]}
    episode = {"unit": "episode", "k": 0, "task": "t", "task_type": "pick_and_place_simple", "steps": 9,
               "interactions": 2, "arm": {"goal": False, "steps_ok": 3, "wall_s": 3.0, "robot_sim_s": 9.0,
                                          "error": "step 3 PutObject: no free spot"},
               "abstract": {"goal": True, "steps_ok": 9, "wall_s": 1.0, "robot_sim_s": 0.0, "error": ""}}
    path = bench_arm._log_path(args.out)
    path.write_text("\n".join(json.dumps(x) for x in ({"settings": settings}, scene, episode)) + "\n")
    return path


def test_finished_units_are_read_back_not_run_again(tmp_path, monkeypatch):
    args = bench_arm.Args(scenes=1, episodes=1, out=tmp_path / "bench.json")
    log = _log(args)
    monkeypatch.setattr(bench_arm, "_start_worker", lambda size, abstract: None)  # no simulator is needed
    result = bench_arm.run(args)
    pickup = result["primitives"]["arm"]["pickup"]
    assert (pickup["successes"], pickup["attempts"]) == (1, 2) and pickup["failures"] == ["it slipped"]
    assert result["scene_wall_ratio_arm_over_abstract"] == 4.0
    assert result["episode_goals"] == {"arm": {"reached": 0, "of": 1}, "abstract": {"reached": 1, "of": 1}}
    assert result["arm_replay_stops"] == {"PutObject": 1}
    assert json.loads(args.out.read_text())["episode_goals"] == result["episode_goals"]
    assert len(log.read_text().splitlines()) == 3  # nothing appended: nothing was run


def test_a_log_of_other_settings_is_refused(tmp_path):
    _log(bench_arm.Args(out=tmp_path / "bench.json"))
    with pytest.raises(SystemExit, match="was made with other settings"):
        bench_arm.run(bench_arm.Args(per_scene=5, out=tmp_path / "bench.json"))
