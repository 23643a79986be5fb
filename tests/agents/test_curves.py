"""agents/curves.py draws the curves it is given: two synthetic logs of known shapes, found again in
the picture's pixels by their colours."""

import csv

import cv2
import numpy as np
import pytest

from agents.curves import COLOURS, plot_log_columns, plot_training_curves, read_curves
from moca_sim.errors import InvalidValueError

STEPS = 200


def _log(folder, loss, accuracy=None):
    """A log.csv of STEPS steps with loss(step) and, every 20 steps, accuracy(step)."""
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "log.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, ("step", "epoch", "lr", "loss", "valid_action_accuracy"))
        writer.writeheader()
        for step in range(1, STEPS + 1):
            row = {"step": step, "epoch": step // 20, "lr": "0.001", "loss": f"{loss(step):.6f}"}
            if accuracy is not None and step % 20 == 0:
                row["valid_action_accuracy"] = f"{accuracy(step):.6f}"
            writer.writerow(row)
    return folder


def _mask(img: np.ndarray, colour: str) -> np.ndarray:
    """Pixels within a small distance of ``colour`` (a '#rrggbb' string)."""
    rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
    return np.abs(img.astype(int) - rgb).sum(axis=2) < 40


def _line_rows(mask: np.ndarray, min_run: int = 150) -> np.ndarray:
    """Rows holding a horizontal line: at least ``min_run`` pixels of the colour (the legend's are short)."""
    return np.flatnonzero(mask.sum(axis=1) >= min_run)


@pytest.fixture
def two_runs(tmp_path):
    # A: loss 2 throughout, accuracy rising 0 → 100 %; B: loss 0.5 throughout, accuracy 50 % throughout
    a = _log(tmp_path / "a", lambda s: 2.0, lambda s: s / STEPS)
    b = _log(tmp_path / "b", lambda s: 0.5, lambda s: 0.5)
    return a, b


def test_the_picture_shows_each_run_where_its_values_are(two_runs, tmp_path):
    a, b = two_runs
    path = plot_training_curves({"A": a, "B": b}, tmp_path / "curves.png", smooth=1)
    img = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    assert img.shape[:2] == (420, 1100)
    assert (img < 250).any(axis=2).mean() > 0.02  # not blank
    half = img.shape[1] // 2
    colour_a, colour_b = COLOURS[0], COLOURS[1]

    # loss panel (left): two horizontal lines, A's (2.0) above B's (0.5)
    rows_a, rows_b = _line_rows(_mask(img[:, :half], colour_a)), _line_rows(_mask(img[:, :half], colour_b))
    assert rows_a.size and rows_b.size
    assert rows_a.max() < rows_b.min() - 50

    # accuracy panel (right): B a horizontal line, A a rising diagonal that crosses it
    right_a, right_b = _mask(img[:, half:], colour_a), _mask(img[:, half:], colour_b)
    rows_b = _line_rows(right_b)
    assert rows_b.size and rows_b.max() - rows_b.min() < 10
    ys, xs = np.nonzero(right_a)
    assert ys.max() - ys.min() > 150 and _line_rows(right_a).size == 0  # tall, never flat
    left_end, right_end = ys[xs < np.percentile(xs, 10)].mean(), ys[xs > np.percentile(xs, 90)].mean()
    assert left_end > rows_b.mean() > right_end  # starts below B's 50 % and ends above it (y grows downwards)


def test_a_run_left_out_is_not_drawn(two_runs, tmp_path):
    a, b = two_runs
    only_a = cv2.cvtColor(cv2.imread(str(plot_training_curves({"A": a}, tmp_path / "a.png"))), cv2.COLOR_BGR2RGB)
    both = cv2.cvtColor(cv2.imread(str(plot_training_curves({"A": a, "B": b}, tmp_path / "ab.png"))),
                        cv2.COLOR_BGR2RGB)
    assert _mask(only_a, COLOURS[0]).sum() > 500 and _mask(only_a, COLOURS[1]).sum() == 0
    assert _mask(both, COLOURS[1]).sum() > 500


def test_a_log_without_accuracy_gets_the_loss_panel_alone(tmp_path):
    run = _log(tmp_path / "maskgen", lambda s: 3.0 / s)
    img = cv2.cvtColor(cv2.imread(str(plot_training_curves({"mask generator": run}, tmp_path / "m.png"))),
                       cv2.COLOR_BGR2RGB)
    xs = np.nonzero(_mask(img, COLOURS[0]))[1]
    assert xs.max() - xs.min() > 0.7 * img.shape[1]  # one panel across the picture
    assert read_curves(run)["loss"][:2] == [(1, 3.0), (2, 1.5)] and "valid_action_accuracy" not in read_curves(run)


def test_what_cannot_be_drawn_is_refused_by_name(tmp_path):
    with pytest.raises(InvalidValueError, match="at least one run"):
        plot_training_curves({}, tmp_path / "x.png")
    with pytest.raises(InvalidValueError, match="nowhere"):
        plot_training_curves({"A": tmp_path / "nowhere"}, tmp_path / "x.png")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "log.csv").write_text("step,loss\n")
    with pytest.raises(InvalidValueError, match="'empty'"):
        plot_training_curves({"empty": empty}, tmp_path / "x.png")
    with pytest.raises(InvalidValueError, match="smooth"):
        plot_training_curves({"A": _log(tmp_path / "a", lambda s: 1.0)}, tmp_path / "x.png", smooth=0)


def _rl_log(folder, ret):
    """An RL run's log.csv: ``return`` logged every step, no loss column."""
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "log.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, ("step", "return", "entropy_loss"))
        writer.writeheader()
        for step in range(1, STEPS + 1):
            writer.writerow({"step": step * 16, "return": f"{ret(step):.4f}", "entropy_loss": "-1.5"})
    return folder


def test_logged_columns_get_a_panel_each_and_only_the_runs_that_log_them(two_runs, tmp_path):
    il, _ = two_runs
    rl = _rl_log(tmp_path / "rl", lambda s: s / STEPS)  # a rising return
    path = plot_log_columns({"IL": il, "RL": rl}, {"loss": "loss", "return": "return"}, tmp_path / "cols.png",
                            smooth=1)
    img = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    half = img.shape[1] // 2
    il_left, il_right = _mask(img[:, :half], COLOURS[0]), _mask(img[:, half:], COLOURS[0])
    rl_left, rl_right = _mask(img[:, :half], COLOURS[1]), _mask(img[:, half:], COLOURS[1])
    assert _line_rows(il_left).size and il_right.sum() < 300  # IL's flat loss on the left (its legend swatch aside)
    ys, xs = np.nonzero(rl_right)
    assert ys.max() - ys.min() > 150  # RL's return rises across the right panel
    assert ys[xs < np.percentile(xs, 10)].mean() > ys[xs > np.percentile(xs, 90)].mean()
    assert rl_left.sum() < 300  # RL logs no loss: nothing of its colour there but the legend
    with pytest.raises(InvalidValueError, match=r"no run logs \['kl'\]"):
        plot_log_columns({"RL": rl}, {"kl": "KL"}, tmp_path / "x.png")
