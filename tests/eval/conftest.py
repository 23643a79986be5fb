"""A small generated dataset shared by the evaluation tests."""

from pathlib import Path

import pytest

from moca_sim.data.generate import GenerationOptions, generate_dataset

COUNTS = {"valid_seen": 3, "valid_unseen": 2, "tests_seen": 1}


@pytest.fixture(scope="session")
def eval_data(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval_data")
    summary = generate_dataset(out, COUNTS, options=GenerationOptions(width=96, height=96), progress=False)
    assert summary["saved"] == sum(COUNTS.values()), summary
    return out
