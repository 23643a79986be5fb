"""Long jobs (generation, evaluation): a map over spawned worker processes, and the JSONL progress
logs that let a killed job resume where it stopped.

Workers start with the ``spawn`` method and build their own simulator and renderer (GL contexts
do not survive a fork). A progress log gets one JSON line per finished job, flushed as it
finishes; a line torn by a crash is ignored when the log is read back, so that job runs again.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

from moca_sim.errors import InvalidValueError


def run_jobs(fn: Callable, jobs: list, workers: int, initializer: Callable | None = None, initargs: tuple = ()) -> Iterator:
    """``fn(job)`` of every job as they finish: in this process, or in ``workers`` spawned processes."""
    if workers == 1 or len(jobs) <= 1:
        if initializer is not None:
            initializer(*initargs)
        for job in jobs:
            yield fn(job)
        return
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(workers, initializer, initargs) as pool:
        yield from pool.imap_unordered(fn, jobs)


def read_jsonl(path: str | Path) -> list[dict]:
    """Every complete record of a JSONL log (none if it does not exist; a torn line is skipped)."""
    path = Path(path)
    records = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


def open_log(path: str | Path):
    """Open a JSONL log for appending; a line torn by a crash is ended first, so the next record
    starts a line of its own (the torn one is then skipped by :func:`read_jsonl`)."""
    path = Path(path)
    log = path.open("a")
    if path.stat().st_size and path.read_bytes()[-1:] != b"\n":
        log.write("\n")
    return log


def append_jsonl(log, record: dict) -> None:
    """Write one record to an open log and flush it, so a crash right after loses nothing."""
    log.write(json.dumps(record, sort_keys=True) + "\n")
    log.flush()


def keep_settings(path: str | Path, settings: dict, what: str) -> None:
    """Record a job's settings in ``path``, or check them against those recorded there: a job resumed
    into a folder must be the same job (``what`` names it in the error, e.g. "generated with")."""
    path = Path(path)
    if path.exists():
        before = json.loads(path.read_text())
        if before != settings:
            changed = {k: (before.get(k), v) for k, v in settings.items() if before.get(k) != v}
            raise InvalidValueError(f"{path.parent} was {what} other settings {changed} (was, now); "
                                    "use a new --out folder or the same settings")
    else:
        path.write_text(json.dumps(settings, indent=1, sort_keys=True))
