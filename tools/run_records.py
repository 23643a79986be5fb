"""The records of a results run: the small files its tables are written from, kept in git.

A results tool (``tools/results.py``) writes everything into its ``--out`` folder: the dataset, its
frames and features, checkpoints, evaluations. Most of that is large and can be made again from
something small; all of it is lost with the machine it was made on. The records (``--records``,
``results/alfred``) keep the small part, at the same paths relative to ``--out``: each evaluation's
``summary.json`` and ``episodes.jsonl``, each training's ``metrics.json``, ``log.csv`` and TensorBoard
events, the minutes each step took, and the dataset as one archive (:data:`DATASET_ARCHIVE`) of its
``traj_data.json`` files and generation records, without frames (``moca-sim render`` draws them again,
byte for byte). :func:`restore` puts the recorded files back into a fresh ``--out``; :func:`save` adds a
finished step's files; :func:`check_settings` refuses records made with other settings.

The navigation tools (``tools/results_nav.py`` and the tables built on its agents) keep their small checkpoints
in the records too: :func:`run_trainings` runs their trainings two at a time and copies each run's folder into
the records as the trainer writes it, so a training cut off with its machine resumes from its last checkpoint on
the next one.
"""

from __future__ import annotations

import argparse
import io
import json
import shutil
import subprocess
import sys
import tarfile
import time
from dataclasses import dataclass
from pathlib import Path

#: The dataset's archive, relative to ``--out`` and to the records.
DATASET_ARCHIVE = "data.tar.xz"
#: The settings file of the records: the options that decide what every recorded file holds.
SETTINGS = "settings.json"


def check_settings(records: Path, settings: dict) -> None:
    """Write ``settings`` into fresh ``records``, or raise SystemExit if the records were made with others."""
    path = records / SETTINGS
    if path.exists():
        recorded = json.loads(path.read_text())
        differ = {k: (recorded.get(k), v) for k, v in settings.items() if recorded.get(k) != v}
        if differ:
            listed = ", ".join(f"{k}: recorded {a!r}, asked {b!r}" for k, (a, b) in sorted(differ.items()))
            raise SystemExit(f"the records in {records} were made with other settings ({listed}); use those "
                             "settings, or give another --records folder")
        return
    records.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(settings, indent=1, sort_keys=True) + "\n")


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file())


def restore(out: Path, records: Path) -> list[Path]:
    """Copy every recorded file that ``out`` lacks into it and unpack the dataset's archive if ``out`` has no
    dataset; the files restored (relative to ``out``)."""
    restored = []
    for source in _files(records) if records.is_dir() else []:
        rel = source.relative_to(records)
        if rel.name == SETTINGS and len(rel.parts) == 1:
            continue
        target = out / rel
        if rel.as_posix() == DATASET_ARCHIVE:
            if not (out / "data" / "progress.jsonl").exists():
                unpack_dataset(source, out / "data")
                restored.append(Path("data"))
        elif not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
            restored.append(rel)
    return restored


def save(out: Path, records: Path, paths: tuple[Path, ...]) -> None:
    """Copy ``paths`` (files or folders under ``out``; those missing are skipped) into ``records``."""
    for path in paths:
        for source in _files(path) if path.is_dir() else [path] if path.is_file() else []:
            target = records / source.relative_to(out)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)


def _dataset_members(data: Path) -> list[Path]:
    """What the archive keeps of a dataset: its top-level files and each trial's ``traj_data.json``."""
    return sorted([p for p in data.iterdir() if p.is_file()] + list(data.glob("*/*/*/traj_data.json")))


def archive_dataset(data: Path, archive: Path) -> int:
    """Write ``data``'s trajectories and generation records into ``archive`` (tar.xz; the same files always
    give the same bytes: sorted, no times or owners); how many files it holds."""
    members = _dataset_members(data)
    archive.parent.mkdir(parents=True, exist_ok=True)
    partial = archive.with_name(archive.name + ".partial")
    with tarfile.open(partial, "w:xz", preset=9) as tar:
        for path in members:
            payload = path.read_bytes()
            info = tarfile.TarInfo(path.relative_to(data).as_posix())
            info.size, info.mode = len(payload), 0o644
            tar.addfile(info, io.BytesIO(payload))
    partial.replace(archive)
    return len(members)


def unpack_dataset(archive: Path, data: Path) -> None:
    """Unpack an :func:`archive_dataset` archive into ``data`` (a dataset without frames)."""
    data.mkdir(parents=True, exist_ok=True)
    with tarfile.open(archive, "r:xz") as tar:
        tar.extractall(data, filter="data")


#: The file a finished training run writes last (``agents.runs.METRICS``): a run that has it is done.
METRICS = "metrics.json"


@dataclass(frozen=True)
class Training:
    """One training command of a results tool: the run folder it writes, its command line, and the run folders
    whose trainings must have finished before it starts (a checkpoint it starts from)."""

    run: Path
    argv: tuple[str, ...]
    after: tuple[Path, ...] = ()

    @property
    def finished(self) -> bool:
        return (self.run / METRICS).is_file()


def sync(out: Path, records: Path | None, folder: Path) -> int:
    """Copy each file under ``folder`` (in ``out``) that ``records`` lacks or holds another version of (by size
    and modification time) into ``records``; how many were copied (0 with no records)."""
    copied = 0
    for source in _files(folder) if records is not None and folder.is_dir() else []:
        target = records / source.relative_to(out)
        if target.is_file():
            a, b = source.stat(), target.stat()
            if (a.st_size, a.st_mtime_ns) == (b.st_size, b.st_mtime_ns):
                continue
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, target)
        copied += 1
    return copied


def run_trainings(trainings: list[Training], out: Path, records: Path | None, jobs: int = 2, poll: float = 10.0,
                  env: dict | None = None) -> list[Training]:
    """Run the unfinished ``trainings``, at most ``jobs`` at once, each once those it waits for have finished; the
    ones started, in order. Each one's output goes to ``out/logs/<run folder's name>.log``. While a training
    runs, the files its folder gains or rewrites (its checkpoint, as the trainer saves it) are copied into
    ``records`` every ``poll`` seconds, and once more when it ends: the records hold every run as far as it got,
    so on a fresh machine :func:`restore` gives the trainer back its last checkpoint and it resumes there.

    A training that fails is reported at once; the others running go on to their end, no new one starts, and
    then SystemExit names the failed commands and their logs. An interrupt (Ctrl-C) stops every training (each
    keeps its last checkpoint), copies what they wrote into ``records`` and is raised again."""
    waiting = [t for t in trainings if not t.finished]
    for t in waiting:
        missing = [a for a in t.after if not any(a == w.run for w in trainings)]
        if missing:
            raise ValueError(f"{t.run} waits for {missing}, which no training in the list writes")
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    running: dict[Training, tuple[subprocess.Popen, object]] = {}
    started: list[Training] = []
    failed: list[str] = []
    try:
        while waiting or running:
            for t in list(waiting):
                if len(running) >= jobs or failed:
                    break
                if all((a / METRICS).is_file() for a in t.after):
                    waiting.remove(t)
                    log = (logs / f"{t.run.name}.log").open("a")
                    print("$", " ".join(t.argv), flush=True)
                    running[t] = (subprocess.Popen(t.argv, env=env, stdout=log, stderr=subprocess.STDOUT), log)
                    started.append(t)
            if failed and not running:
                break
            if not running:
                blocked = ", ".join(str(t.run) for t in waiting)
                raise SystemExit(f"trainings {blocked} wait for runs that did not finish")
            time.sleep(poll)
            for t, (process, log) in list(running.items()):
                sync(out, records, t.run)
                if process.poll() is None:
                    continue
                log.close()
                del running[t]
                if process.returncode != 0:
                    failed.append(f"{' '.join(t.argv)} (exit {process.returncode}; its output: {log.name})")
                    print(f"failed: {failed[-1]}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        for t, (process, log) in running.items():
            process.terminate()
            process.wait()
            log.close()
            sync(out, records, t.run)
        raise
    if failed:
        raise SystemExit("trainings failed: " + "; ".join(failed))
    return started


def positive(text: str) -> int:
    """An argparse type: a whole number of at least 1 (``--episodes``, ``--jobs``)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number of at least 1, got {text!r}")
    return value


def add_arguments(parser, default: str) -> None:
    """Add ``--records`` (default ``default``) and ``--jobs`` to a results tool's ``parser``."""
    parser.add_argument("--records", default=default,
                        help="the run's records, kept in git: restored into --out first, every training's folder "
                        f"copied in as it is written, every evaluated episode as it ends (default {default}; '' for "
                        "none)")
    parser.add_argument("--jobs", type=positive, default=2, help="trainings at once (default 2, one per core)")


def open_records(out: Path, records: str, settings: dict) -> Path | None:
    """The records folder ``records`` (None for ''), checked against ``settings`` and restored into ``out``."""
    if not records:
        return None
    folder = Path(records)
    check_settings(folder, settings)
    restored = restore(out, folder)
    if restored:
        print(f"restored {len(restored)} files from {folder}", flush=True)
    return folder
