"""The Ray backend of generation and evaluation: the same files as the local workers, and a worker killed in the
middle of a trial costs a retry, not the run.

Ray is an optional extra (``pip install 'moca_sim[ray]'``, about 250 MB installed), not in ``.[test]``: without
it these tests are skipped. One local Ray cluster of 2 CPUs serves the whole module; the trials are tiny.
"""

import json
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'moca_sim[ray]'); "
                          "the Ray backend's tests need it")

from moca_sim.data.generate import GenerationOptions, generate_dataset, read_progress  # noqa: E402
from moca_sim.eval.runner import EvalSettings, evaluate  # noqa: E402
from moca_sim.jobs import FAULT_ENV, read_jsonl  # noqa: E402

OPTIONS = GenerationOptions(width=64, height=64)
COUNTS = {"train": 3}


@pytest.fixture(scope="module", autouse=True)
def cluster():
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="warning")  # a new one, always
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory) -> Path:
    """The reference: the dataset made in this process."""
    out = tmp_path_factory.mktemp("local_1")
    summary = generate_dataset(out, COUNTS, 1, OPTIONS, progress=False)
    assert summary["saved"] == 3, summary
    return out


def files(root: Path) -> dict[str, bytes]:
    """Every file a dataset folder holds but its progress log, by path: the trials (traj_data.json, frames),
    splits.json, generation.json, and summary.json without this run's timing."""
    found = {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
             if p.is_file() and p.name not in ("progress.jsonl", "summary.json")}
    summary = json.loads((root / "summary.json").read_text())
    summary.pop("this_run")
    found["summary.json"] = json.dumps(summary, sort_keys=True).encode()
    return found


def assert_same_dataset(ours: Path, reference: Path) -> None:
    a, b = files(ours), files(reference)
    assert sorted(a) == sorted(b)
    assert any("raw_images" in name for name in a)
    assert [name for name in a if a[name] != b[name]] == []
    assert not list(ours.glob("**/*.partial"))


def test_two_local_workers_and_ray_write_the_same_bytes_as_one_worker(one_worker, tmp_path):
    generate_dataset(tmp_path / "local_2", COUNTS, 2, OPTIONS, progress=False)
    assert_same_dataset(tmp_path / "local_2", one_worker)
    summary = generate_dataset(tmp_path / "ray", COUNTS, None, OPTIONS, progress=False, backend="ray")
    assert summary["this_run"]["workers"] == 2 and summary["this_run"]["backend"] == "ray"  # one per CPU
    assert_same_dataset(tmp_path / "ray", one_worker)


def test_a_worker_killed_in_the_middle_of_a_trial_is_replaced_and_the_trial_done_again(one_worker, tmp_path,
                                                                                        monkeypatch, capfd):
    marker = tmp_path / "killed"
    monkeypatch.setenv(FAULT_ENV, f"1:0.5:{marker}")  # the worker of the second trial exits 0.5 s into it, once
    summary = generate_dataset(tmp_path / "ray", COUNTS, 2, OPTIONS, progress=False, backend="ray")
    assert marker.exists()
    assert "a Ray worker died during job 1" in capfd.readouterr().err
    assert summary["saved"] == 3 and not summary["failed"]
    assert sorted(r["index"] for r in read_progress(tmp_path / "ray")) == [0, 1, 2]  # one record each
    assert_same_dataset(tmp_path / "ray", one_worker)


def episodes(out: Path) -> list[dict]:
    """An evaluation's episode records in the split's order, without their timing."""
    records = [{k: v for k, v in r.items() if k != "seconds"} for r in read_jsonl(out / "episodes.jsonl")]
    return sorted(records, key=lambda r: r["trial"])


def test_an_evaluation_gives_the_same_episodes_and_summary_on_every_backend(one_worker, tmp_path):
    settings = EvalSettings("random", str(one_worker), "train", seed=3)
    runs = {"local_1": (1, "local"), "local_2": (2, "local"), "ray": (2, "ray")}
    results = {}
    for name, (workers, backend) in runs.items():
        summary = evaluate(settings, tmp_path / name, workers, max_episodes=2, progress=False, backend=backend)
        assert summary["this_run"]["errors"] == 0 and summary["missing"] == 0
        summary.pop("this_run")
        results[name] = (episodes(tmp_path / name), summary)
    assert len(results["local_1"][0]) == 2 and all(r["steps"] for r in results["local_1"][0])
    assert results["local_2"] == results["local_1"]
    assert results["ray"] == results["local_1"]


def test_a_job_that_kills_its_worker_every_time_is_given_up_after_three_tries(capfd):
    import os

    from moca_sim.jobs import ATTEMPTS, run_jobs

    results = list(run_jobs(os._exit, [3], 1, backend="ray", lost=lambda job, reason: ("lost", job, reason)))
    assert [r[:2] for r in results] == [("lost", 3)] and f"died {ATTEMPTS} times" in results[0][2]
    assert capfd.readouterr().err.count("a Ray worker died during job 0") == ATTEMPTS - 1


def test_more_workers_than_cpus_runs_on_those_that_start(capfd):
    from moca_sim.jobs import run_jobs

    assert sorted(run_jobs(abs, [-1, -2, -3, -4], 3, backend="ray")) == [1, 2, 3, 4]
    assert "the others start when nodes join" in capfd.readouterr().err


def test_given_workers_and_no_connection_yet_it_connects_itself():
    """--workers N skips counting the cluster's CPUs, which is where a run used to connect: it must still connect."""
    import math

    from moca_sim.jobs import run_jobs

    ray.shutdown()
    assert sorted(run_jobs(math.sqrt, [4.0, 9.0], 2, backend="ray")) == [2.0, 3.0]
