"""agents/runs.py's TrainingLog: log.csv and TensorBoard get the same scalars, and a resumed run
replaces the steps it does again in both."""

import csv

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
from tensorboard.compat.proto.event_pb2 import SessionLog

from agents import runs
from moca_sim.errors import InvalidValueError

COLUMNS = ("step", "epoch", "lr", "loss", "action", "seconds", "valid_loss", "valid_action_accuracy")


def _row(step: int, loss: float, **more) -> dict:
    return {"step": step, "epoch": 0, "lr": "0.001", "loss": f"{loss:.6f}", "action": f"{loss / 2:.6f}",
            "seconds": f"{0.5 * step:.3f}", **more}


def _scalars(out) -> dict[str, list[tuple[int, float]]]:
    acc = EventAccumulator(str(out / runs.TENSORBOARD))
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def _csv(out) -> list[dict]:
    with (out / runs.LOG).open(newline="") as f:
        return list(csv.DictReader(f))


def test_rows_go_to_csv_and_tensorboard_under_losses_and_charts(tmp_path):
    with runs.TrainingLog(tmp_path, COLUMNS, None) as log:
        for step in (1, 2, 3):
            log.write(_row(step, 4.0 - step))
        log.write(_row(4, 0.5, valid_loss="0.750000", valid_action_accuracy="0.625000", extra="ignored"))
    rows = _csv(tmp_path)
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4] and list(rows[0]) == list(COLUMNS)
    assert rows[3]["valid_action_accuracy"] == "0.625000" and rows[0]["valid_loss"] == ""
    scalars = _scalars(tmp_path)
    assert set(scalars) == {"losses/loss", "losses/valid_loss", "charts/epoch", "charts/lr", "charts/action",
                            "charts/seconds", "charts/valid_action_accuracy"}  # 'action' is not named a loss here
    assert scalars["losses/loss"] == [(1, 3.0), (2, 2.0), (3, 1.0), (4, 0.5)]
    assert scalars["charts/valid_action_accuracy"] == [(4, 0.625)]  # only the row that has it
    assert scalars["charts/lr"] == [(s, pytest.approx(0.001)) for s in (1, 2, 3, 4)]


def test_explicit_loss_columns(tmp_path):
    with runs.TrainingLog(tmp_path, COLUMNS, None, losses=("loss", "action")) as log:
        assert log.tag("action") == "losses/action" and log.tag("valid_loss") == "charts/valid_loss"
        assert log.tag("lr") == "charts/lr"


def test_a_resumed_run_replaces_the_steps_it_does_again(tmp_path):
    with runs.TrainingLog(tmp_path, COLUMNS, None, losses=("loss", "action")) as log:
        for step in range(1, 6):  # steps 4 and 5 come after the checkpoint at 3 and are lost
            log.write(_row(step, 10.0 + step))
    with runs.TrainingLog(tmp_path, COLUMNS, 3, losses=("loss", "action")) as log:
        for step in range(4, 7):
            log.write(_row(step, 20.0 + step))
    assert [(int(r["step"]), float(r["loss"])) for r in _csv(tmp_path)] == [
        (1, 11.0), (2, 12.0), (3, 13.0), (4, 24.0), (5, 25.0), (6, 26.0)]
    scalars = _scalars(tmp_path)
    assert scalars["losses/loss"] == [(1, 11.0), (2, 12.0), (3, 13.0), (4, 24.0), (5, 25.0), (6, 26.0)]
    assert [s for s, _ in scalars["losses/action"]] == [1, 2, 3, 4, 5, 6]  # nothing twice
    files = sorted((tmp_path / runs.TENSORBOARD).glob("events.out.tfevents.*"))
    assert len(files) == 2
    # the resumed writer starts with TensorBoard's purge marker: a session restart at the first step done again
    starts = [e.step for e in EventFileLoader(str(files[-1])).Load()
              if e.HasField("session_log") and e.session_log.status == SessionLog.START]
    assert starts == [4]


def test_a_fresh_run_starts_a_fresh_tensorboard_log(tmp_path):
    with runs.TrainingLog(tmp_path, COLUMNS, None) as log:
        for step in (1, 2, 3):
            log.write(_row(step, 5.0))
    with runs.TrainingLog(tmp_path, COLUMNS, None) as log:
        log.write(_row(1, 1.0))
    assert [int(r["step"]) for r in _csv(tmp_path)] == [1]
    assert _scalars(tmp_path)["losses/loss"] == [(1, 1.0)]
    assert len(list((tmp_path / runs.TENSORBOARD).glob("events.out.tfevents.*"))) == 1


def test_bad_columns_and_rows_are_refused_by_name(tmp_path):
    with pytest.raises(InvalidValueError, match="'step' column"):
        runs.TrainingLog(tmp_path, ("epoch", "loss"), None)
    with pytest.raises(InvalidValueError, match="lossy"):
        runs.TrainingLog(tmp_path, COLUMNS, None, losses=("loss", "lossy"))
    with runs.TrainingLog(tmp_path, COLUMNS, None) as log:
        with pytest.raises(InvalidValueError, match="'lr' at step 2 is not a number: 'fast'"):
            log.write(_row(2, 1.0) | {"lr": "fast"})
        with pytest.raises(InvalidValueError, match="needs a step"):
            log.write({"loss": 1.0})
