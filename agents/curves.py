"""Training curves as a picture: each run's ``log.csv`` (:data:`agents.runs.LOG`), one line per run.

:func:`plot_training_curves` draws the training loss against the optimiser step and, where the logs
have it, the teacher-forced validation action accuracy against the step (one point per epoch), with
matplotlib's Agg canvas (no display, no pyplot state), into a PNG. ``tools/results.py`` draws the
policies' and the mask generator's curves for docs/results.md with it. :func:`plot_log_columns` draws any
logged columns, one panel each (``tools/results_nav.py``: the RL runs' return, goal progress and entropy).
"""

from __future__ import annotations

import csv
from pathlib import Path

from agents.runs import LOG
from moca_sim.errors import InvalidValueError

#: Line colours (Tableau's ten, matplotlib's default cycle), one per run in the order given.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")
#: The picture's size in inches and its resolution: 1100×420 pixels with one panel or two.
SIZE, DPI = (11.0, 4.2), 100


def read_curves(run_dir: str | Path) -> dict[str, list[tuple[int, float]]]:
    """The (step, value) points of every numeric column of ``run_dir``'s log.csv (empty cells left out)."""
    path = Path(run_dir) / LOG
    if not path.is_file():
        raise InvalidValueError(f"{path} does not exist: {run_dir} is not a training run (no {LOG})")
    curves: dict[str, list[tuple[int, float]]] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            step = int(row["step"])
            for name, value in row.items():
                if name == "step" or value in (None, ""):
                    continue
                try:
                    curves.setdefault(name, []).append((step, float(value)))
                except ValueError:
                    continue
    return curves


def _running_mean(values: list[float], window: int) -> list[float]:
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v
        if i >= window:
            total -= values[i - window]
        out.append(total / min(i + 1, window))
    return out


def plot_training_curves(run_dirs: dict[str, Path], out_png: str | Path, smooth: int | None = None,
                         title: str | None = None) -> Path:
    """Write a PNG of the runs ``run_dirs`` (label -> run folder with a log.csv); the path written.

    Left: the training loss against the step, one line per run, as a running mean over ``smooth``
    steps (None: a fiftieth of the longest run, at least 1; 1: the raw loss), on a log scale when
    every value is positive; the validation loss (``valid_loss``), where logged, as dashed lines with
    points. Right, if any run logs ``valid_action_accuracy``: that accuracy in % against the step.
    Run i is drawn in ``COLOURS[i % 10]``; the legend is below the panels.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import LogFormatter

    class _Plain(LogFormatter):
        """A log axis's labels where matplotlib would put them, written as plain numbers (0.3, 2, 10)."""

        def __call__(self, x, pos=None):
            return f"{x:g}" if super().__call__(x, pos) else ""

    if not run_dirs:
        raise InvalidValueError("plot_training_curves needs at least one run")
    if smooth is not None and smooth < 1:
        raise InvalidValueError(f"smooth must be at least 1 step, got {smooth}")
    curves = {label: read_curves(d) for label, d in run_dirs.items()}
    empty = [label for label, c in curves.items() if not c.get("loss")]
    if empty:
        raise InvalidValueError(f"runs {empty} have no logged loss yet")
    longest = max(len(c["loss"]) for c in curves.values())
    window = max(1, longest // 50) if smooth is None else smooth
    accuracy = any(c.get("valid_action_accuracy") for c in curves.values())

    fig = Figure(figsize=SIZE, dpi=DPI)
    axes = fig.subplots(1, 2 if accuracy else 1, squeeze=False)[0]
    loss_ax = axes[0]
    positive = True
    for i, (label, c) in enumerate(curves.items()):
        colour = COLOURS[i % len(COLOURS)]
        steps, values = zip(*c["loss"])
        positive &= min(values) > 0
        loss_ax.plot(steps, _running_mean(list(values), window), color=colour, linewidth=2, label=label)
        if c.get("valid_loss"):
            vs, vv = zip(*c["valid_loss"])
            positive &= min(vv) > 0
            loss_ax.plot(vs, vv, color=colour, linewidth=1.5, linestyle="--", marker="o", markersize=4)
        if accuracy and c.get("valid_action_accuracy"):
            acc_steps, acc = zip(*c["valid_action_accuracy"])
            axes[1].plot(acc_steps, [100 * a for a in acc], color=colour, linewidth=2, marker="o", markersize=4)
    if positive:
        loss_ax.set_yscale("log")
        loss_ax.yaxis.set_major_formatter(_Plain())  # 0.3, 2 rather than 3×10⁻¹, 2×10⁰
        loss_ax.yaxis.set_minor_formatter(_Plain(labelOnlyBase=False))
    smoothing = "" if window == 1 else f", running mean over {window} steps"
    dashed = " (dashed: validation)" if any(c.get("valid_loss") for c in curves.values()) else ""
    loss_ax.set(xlabel="step", ylabel="loss", title=f"training loss{smoothing}{dashed}")
    if accuracy:
        axes[1].set(xlabel="step", ylabel="%", title="validation action accuracy (teacher-forced)")
    for ax in axes:
        ax.grid(True, color="#dddddd", linewidth=0.8)
        ax.set_axisbelow(True)
    if title:
        fig.suptitle(title)
    fig.legend(loc="lower center", ncol=min(len(curves), 4), frameon=False)
    rows = -(-len(curves) // 4)  # legend rows, below the panels
    fig.tight_layout(rect=(0, 0.06 + 0.05 * rows, 1, 1))
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, format="png")
    return out_png


def plot_log_columns(run_dirs: dict[str, Path], panels: dict[str, str], out_png: str | Path,
                     smooth: int | None = None, title: str | None = None) -> Path:
    """Write a PNG with one panel per ``panels`` entry (log.csv column -> panel title): that column of each run
    of ``run_dirs`` (label -> run folder) against its step, as a running mean over ``smooth`` logged rows (None: a
    twentieth of the run's rows, at least 1). A run that does not log a column has no line in its panel; run i is
    drawn in ``COLOURS[i % 10]`` in every panel, the legend below them. The path written."""
    from matplotlib.figure import Figure

    if not run_dirs or not panels:
        raise InvalidValueError("plot_log_columns needs at least one run and one column")
    if smooth is not None and smooth < 1:
        raise InvalidValueError(f"smooth must be at least 1 row, got {smooth}")
    curves = {label: read_curves(d) for label, d in run_dirs.items()}
    absent = [column for column in panels if not any(c.get(column) for c in curves.values())]
    if absent:
        logged = sorted({k for c in curves.values() for k in c})
        raise InvalidValueError(f"no run logs {absent} yet; the runs log {logged}")
    fig = Figure(figsize=(max(SIZE[0], 3.7 * len(panels)), SIZE[1]), dpi=DPI)  # panels at least 370 px wide
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (column, panel_title) in zip(axes, panels.items(), strict=True):
        for i, (label, c) in enumerate(curves.items()):
            if not c.get(column):
                continue
            steps, values = zip(*c[column])
            window = max(1, len(values) // 20) if smooth is None else smooth
            ax.plot(steps, _running_mean(list(values), window), color=COLOURS[i % len(COLOURS)], linewidth=2,
                    label=label if column == next(k for k in panels if c.get(k)) else None)
        ax.set(xlabel="step", title=panel_title)
        ax.grid(True, color="#dddddd", linewidth=0.8)
        ax.set_axisbelow(True)
    if title:
        fig.suptitle(title)
    fig.legend(loc="lower center", ncol=min(len(curves), 4), frameon=False)
    rows = -(-len(curves) // 4)
    fig.tight_layout(rect=(0, 0.06 + 0.05 * rows, 1, 1))
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, format="png")
    return out_png
