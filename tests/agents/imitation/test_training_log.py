"""A policy run's TensorBoard log: the same scalars as its log.csv, under losses/ and charts/, and a
resumed run logs each step once."""

import csv
from dataclasses import replace

import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from agents.imitation.train import CPU, train_policy
from agents.runs import TENSORBOARD

#: One epoch of the tiny dataset (6 items in batches of 2), so that its last step is validated.
ONE_EPOCH = replace(CPU, batch_size=2, max_steps=3)


def test_a_policy_run_logs_its_scalars_to_tensorboard_once_per_step(tiny_data, tiny_maskgen, tmp_path, one_thread):
    train_policy("moca", tiny_data, tiny_maskgen, tmp_path, replace(ONE_EPOCH, max_steps=1), progress=False)
    train_policy("moca", tiny_data, tiny_maskgen, tmp_path, ONE_EPOCH, progress=False)  # resumed at step 1
    with (tmp_path / "log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [1, 2, 3]

    events = EventAccumulator(str(tmp_path / TENSORBOARD))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"losses/loss", "losses/action", "losses/class_", "losses/valid_loss", "charts/lr", "charts/seconds",
            "charts/valid_action_accuracy"} <= tags
    assert not any(t.startswith("charts/") and "loss" in t for t in tags)
    loss = [(e.step, e.value) for e in events.Scalars("losses/loss")]
    assert [s for s, _ in loss] == [1, 2, 3]  # the resumed run did not log step 1 again
    assert [v for _, v in loss] == pytest.approx([float(r["loss"]) for r in rows], rel=1e-6)  # TensorBoard's float32
    accuracy = events.Scalars("charts/valid_action_accuracy")
    assert [e.step for e in accuracy] == [3]  # the epoch's last step
    assert accuracy[0].value == pytest.approx(float(rows[-1]["valid_action_accuracy"]), abs=1e-6)
