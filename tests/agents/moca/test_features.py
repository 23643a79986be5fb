"""The feature cache: shapes, colour-swapped copies, resuming, and refusing other settings."""

import pytest
import torch

from agents.maskgen.model import MaskGenerator
from agents.maskgen.train import KIND
from agents.moca.features import FEATURES, cache_features
from moca_sim.data.generate import GenerationOptions, generate_dataset
from moca_sim.errors import InvalidValueError


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("features")
    data = root / "data"
    generate_dataset(data, {"valid_seen": 1}, options=GenerationOptions(width=64, height=64), progress=False)
    torch.manual_seed(0)
    model = MaskGenerator(width=0.25, input_size=64)
    ckpt = root / "maskgen.pt"
    torch.save({"kind": KIND, "model": model.state_dict(), "n_classes": model.n_classes,
                "config": {"width": 0.25, "image_size": 64}}, ckpt)
    return data, ckpt


def test_features_are_cached_once_per_trial_with_their_colour_swaps(setup, tmp_path):
    data, ckpt = setup
    assert cache_features(data, "valid_seen", ckpt, tmp_path, swaps=2, progress=False) == {"cached": 1, "skipped": 0}
    (path,) = tmp_path.glob(f"valid_seen/*/*/{FEATURES}")
    saved = torch.load(path, weights_only=True)["features"]
    steps = len(list((data / path.parent.relative_to(tmp_path) / "raw_images").glob("*.jpg")))
    assert saved.dtype == torch.float16 and saved.shape == (3, steps, 128, 2, 2)  # width 0.25: 128 channels; 64 px: 2×2
    assert not torch.equal(saved[0], saved[1])  # a swapped copy sees other colours
    before = path.stat().st_mtime_ns
    assert cache_features(data, "valid_seen", ckpt, tmp_path, swaps=2, progress=False) == {"cached": 0, "skipped": 1}
    assert path.stat().st_mtime_ns == before
    with pytest.raises(InvalidValueError, match="other settings"):
        cache_features(data, "valid_seen", ckpt, tmp_path, swaps=1, progress=False)
    with pytest.raises(InvalidValueError, match="test split"):
        cache_features(data, "tests_seen", ckpt, tmp_path / "t", progress=False)
