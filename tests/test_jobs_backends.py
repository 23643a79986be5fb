"""The choice of backend for long jobs, without Ray: bad choices are clear errors, and a missing Ray says how to
install it."""

import sys

import pytest

from moca_sim.cli import main
from moca_sim.errors import InvalidValueError, MocaSimError
from moca_sim.jobs import run_jobs, worker_count, worker_environment


def test_without_ray_the_ray_backend_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now fails, as where it is not installed
    with pytest.raises(MocaSimError, match=r"pip install 'moca_sim\[ray\]'"):
        list(run_jobs(abs, [1, 2], None, backend="ray"))
    code = main(["generate", "--out", str(tmp_path / "data"), "--train", "1", "--backend", "ray", "--quiet"])
    assert code == 2 and "pip install 'moca_sim[ray]'" in capsys.readouterr().err


def test_bad_backend_choices_are_clear_errors():
    with pytest.raises(InvalidValueError, match="local, ray"):
        worker_count(1, "dask")
    with pytest.raises(InvalidValueError, match="--backend ray"):
        worker_count(None, "local", "auto")
    with pytest.raises(InvalidValueError, match="at least 1"):
        worker_count(0, "ray")
    assert worker_count(None) == 1 and worker_count(3, "ray") == 3


def test_ray_workers_get_one_thread_and_this_process_gl_choice(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    monkeypatch.setenv("MOCA_SIM_SOMETHING", "x")
    env = worker_environment()
    assert env["OMP_NUM_THREADS"] == "1" and env["MUJOCO_GL"] == "osmesa" and env["MOCA_SIM_SOMETHING"] == "x"
