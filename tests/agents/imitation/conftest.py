"""A tiny dataset with instance masks and a mask generator trained on it for a few steps, shared by
the imitation tests (the end-to-end path: generate, train maskgen, cache features, train policies)."""

from dataclasses import replace
from pathlib import Path

import pytest

from agents.maskgen.train import CPU, train_maskgen
from moca_sim.data.generate import GenerationOptions, generate_dataset

#: A maskgen small enough to train in seconds: width 0.25 at 64×64 (2×2 features), three steps.
TINY_MASKGEN = replace(CPU, image_size=64, width=0.25, batch_size=4, max_steps=3, eval_splits=(), sources=("trials",),
                       trial_frame_every=1)


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("imitation_data")
    summary = generate_dataset(
        root,
        {"train": 2, "valid_seen": 1},
        options=GenerationOptions(width=64, height=64, instance_masks=True),
        progress=False,
    )
    assert summary["saved"] == 3, summary
    return root


@pytest.fixture(scope="session")
def tiny_maskgen(tiny_data, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("imitation_maskgen")
    train_maskgen(tiny_data, out, TINY_MASKGEN, progress=False)
    return out / "checkpoint.pt"
