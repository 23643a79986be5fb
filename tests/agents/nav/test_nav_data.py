"""The navigation trainers on a navigation dataset (``--data``): a tiny dataset of 2-room houses (3 train episodes,
1 valid_seen, no frames); the environment poses its episodes in a seeded order, nav-il trains, checkpoints and
resumes exactly on them, A2C runs on them, and a folder that is not a navigation dataset is named."""

import csv
import json
from dataclasses import replace

import pytest
import torch

from agents import runs
from agents.nav.config import TINY_ENV
from agents.nav.env import DatasetEpisodes, teacher_action
from agents.nav.il import TINY, train_il
from agents.nav.rl import CONFIGS, train_rl
from moca_sim.cli import main
from moca_sim.data.navigation import NavigationOptions, generate_navigation_dataset, navigation_records
from moca_sim.errors import InvalidValueError

#: The tiny setup's environment with an episode cap long enough for a 2-room house's reference paths.
ENV = replace(TINY_ENV, max_steps=80)


def rows(folder):
    with (folder / runs.LOG).open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("nav_data") / "d"
    generate_navigation_dataset(out, {"train": 3, "valid_seen": 1}, options=NavigationOptions(rooms=2, width=40,
                                                                                               height=40),
                                progress=False)
    return out


def test_the_environment_poses_the_dataset_episodes_in_a_seeded_order(dataset):
    records = {r["id"]: r for r in navigation_records(dataset, "train")}
    env = ENV.make(str(dataset))
    try:
        assert isinstance(env, DatasetEpisodes) and len(env) == 3

        def order(seed, n):
            return [env.reset(seed=seed if k == 0 else None)[1]["record_id"] for k in range(n)]

        first = order(7, 6)
        assert sorted(first[:3]) == sorted(records) and sorted(first[3:]) == sorted(records)  # each once per pass
        assert order(7, 6) == first  # the same seed, the same order
        _, info = env.reset(seed=7, options={"episode_index": 4})
        assert info["record_id"] == first[4] and info["episode_index"] == 4
        record = records[info["record_id"]]
        assert env.unwrapped.episode.episode_id == record["episode_id"]
        done, taken = False, 0
        while not done:
            _, _, terminated, truncated, info = env.step(teacher_action(env))
            done, taken = terminated or truncated, taken + 1
        assert taken == len(record["reference_actions"]) + 1 and info["metrics"]["success"]  # the path, then Stop
    finally:
        env.close()


def test_imitation_trains_checkpoints_and_resumes_on_a_dataset(dataset, tmp_path):
    config = replace(TINY, env=ENV, steps=8, valid_every=8, data=str(dataset))
    full = train_il(tmp_path / "full", config, resume=False, progress=False)
    assert full["step"] == 8 and full["data"] == str(dataset.resolve()) and full["data_episodes"] == 3
    assert rows(tmp_path / "full")[-1]["valid_success"] != ""  # on the dataset's valid_seen episode
    losses = [float(r["loss"]) for r in rows(tmp_path / "full")]
    assert sum(losses[-2:]) < sum(losses[:2]), losses
    ckpt = runs.read_checkpoint(tmp_path / "full" / runs.CHECKPOINT, "nav-il")
    assert ckpt["config"]["data"] == str(dataset.resolve()) and ckpt["state"]["step"] == 8
    train_il(tmp_path / "half", replace(config, max_steps=4), resume=False, progress=False)
    resumed = train_il(tmp_path / "half", config, progress=False)
    assert resumed["step"] == 8 and len(rows(tmp_path / "half")) == 8
    assert resumed["loss"] == pytest.approx(full["loss"], rel=1e-5)
    with pytest.raises(InvalidValueError, match="trained with data="):  # the same folder without the dataset
        train_il(tmp_path / "full", replace(config, data=None), progress=False)


def test_a2c_runs_on_a_dataset(dataset, tmp_path):
    torch.set_num_threads(1)
    config = replace(CONFIGS["a2c"]["tiny"], env=ENV, timesteps=40, data=str(dataset))
    metrics = train_rl("a2c", tmp_path, config, resume=False, progress=False)
    assert metrics["timesteps"] == 40 and metrics["data"] == str(dataset.resolve()) and "valid_spl" in metrics
    assert (tmp_path / "sb3.zip").exists() and rows(tmp_path)


def test_a_folder_that_is_not_a_navigation_dataset_is_named(dataset, tmp_path, capsys):
    alfred = tmp_path / "alfred"
    alfred.mkdir()
    (alfred / "generation.json").write_text(json.dumps({"width": 300}))  # an ALFRED dataset's settings
    with pytest.raises(InvalidValueError, match="a dataset of the alfred task family, not navigation episodes"):
        train_il(tmp_path / "run", replace(TINY, data=str(alfred)), progress=False)
    assert not (tmp_path / "run").exists()
    for model in ("nav-il", "a2c", "trpo"):
        assert main(["train", model, "--config", "tiny", "--out", str(tmp_path / model), "--data", str(alfred)]) == 2
        assert "alfred task family" in capsys.readouterr().err
    assert main(["train", "nav-il", "--out", str(tmp_path / "x"), "--data", str(dataset), "--split",
                 "tests_seen"]) == 2
    assert "is a test split" in capsys.readouterr().err
    assert main(["train", "a2c", "--out", str(tmp_path / "y"), "--data", str(dataset), "--split",
                 "valid_unseen"]) == 2
    assert "has no split 'valid_unseen'" in capsys.readouterr().err
