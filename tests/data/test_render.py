"""Frames rendered again from trajectories: byte for byte the generated ones, resumable, clear errors."""

import shutil
from pathlib import Path

import pytest

from moca_sim.cli import main
from moca_sim.data.generate import GenerationOptions, generate_dataset
from moca_sim.data.render import PARTIAL, frame_folders, has_frames, render_dataset, trial_folders
from moca_sim.errors import InvalidValueError

OPTIONS = GenerationOptions(width=64, height=64, instance_masks=True)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    summary = generate_dataset(out, {"train": 2, "valid_seen": 1, "tests_seen": 1}, options=OPTIONS, progress=False)
    assert summary["saved"] == 4, summary
    return out


def trajectories_only(dataset: Path, into: Path) -> Path:
    """A copy of ``dataset`` without any frame: what a dataset kept as its trajectories holds."""
    shutil.copytree(dataset, into)
    for name in frame_folders(depth=True, instances=True):
        for folder in into.glob(f"**/{name}"):
            shutil.rmtree(folder)
    return into


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_rendered_frames_are_the_generated_ones_byte_for_byte(dataset, tmp_path):
    copy = trajectories_only(dataset, tmp_path / "copy")
    assert not any(has_frames(f) for f in trial_folders(copy))
    assert main(["render", "--data", str(copy), "--instance-masks", "--quiet"]) == 0
    assert files(copy) == files(dataset)  # every frame, every mask, and nothing else
    assert not list(copy.glob(f"**/{PARTIAL}"))


def test_a_second_run_renders_only_what_is_missing(dataset, tmp_path):
    copy = trajectories_only(dataset, tmp_path / "copy")
    first = trial_folders(copy)[0]
    shutil.copytree(dataset / first.relative_to(copy) / "raw_images", first / "raw_images")
    result = render_dataset(copy, progress=False)
    assert result == {"rendered": 2, "complete": 1, "failed": {}}
    assert render_dataset(copy, progress=False) == {"rendered": 0, "complete": 3, "failed": {}}


def test_depth_can_be_added_to_a_dataset_generated_without_it(dataset, tmp_path):
    copy = trajectories_only(dataset, tmp_path / "copy")
    result = render_dataset(copy, splits=("valid_seen",), depth=True, progress=False)
    assert result["rendered"] == 1
    (trial,) = trial_folders(copy, ("valid_seen",))
    assert has_frames(trial, depth=True) and not (trial / "instance_masks").exists()
    assert files(trial / "raw_images") == files(dataset / trial.relative_to(copy) / "raw_images")


def test_test_splits_are_not_rendered_and_bad_input_is_a_clear_error(dataset, tmp_path):
    assert all("tests_" not in str(f) for f in trial_folders(dataset))
    with pytest.raises(InvalidValueError, match="unknown split 'tests_seen'.*train, valid_seen"):
        trial_folders(dataset, ("tests_seen",))
    with pytest.raises(InvalidValueError, match="not a generated dataset"):
        render_dataset(tmp_path, progress=False)
