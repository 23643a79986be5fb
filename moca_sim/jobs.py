"""Long jobs (generation, evaluation): a map over spawned worker processes, and the JSONL progress
logs that let a killed job resume where it stopped.

Workers start with the ``spawn`` method and build their own simulator and renderer (GL contexts
do not survive a fork); spawning runs the main script's top-level code again in each worker, so a
script that starts workers from there, outside ``if __name__ == "__main__":``, is refused at once
(it would start workers for ever). A progress log gets one JSON line per finished job, flushed as it
finishes; a line torn by a crash is ignored when the log is read back, so that job runs again.

Two backends run the same map (``backend=``): ``local``, the pool above on this machine, and
``ray``, a Ray cluster (``pip install 'moca_sim[ray]'``; docs/cluster.md). With Ray each worker is
an actor, one per CPU it asks for, that runs the initializer once and then job after job, so it
keeps its simulator and GL context as a pool worker does; jobs go to whichever actor is free, and
their results come back to this process, which writes the logs as with the local pool. An actor
whose process or node dies is restarted by Ray, and the job it held is given out again (up to
:data:`ATTEMPTS` times, then ``lost(job, reason)`` stands for its result).
"""

from __future__ import annotations

import ast
import json
import os
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path

from moca_sim.errors import InvalidValueError, MocaSimError


#: The backends of :func:`run_jobs`: spawned processes on this machine, or the actors of a Ray cluster.
BACKENDS = ("local", "ray")

#: How many times a job is given to a Ray worker before its worker's deaths count as its result.
ATTEMPTS = 3

#: Fault injection for tests: ``POSITION:SECONDS:MARKER`` makes the Ray worker that runs job number
#: POSITION of the list exit SECONDS into it, unless the file MARKER exists (it creates it first), so
#: the worker dies once, in the middle of that job.
FAULT_ENV = "MOCA_SIM_FAULT_INJECT"


def run_jobs(fn: Callable, jobs: list, workers: int | None, initializer: Callable | None = None,
             initargs: tuple = (), backend: str = "local", address: str | None = None,
             lost: Callable | None = None) -> Iterator:
    """``fn(job)`` of every job as they finish: in this process, in ``workers`` spawned processes, or
    (``backend="ray"``) in ``workers`` Ray actors of the cluster at ``address`` (None: the cluster
    this process is connected to, the one ``RAY_ADDRESS`` names or a local one; ``workers`` None:
    one per CPU of the cluster; see :func:`worker_count`).

    Spawned workers import the main script again, so a script that starts them from its top level
    without ``if __name__ == "__main__":`` is refused before any starts (see :func:`unguarded_call`).
    ``initializer(*initargs)`` runs once in each worker before its first job. With Ray, a job whose
    worker died :data:`ATTEMPTS` times gives ``lost(job, reason)`` (or, without ``lost``, stops the
    run with an error).
    """
    check_backend(backend)
    if backend == "ray":
        if jobs:
            count = worker_count(workers, backend, address)
            connect_ray(address)  # worker_count connects only when it has to count the cluster's CPUs
            yield from _run_ray(fn, jobs, count, initializer, initargs, lost)
        return
    workers = 1 if workers is None else workers
    if workers == 1 or len(jobs) <= 1:
        if initializer is not None:
            initializer(*initargs)
        for job in jobs:
            yield fn(job)
        return
    call = unguarded_call()
    if call is not None:
        raise MocaSimError(
            f"{call[0]}, line {call[1]}, starts {workers} worker processes from the script's top level. Workers "
            "start with the 'spawn' method, which runs the script's top-level code again in each of them, so they "
            "would start workers of their own, for ever. Put that code under `if __name__ == \"__main__\":` "
            "(or use workers=1).")
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(workers, initializer, initargs) as pool:
        yield from pool.imap_unordered(fn, jobs)


def check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise InvalidValueError(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def worker_count(workers: int | None, backend: str = "local", address: str | None = None) -> int:
    """The number of workers a run gets: ``workers``, or when it is None, 1 on the local backend
    and one per CPU of the Ray cluster (connecting to it, see :func:`connect_ray`)."""
    check_backend(backend)
    if backend == "local" and address is not None:
        raise InvalidValueError(f"--address {address} names a Ray cluster: give --backend ray with it")
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidValueError(f"--workers must be at least 1, got {workers!r}")
        return workers
    if backend == "local":
        return 1
    ray = connect_ray(address)
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def import_ray():
    """The ``ray`` module, or an error saying how to install it."""
    try:
        import ray
    except ImportError as exc:
        raise MocaSimError(f"--backend ray needs Ray, which is not installed ({exc}): "
                           "pip install 'moca_sim[ray]' (or pip install ray)") from None
    return ray


def connect_ray(address: str | None = None):
    """Connect this process to the Ray cluster at ``address`` (``auto``, ``HOST:PORT``, ``ray://...``;
    None: ``RAY_ADDRESS``, a cluster started on this machine, or else a new local one) unless it is
    connected already; the ``ray`` module. The connection stays until this process ends."""
    ray = import_ray()
    if not ray.is_initialized():
        _check_reachable(address, _resolve_address(address))
        try:
            ray.init(address=address, include_dashboard=False, logging_level="warning")
        except ConnectionError as exc:
            raise MocaSimError(f"no Ray cluster at --address {address}: start one with `ray start --head` "
                               f"(docs/cluster.md), or leave --address out for a local one ({exc})") from None
    return ray


def _resolve_address(address: str | None) -> str | None:
    """The HOST:PORT that ``ray.init(address)`` will connect to (``RAY_ADDRESS``, or for None and ``auto``
    the cluster last started on this machine), or None where it will start a cluster of its own."""
    try:
        from ray._private.services import get_ray_address_from_environment
    except ImportError:  # another Ray version: leave it to ray.init
        return address
    try:
        return get_ray_address_from_environment(address, None)
    except ConnectionError as exc:
        raise MocaSimError(f"no Ray cluster at --address {address}: start one with `ray start --head` "
                           f"(docs/cluster.md), or leave --address out for a local one ({exc})") from None
    except Exception:  # a private function: whatever goes wrong in it, ray.init decides
        return address


def _check_reachable(address: str | None, resolved: str | None, timeout: float = 10.0) -> None:
    """Refuse a cluster address where nothing answers, at once: Ray would keep trying for minutes."""
    import socket

    if not resolved or resolved == "auto" or ":" not in resolved:
        return
    host, _, port = resolved.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except ValueError:
        raise InvalidValueError(f"--address {resolved} is not HOST:PORT (or auto)") from None
    except OSError as exc:
        where = (f"--address {address}" if address and address != "auto" and resolved == address else
                 f"{resolved} (RAY_ADDRESS, or the cluster last started on this machine with `ray start`, which is "
                 "gone: `ray stop` forgets it)")
        raise MocaSimError(f"no Ray cluster answers at {where} ({exc}): start one with `ray start --head` "
                           "(docs/cluster.md), or check the address") from None


def worker_environment() -> dict[str, str]:
    """What a Ray worker's environment must hold: one thread for its numerics (unless
    ``OMP_NUM_THREADS`` is set here), and this process's GL backend choice and ``MOCA_SIM_*``
    variables where they are set (else each node chooses its GL backend, see :mod:`moca_sim.gl`)."""
    env = {"OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    for name, value in os.environ.items():
        if name in ("MUJOCO_GL", "PYOPENGL_PLATFORM") or name.startswith("MOCA_SIM_"):
            env[name] = value
    return env


class _RayWorker:
    """A Ray actor's state: ``fn`` and what its initializer set up in this process (a simulator is
    made by the first job and kept for the next, as in a pool worker)."""

    def __init__(self, fn: Callable, initializer: Callable | None, initargs: tuple):
        self.fn, self.error = fn, None
        try:
            if initializer is not None:
                initializer(*initargs)
        except Exception as exc:  # raised by ready(), so that the driver stops with it (a restart would fail again)
            self.error = exc

    def ready(self) -> int:
        if self.error is not None:
            raise self.error
        return os.getpid()

    def run(self, position: int, job):
        timer = _fault_timer(position)
        try:
            return self.fn(job)
        finally:
            if timer is not None:
                timer.cancel()


def _fault_timer(position: int) -> threading.Timer | None:
    """The timer that kills this process, where :data:`FAULT_ENV` asks for it on job ``position``."""
    spec = os.environ.get(FAULT_ENV)
    if not spec:
        return None
    at, seconds, marker = spec.split(":", 2)
    if int(at) != position:
        return None
    try:
        Path(marker).open("x").close()
    except FileExistsError:
        return None
    timer = threading.Timer(float(seconds), os._exit, (17,))
    timer.daemon = True
    timer.start()
    return timer


_RAY_ACTOR: list = []  # the actor class, made on first use (ray.remote needs ray imported)


def _run_ray(fn: Callable, jobs: list, workers: int, initializer: Callable | None, initargs: tuple,
             lost: Callable | None) -> Iterator:
    """:func:`run_jobs` on a Ray cluster: ``workers`` actors, one job at a time each, its next job as
    soon as it returns one; an actor's death puts its job back in the queue while Ray restarts it."""
    ray = import_ray()
    from ray.exceptions import RayActorError, RayTaskError
    from tqdm import tqdm

    if not _RAY_ACTOR:
        _RAY_ACTOR.append(ray.remote(_RayWorker))
    cpus = ray.cluster_resources().get("CPU", 0)
    if min(workers, len(jobs)) > cpus:
        tqdm.write(f"moca-sim: {min(workers, len(jobs))} Ray workers asked for, and the cluster has {cpus:g} CPUs: "
                   "the others start when nodes join", file=sys.stderr)
    options = {"num_cpus": 1, "max_restarts": -1, "max_task_retries": 0,
               "runtime_env": {"env_vars": worker_environment()}}
    actors = [_RAY_ACTOR[0].options(**options).remote(fn, initializer, initargs)
              for _ in range(min(workers, len(jobs)))]
    queue = deque(enumerate(jobs))
    attempts = [0] * len(jobs)
    pending: dict = {}  # a call's ObjectRef: (its actor, the (position, job) it runs, or None for ready())
    idle: list = []
    failures: dict = {}  # an actor's ready() calls failed in a row: at ATTEMPTS it is given up
    for actor in actors:
        pending[actor.ready.remote()] = (actor, None)
    done = 0  # jobs that gave their result (or were lost): an actor that never starts (no CPU free) is not waited for
    try:
        while done < len(jobs):
            if not pending:
                raise MocaSimError(f"every Ray worker died and could not be restarted; {len(jobs) - done} jobs not "
                                   "run (run the same command again to resume)")
            [ref], _ = ray.wait(list(pending), num_returns=1)
            actor, item = pending.pop(ref)
            try:
                result = ray.get(ref)
            except RayTaskError as exc:  # the initializer (or fn outside its own error handling) raised
                cause = getattr(exc, "cause", None)
                raise (cause if isinstance(cause, Exception) else exc) from None
            except RayActorError as exc:
                reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                if item is not None:
                    position, job = item
                    attempts[position] += 1
                    if attempts[position] < ATTEMPTS:
                        tqdm.write(f"moca-sim: a Ray worker died during job {position} ({reason}); "
                                   f"trying it again ({attempts[position] + 1} of {ATTEMPTS})", file=sys.stderr)
                        queue.appendleft(item)
                    elif lost is None:
                        raise MocaSimError(f"job {position} lost its Ray worker {ATTEMPTS} times: {reason}") from None
                    else:
                        done += 1
                        yield lost(job, f"its Ray worker died {ATTEMPTS} times: {reason}")
                else:
                    failures[actor] = failures.get(actor, 0) + 1
                if failures.get(actor, 0) < ATTEMPTS:  # once Ray has restarted it, it takes jobs again
                    pending[actor.ready.remote()] = (actor, None)
                _dispatch(queue, idle, pending)
                continue
            failures.pop(actor, None)
            idle.append(actor)
            _dispatch(queue, idle, pending)  # its next job first, then this one's result to the caller
            if item is not None:
                done += 1
                yield result
    finally:
        for actor in actors:
            ray.kill(actor, no_restart=True)


def _dispatch(queue: deque, idle: list, pending: dict) -> None:
    """Give queued jobs to idle actors."""
    while queue and idle:
        actor = idle.pop()
        item = queue.popleft()
        pending[actor.run.remote(*item)] = (actor, item)


def unguarded_call() -> tuple[str, int] | None:
    """The main script's file and line if the running code was called from its top level outside
    ``if __name__ == "__main__":`` (code a spawned worker would run again), else None.

    None too when there is no main script (an interactive session, ``python -c``), when the call
    does not come from the script's top level (a thread, say), or when its source cannot be read.
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None:
        return None
    frame = sys._getframe()
    while frame is not None and not (frame.f_globals is vars(main) and frame.f_code.co_name == "<module>"):
        frame = frame.f_back
    if frame is None:
        return None
    try:
        tree = ast.parse(Path(path).read_text(), path)
    except (OSError, SyntaxError, ValueError):
        return None
    line = frame.f_lineno
    guarded = any(node.body[0].lineno <= line <= node.body[-1].end_lineno
                  for node in ast.walk(tree) if isinstance(node, ast.If) and _is_main_test(node.test))
    return None if guarded else (path, line)


def _is_main_test(test: ast.expr) -> bool:
    """Whether an ``if`` test is ``__name__ == "__main__"`` (either way round)."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = (test.left, test.comparators[0])
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    constants = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and constants == ["__main__"]


def make_folder(path: str | Path) -> Path:
    """Create a job's output folder ``path`` (and its parents) if it is not there; a file in the way,
    or a folder that cannot be made, is an error naming it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InvalidValueError(f"output folder {path} is a file, or inside one: give a folder") from None
    except OSError as exc:
        raise InvalidValueError(f"output folder {path} cannot be made: {exc.strerror}") from None
    return path


def _check_file(path: Path, what: str) -> None:
    """Refuse a folder (or anything but a file) where a job keeps its file ``path``."""
    if path.exists() and not path.is_file():
        raise InvalidValueError(f"{path} is not a file but should be the {what}: move it away, "
                                "or use a new --out folder")


def read_jsonl(path: str | Path) -> list[dict]:
    """Every complete record of a JSONL log (none if it does not exist; a torn line is skipped)."""
    path = Path(path)
    _check_file(path, "job's JSONL log")
    records = []
    if path.exists():
        for line in path.read_text(errors="replace").splitlines():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


def open_log(path: str | Path):
    """Open a JSONL log for appending; a line torn by a crash is ended first, so the next record
    starts a line of its own (the torn one is then skipped by :func:`read_jsonl`)."""
    path = Path(path)
    _check_file(path, "job's JSONL log")
    log = path.open("a")
    if path.stat().st_size and path.read_bytes()[-1:] != b"\n":
        log.write("\n")
    return log


def append_jsonl(log, record: dict) -> None:
    """Write one record to an open log and flush it, so a crash right after loses nothing."""
    log.write(json.dumps(record, sort_keys=True) + "\n")
    log.flush()


def keep_settings(path: str | Path, settings: dict, what: str, defaults: dict | None = None) -> None:
    """Record a job's settings in ``path``, or check them against those recorded there: a job resumed
    into a folder must be the same job (``what`` names it in the error, e.g. "generated with").

    Settings compare as JSON (a tuple equals the list it is recorded as). A setting absent from the
    record (one added since the folder was made) counts as having had its value in ``defaults``.
    """
    path = Path(path)
    _check_file(path, "job's settings")
    settings = json.loads(json.dumps(settings))
    if path.exists():
        try:
            recorded = json.loads(path.read_text(errors="replace"))
        except json.JSONDecodeError as exc:
            raise InvalidValueError(f"{path} (the settings this folder was made with) is not valid JSON ({exc}): "
                                    "use a new --out folder") from None
        if not isinstance(recorded, dict):
            raise InvalidValueError(f"{path} (the settings this folder was made with) is not a JSON object: "
                                    "use a new --out folder")
        before = {**json.loads(json.dumps(defaults or {})), **recorded}
        if before != settings:
            changed = {k: (before.get(k), settings.get(k)) for k in sorted({*before, *settings})
                       if before.get(k) != settings.get(k)}
            raise InvalidValueError(f"{path.parent} was {what} other settings {changed} (was, now); "
                                    "use a new --out folder or the same settings")
    else:
        path.write_text(json.dumps(settings, indent=1, sort_keys=True))
