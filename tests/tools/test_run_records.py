"""tools/run_records.py: a results run's records survive the machine: the dataset archive gives back its
trajectories byte for byte, restoring fills only what is missing, and records of other settings are refused."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def records_tool():
    spec = importlib.util.spec_from_file_location("run_records", ROOT / "tools" / "run_records.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _dataset(data: Path) -> None:
    """Two trials' trajectories with frames beside them, and the generator's records."""
    for k, split in enumerate(("train", "valid_seen")):
        trial = data / split / "pick_and_place_simple-Apple-None-Fridge-1" / f"trial_{k}"
        (trial / "raw_images").mkdir(parents=True)
        (trial / "traj_data.json").write_text(json.dumps({"task_id": f"trial_{k}", "plan": list(range(k + 3))}))
        (trial / "raw_images" / "000000000.png").write_bytes(b"\x89PNG frames are not kept")
    (data / "progress.jsonl").write_text('{"index": 0}\n{"index": 1}\n')
    (data / "summary.json").write_text('{"expert_discarded": 1}')


def test_the_archive_keeps_trajectories_not_frames_and_is_deterministic(records_tool, tmp_path):
    data = tmp_path / "data"
    _dataset(data)
    one, two = tmp_path / "one.tar.xz", tmp_path / "two.tar.xz"
    assert records_tool.archive_dataset(data, one) == 4
    records_tool.archive_dataset(data, two)
    assert one.read_bytes() == two.read_bytes()
    back = tmp_path / "back"
    records_tool.unpack_dataset(one, back)
    kept = sorted(p.relative_to(back).as_posix() for p in back.rglob("*") if p.is_file())
    assert kept == ["progress.jsonl", "summary.json",
                    "train/pick_and_place_simple-Apple-None-Fridge-1/trial_0/traj_data.json",
                    "valid_seen/pick_and_place_simple-Apple-None-Fridge-1/trial_1/traj_data.json"]
    assert all((back / k).read_bytes() == (data / k).read_bytes() for k in kept)


def test_save_then_restore_fills_only_what_is_missing(records_tool, tmp_path):
    out, records = tmp_path / "out", tmp_path / "records"
    _dataset(out / "data")
    records_tool.archive_dataset(out / "data", out / records_tool.DATASET_ARCHIVE)
    run = out / "runs" / "moca"
    (run / "tensorboard").mkdir(parents=True)
    (run / "metrics.json").write_text('{"step": 10}')
    (run / "tensorboard" / "events.out").write_bytes(b"events")
    records_tool.save(out, records, (run / "metrics.json", run / "tensorboard", run / "log.csv",
                                     out / records_tool.DATASET_ARCHIVE))  # log.csv does not exist: skipped
    fresh = tmp_path / "fresh"
    (fresh / "runs" / "moca").mkdir(parents=True)
    (fresh / "runs" / "moca" / "metrics.json").write_text('{"step": 20}')  # newer than the records: kept
    restored = records_tool.restore(fresh, records)
    assert sorted(p.as_posix() for p in restored) == ["data", "runs/moca/tensorboard/events.out"]
    assert (fresh / "runs" / "moca" / "metrics.json").read_text() == '{"step": 20}'
    assert (fresh / "data" / "progress.jsonl").read_text() == (out / "data" / "progress.jsonl").read_text()
    assert records_tool.restore(fresh, records) == []  # nothing missing any more


def test_records_of_other_settings_are_refused(records_tool, tmp_path):
    records = tmp_path / "records"
    records_tool.check_settings(records, {"train": 1500, "size": 128})
    records_tool.check_settings(records, {"train": 1500, "size": 128})  # the same: fine
    with pytest.raises(SystemExit, match=r"size: recorded 128, asked 64"):
        records_tool.check_settings(records, {"train": 1500, "size": 64})


def _trainer(run: Path, needs: Path | None = None, exit_code: int = 0) -> tuple[str, ...]:
    """A stand-in trainer: checks that ``needs`` (a run it starts from) finished, writes a checkpoint, then its
    metrics (or exits with ``exit_code`` before them)."""
    check = f"assert pathlib.Path({str(needs / 'metrics.json')!r}).is_file(), 'started too soon'; " if needs else ""
    script = (f"import pathlib, sys, time; run = pathlib.Path({str(run)!r}); {check}run.mkdir(parents=True, "
              "exist_ok=True); (run / 'checkpoint.pt').write_text('weights'); time.sleep(0.3); print('step 1'); "
              f"sys.exit({exit_code}) if {exit_code} else (run / 'metrics.json').write_text('{{}}')")
    return (sys.executable, "-c", script)


def test_trainings_run_in_order_and_their_folders_reach_the_records(records_tool, tmp_path):
    out, records = tmp_path / "out", tmp_path / "records"
    il, a2c, done = out / "runs" / "il", out / "runs" / "il_a2c", out / "runs" / "done"
    (done / "metrics.json").parent.mkdir(parents=True)
    (done / "metrics.json").write_text("{}")
    trainings = [records_tool.Training(a2c, _trainer(a2c, needs=il), after=(il,)),
                 records_tool.Training(il, _trainer(il)),
                 records_tool.Training(done, ("false",))]  # finished: not run again
    started = records_tool.run_trainings(trainings, out, records, jobs=2, poll=0.05)
    assert [t.run for t in started] == [il, a2c]
    for run in (il, a2c):
        assert (records / "runs" / run.name / "checkpoint.pt").read_text() == "weights"
        assert (records / "runs" / run.name / "metrics.json").is_file()
        assert "step 1" in (out / "logs" / f"{run.name}.log").read_text()
    assert not (records / "runs" / "done").exists()
    assert records_tool.sync(out, records, il) == 0  # the records already hold every file as it is


def test_a_failed_training_is_named_and_keeps_its_checkpoint_in_the_records(records_tool, tmp_path):
    out, records = tmp_path / "out", tmp_path / "records"
    il, a2c = out / "runs" / "il", out / "runs" / "il_a2c"
    trainings = [records_tool.Training(il, _trainer(il, exit_code=3)),
                 records_tool.Training(a2c, _trainer(a2c, needs=il), after=(il,))]
    with pytest.raises(SystemExit, match=r"exit 3; its output: .*il\.log"):
        records_tool.run_trainings(trainings, out, records, poll=0.05)
    assert (records / "runs" / "il" / "checkpoint.pt").read_text() == "weights"  # resumable on the next machine
    assert not a2c.exists()  # what waits for a failed run never starts


def test_a_training_waiting_for_a_run_nobody_trains_is_refused(records_tool, tmp_path):
    run = tmp_path / "runs" / "il_a2c"
    with pytest.raises(ValueError, match="which no training in the list writes"):
        records_tool.run_trainings([records_tool.Training(run, ("true",), after=(tmp_path / "runs" / "il",))],
                                   tmp_path, None, poll=0.05)
