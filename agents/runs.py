"""What every training run of ``agents/`` shares: its files and its random streams.

A run lives in one folder: ``checkpoint.pt`` (a dict tagged with its ``kind``, written atomically by
:func:`save_atomic`), ``log.csv`` (one row per optimiser step, opened by :func:`open_csv_log`, which
drops the rows past the checkpoint a resumed run continues from), the same scalars for TensorBoard
in ``tensorboard/`` (:class:`TrainingLog` writes both) and ``metrics.json``. Every random
choice of a step or an epoch comes from :func:`seeded_generator`, a pure function of (seed, stream,
n), so a run resumed from its checkpoint continues exactly where it stopped.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import torch

from moca_sim.errors import InvalidValueError

CHECKPOINT = "checkpoint.pt"
LOG = "log.csv"
METRICS = "metrics.json"
TENSORBOARD = "tensorboard"


def save_atomic(obj: dict, path: Path) -> None:
    """``torch.save`` to a temporary name, then rename: a crash never leaves half a file at ``path``."""
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def read_checkpoint(path: str | Path, kinds: str | tuple[str, ...]) -> dict:
    """A checkpoint (on the CPU) whose ``kind`` is one of ``kinds``; any other file is an error naming both.
    The name ``reference`` is the committed reference checkpoint of that kind (:mod:`agents.reference`)."""
    from agents.reference import REFERENCE, reference_path

    kinds = (kinds,) if isinstance(kinds, str) else kinds
    path = reference_path(kinds) if str(path) == REFERENCE else Path(path)
    if not path.is_file():
        raise InvalidValueError(f"checkpoint {path} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # not a torch file, or one holding arbitrary objects
        raise InvalidValueError(f"{path} is not a moca_sim checkpoint ({type(e).__name__}: {e})") from e
    found = ckpt.get("kind") if isinstance(ckpt, dict) else None
    if found not in kinds:
        raise InvalidValueError(
            f"{path} is a checkpoint of kind {found!r}; expected kind {' or '.join(map(repr, kinds))}"
        )
    return ckpt


def open_csv_log(path: Path, columns: tuple[str, ...], keep_until_step: int | None):
    """``path`` opened for writing as a CSV of ``columns``, keeping its rows up to ``keep_until_step``
    (None: none); the file and its ``csv.DictWriter``. Rows past the checkpoint a run resumes from are
    dropped, since those steps are done again."""
    rows = []
    if keep_until_step is not None and path.exists():
        with path.open(newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["step"]) <= keep_until_step]
    f = path.open("w", newline="")
    writer = csv.DictWriter(f, columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return f, writer


class TrainingLog:
    """A run's ``log.csv`` and, with the same scalars, its TensorBoard event files in ``tensorboard/``.

    ``TrainingLog(out_dir, columns, resume_step)`` keeps the rows of ``log.csv`` up to
    ``resume_step`` (None: a fresh run, which also removes the event files of an earlier one) and
    starts TensorBoard's writer with ``purge_step = resume_step + 1``, so the steps a resumed run does
    again replace the old ones instead of being drawn twice. :meth:`write` adds one row: to
    ``log.csv`` (the ``columns``; others are ignored) and, for every column but ``step`` that the row
    fills, a scalar at the row's ``step``: ``losses/<name>`` for the names in ``losses`` (by default
    each column whose name has ``loss`` in it) and ``charts/<name>`` for the rest (learning rate,
    validation accuracy, seconds, ...). Both are flushed at each row, so a killed run loses none it
    logged. Use it as a context manager (or call :meth:`close`)::

        with runs.TrainingLog(out, LOG_COLUMNS, state["step"] if resuming else None) as log:
            ...
            log.write({"step": step, "loss": f"{loss:.6f}", "lr": lr})

    ``tensorboard --logdir <out_dir>/tensorboard`` (or a folder above several runs) shows it live.
    """

    def __init__(self, out_dir: str | Path, columns: Iterable[str], resume_step: int | None,
                 losses: Iterable[str] | None = None):
        from torch.utils.tensorboard import SummaryWriter  # tensorboard is slow to import; only trainers need it

        self.columns = tuple(columns)
        if "step" not in self.columns:
            raise InvalidValueError(f"a training log needs a 'step' column; got columns {list(self.columns)}")
        self.losses = frozenset(c for c in self.columns if "loss" in c) if losses is None else frozenset(losses)
        unknown = sorted(self.losses - set(self.columns))
        if unknown:
            raise InvalidValueError(f"loss columns {unknown} are not among the columns {list(self.columns)}")
        out = Path(out_dir)
        self.path, self.tensorboard_dir = out / LOG, out / TENSORBOARD
        if resume_step is None and self.tensorboard_dir.is_dir():
            for old in self.tensorboard_dir.glob("events.out.tfevents.*"):
                old.unlink()
        self._file, self._csv = open_csv_log(self.path, self.columns, resume_step)
        purge = None if resume_step is None else resume_step + 1
        self._tb = SummaryWriter(str(self.tensorboard_dir), purge_step=purge)

    def tag(self, name: str) -> str:
        """TensorBoard's name of column ``name``: ``losses/<name>`` or ``charts/<name>``."""
        return f"{'losses' if name in self.losses else 'charts'}/{name}"

    def write(self, row: Mapping[str, object]) -> None:
        """One row: a line of ``log.csv`` and its filled numeric columns as TensorBoard scalars."""
        if row.get("step") in (None, ""):
            raise InvalidValueError(f"a training log row needs a step; got {dict(row)}")
        step = int(row["step"])
        scalars = {}
        for name in self.columns:
            value = row.get(name)
            if name == "step" or value is None or value == "":
                continue
            try:
                scalars[name] = float(value)
            except (TypeError, ValueError) as e:
                raise InvalidValueError(f"log column {name!r} at step {step} is not a number: {value!r}") from e
        self._csv.writerow(row)
        self._file.flush()
        for name, value in scalars.items():
            self._tb.add_scalar(self.tag(name), value, step)
        self._tb.flush()

    def close(self) -> None:
        self._file.close()
        self._tb.close()

    def __enter__(self) -> TrainingLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def seeded_generator(seed: int, stream: int, n: int) -> torch.Generator:
    """A torch generator that is a pure function of (seed, stream, n)."""
    return torch.Generator().manual_seed(int(np.random.SeedSequence([seed, stream, n]).generate_state(1)[0]))
