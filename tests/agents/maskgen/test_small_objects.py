"""What makes the mask generator see small objects: targets at its output's stride that keep every
object's cell, the size-weighted loss, the fine (stride-2) refinement path, metrics by mask size."""

import pytest
import torch

from agents.maskgen.metrics import SIZES, _Tally, evaluate_frames, size_bin
from agents.maskgen.model import MaskGenerator, decode_detections
from agents.maskgen.targets import MAX_WEIGHT, downsample_instances, make_targets, pixel_weights
from agents.maskgen.train import loss_terms, target_stride
from moca_sim.data.datasets import CLASS_VOCAB
from moca_sim.errors import InvalidValueError


def test_downsampling_keeps_the_smallest_instance_of_each_block():
    instances = torch.full((8, 8), -1, dtype=torch.int32)
    instances[:, :5] = 0  # a cabinet, 40 px
    instances[2, 6] = 1  # a one-pixel key, in the block of rows 2-3, columns 6-7
    instances[5, 4] = 2  # a one-pixel ring inside the cabinet's block (rows 4-5, columns 4-5)
    down = downsample_instances(instances, 2)
    assert down.shape == (4, 4) and down.dtype == instances.dtype
    assert down[1, 3] == 1 and down[2, 2] == 2  # both specks keep a cell
    assert (down[:, :2] == 0).all() and down[0, 3] == -1  # the cabinet's own blocks; an empty block stays empty
    assert torch.equal(downsample_instances(instances, 1), instances)
    with pytest.raises(InvalidValueError, match="7×8"):
        downsample_instances(instances[:7], 2)


def test_small_objects_weigh_more_in_the_class_loss():
    instances = torch.full((128, 128), -1, dtype=torch.int32)
    instances[:50, :50] = 0  # 2,500 px: above the reference area, weight 1
    instances[100:104, 100:104] = 1  # 16 px
    instances[120, 0] = 2  # 1 px: clipped
    w = pixel_weights(instances)
    assert w[0, 0] == 1.0 and w[127, 127] == 1.0  # a large object; nothing
    assert w[101, 101] == pytest.approx((0.06 * 128 * 128 / 16) ** 0.5)  # 7.8
    assert w[120, 0] == MAX_WEIGHT
    targets = make_targets({"instances": instances, "classes": torch.tensor([5, 6, 7])}, stride=2)
    assert {k: tuple(v.shape) for k, v in targets.items()} == {"semantic": (64, 64), "boundary": (64, 64),
                                                              "weight": (64, 64)}
    assert targets["semantic"][60, 0] == 7 and targets["weight"][60, 0] == MAX_WEIGHT  # the 1-px object's cell


def test_the_fine_path_outputs_at_stride_two_and_starts_as_the_coarse_heads():
    model = MaskGenerator(width=0.25, input_size=64)
    frames = torch.randint(0, 256, (2, 3, 64, 64), dtype=torch.uint8)
    logits = model.logits(frames)
    assert logits.shape == (2, len(CLASS_VOCAB) + 1, 32, 32)
    class_logits, boundary_logits = model(frames)
    assert class_logits.shape == (2, len(CLASS_VOCAB), 64, 64) and boundary_logits.shape == (2, 1, 64, 64)
    assert target_stride(model, (64, 64)) == 2 and target_stride(model, (128, 128)) == 4
    assert target_stride(model, (50, 50)) == 0  # no whole stride: the loss is taken at the frame's size
    model.fine_head.weight.data.normal_()
    assert not torch.allclose(model.logits(frames), logits)  # the fine path does change the output


def _speck_frames(n: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Grey noise frames, each with a 2×2-pixel red speck somewhere (the instance) — 4 px of 4,096."""
    frames = (torch.rand(n, 3, 64, 64, generator=generator) * 60 + 100).to(torch.uint8)
    instances = torch.full((n, 64, 64), -1, dtype=torch.int32)
    for k in range(n):
        r, c = (int(v) for v in torch.randint(4, 58, (2,), generator=generator))
        frames[k, :, r:r + 2, c:c + 2] = torch.tensor([230, 20, 20], dtype=torch.uint8).view(3, 1, 1)
        instances[k, r:r + 2, c:c + 2] = 0
    return frames, instances


def test_a_trained_generator_finds_objects_of_four_pixels(one_thread):
    """The end of the chain: a tiny model trained for 120 steps with the size-weighted loss at stride 2
    detects 2×2-pixel specks in frames it never saw (a stride-4 head's cell is 16 pixels)."""
    torch.manual_seed(0)
    generator = torch.Generator().manual_seed(0)
    model = MaskGenerator(width=0.25, input_size=64)
    apple = CLASS_VOCAB.index("Apple")
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(120):
        frames, instances = _speck_frames(8, generator)
        targets = [make_targets({"instances": i, "classes": torch.tensor([apple])}, stride=2) for i in instances]
        batch = [torch.stack([t[k] for t in targets]) for k in ("semantic", "boundary", "weight")]
        class_loss, boundary_loss = loss_terms(model, frames, *batch, 2, torch.tensor(5.0))
        optimizer.zero_grad()
        (class_loss + boundary_loss).backward()
        optimizer.step()
    frames, instances = _speck_frames(20, torch.Generator().manual_seed(1))
    ious = []
    for detections, truth in zip(model.predict(frames), instances, strict=True):
        speck = (truth == 0).numpy()
        ious.append(max([(d.mask & speck).sum() / (d.mask | speck).sum() for d in detections
                         if d.class_name == "Apple"], default=0.0))
    # a mask that covers the speck is what an interaction needs (ALFRED's rule picks the instance it overlaps most)
    assert sum(iou > 0 for iou in ious) >= 17, ious
    assert float(torch.tensor(ious).median()) >= 0.4, ious


def test_instances_of_four_pixels_are_kept():
    logits = torch.zeros(len(CLASS_VOCAB), 16, 16)
    logits[0] = 5.0
    logits[CLASS_VOCAB.index("Apple"), 3:5, 3:5] = 10.0  # 4 px
    logits[CLASS_VOCAB.index("Mug"), 10, 10:13] = 10.0  # 3 px: under MIN_PIXELS
    detections = decode_detections(logits, torch.full((1, 16, 16), -10.0))
    assert [d.class_name for d in detections] == ["Apple"]


def test_metrics_count_by_size_and_by_class():
    assert [size_bin(n) for n in (4, 99, 100, 999, 1000)] == [
        "small (<100 px)", "small (<100 px)", "medium (100-1000 px)", "medium (100-1000 px)", "large (>=1000 px)"]
    tally = _Tally()
    tally.add("small (<100 px)", 0, True)
    tally.add("small (<100 px)", 0, False)
    tally.add("small (<100 px)", 2, True)
    table = tally.table(list(SIZES))
    assert table["small (<100 px)"] == {"recall50": 0.5, "precision50": 1.0, "n_instances": 2, "n_detections": 1}
    assert table["large (>=1000 px)"]["n_instances"] == 0


def test_ground_truth_scores_one_in_every_size_bin():
    """evaluate_masks on a stub that returns the ground truth: recall and precision 1 by size and class."""
    instances = torch.full((64, 64), -1, dtype=torch.int32)
    instances[:40, :40] = 0  # 1,600 px
    instances[50:60, 50:60] = 1  # 100 px
    instances[45:47, 2:4] = 2  # 4 px
    classes = torch.tensor([CLASS_VOCAB.index(c) for c in ("Fridge", "Mug", "Apple")])
    logits = torch.nn.functional.one_hot(make_targets({"instances": instances, "classes": classes})["semantic"],
                                         len(CLASS_VOCAB)).permute(2, 0, 1).float() * 20
    item = {"frame": torch.zeros(3, 64, 64, dtype=torch.uint8), "instances": instances, "classes": classes}

    class Stub(torch.nn.Module):
        def forward(self, frames):
            return logits[None].repeat(len(frames), 1, 1, 1), torch.full((len(frames), 1, 64, 64), -20.0)

    result = evaluate_frames(Stub(), [item, item])
    assert {k: (v["recall50"], v["precision50"], v["n_instances"]) for k, v in result["by_size"].items()} == {
        "small (<100 px)": (1.0, 1.0, 2), "medium (100-1000 px)": (1.0, 1.0, 2), "large (>=1000 px)": (1.0, 1.0, 2)}
    assert set(result["by_class"]) == {"Fridge", "Mug", "Apple"}
