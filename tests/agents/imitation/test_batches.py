"""Batches of cached-feature demonstrations: the model batch's fields, small masks, colour-swap copies."""

import pytest
import torch

from agents.imitation.batches import FeatureTrajectories, make_batch, small_masks
from agents.imitation.train import cache_policy_features
from agents.moca.model import IGNORE, START_ACTION
from moca_sim.data.datasets import build_language_vocab
from moca_sim.errors import InvalidValueError


def _item(steps: int, interactions: list[int], size: int = 16) -> dict:
    interact = torch.zeros(steps, dtype=torch.bool)
    interact[interactions] = True
    masks = torch.zeros((len(interactions), size, size), dtype=torch.bool)
    masks[:, 4:12, 4:12] = True
    return {"features": torch.randn(steps, 8, 2, 2), "goal": torch.tensor([5, 6, 2]),
            "instructions": [torch.tensor([7, 1]), torch.tensor([8, 9, 1, 2])], "actions": torch.arange(3, 3 + steps),
            "classes": interact.long() * 4, "interact": interact, "masks": masks,
            "subgoal_progress": torch.zeros(steps), "overall_progress": torch.arange(1, steps + 1) / steps}


def test_make_batch_pads_joins_and_places_masks():
    batch = make_batch([_item(4, [1]), _item(6, [2, 5])], mask_size=8)
    assert batch["features"].shape == (2, 6, 8, 2, 2) and batch["lengths"].tolist() == [4, 6]
    assert batch["instructions"][0].tolist() == [7, 1, 8, 9, 1, 2]  # every step description, in order
    assert batch["actions"][0, 4:].tolist() == [IGNORE, IGNORE]  # padding is ignored by the losses
    assert batch["prev_actions"][:, 0].tolist() == [START_ACTION] * 2
    assert batch["prev_actions"][1, 1:].tolist() == batch["actions"][1, :-1].tolist()  # teacher forcing
    assert batch["masks_small"].shape == (2, 6, 8, 8)
    has_mask = batch["masks_small"].flatten(2).any(2)
    assert has_mask.tolist() == batch["interact"].tolist()  # a mask exactly at the interaction steps
    assert batch["masks_small"][0, 1, 2:6, 2:6].all() and batch["masks_small"][0, 1].sum() == 16
    assert "masks_small" not in make_batch([_item(4, [1])])


def test_small_masks_keep_a_mask_smaller_than_a_cell():
    masks = torch.zeros((2, 64, 64), dtype=torch.bool)
    masks[0, 10, 20] = True  # one pixel: under half of any 8×8 cell
    masks[1] = True
    small = small_masks(masks, 8)
    assert small[0].sum() == 1 and small[0, 1, 2] and small[1].all()
    assert small_masks(torch.zeros((0, 64, 64), dtype=torch.bool), 8).shape == (0, 8, 8)


def test_colour_swap_draws_copies_per_epoch_and_off_means_originals(tiny_data, tiny_maskgen):
    features = cache_policy_features(tiny_data, tiny_maskgen, progress=False)
    vocab = build_language_vocab(tiny_data)
    swapped = FeatureTrajectories(tiny_data, "train", features, vocab, masks=False, colour_swap=True, seed=1)
    plain = FeatureTrajectories(tiny_data, "train", features, vocab, masks=False, colour_swap=False, seed=1)
    copies = torch.load(next(features.glob("train/*/trial_*/features.pt")), weights_only=True)["features"]
    assert copies.shape[0] == 3  # the original and two colour swaps
    originals = [plain[i]["features"] for i in range(len(plain))]

    def chosen(epoch: int) -> list[int]:
        swapped.set_epoch(epoch)
        return [int(not torch.equal(swapped[i]["features"], originals[i])) for i in range(len(swapped))]

    draws = [chosen(e) for e in range(6)]
    assert draws[0] == chosen(0)  # a pure function of (seed, epoch, item)
    assert any(sum(d) for d in draws) and any(0 in d for d in draws)  # swapped copies and originals both drawn
    plain.set_epoch(3)
    assert all(torch.equal(plain[i]["features"], originals[i]) for i in range(len(plain)))


def test_missing_features_are_an_error_that_says_how_to_make_them(tiny_data, tmp_path):
    items = FeatureTrajectories(tiny_data, "train", tmp_path, build_language_vocab(tiny_data), masks=False,
                                colour_swap=False, seed=0)
    with pytest.raises(InvalidValueError, match="moca-sim features"):
        items[0]
