"""The mask generator: ResNet-18 trunk, targets, instance decoding, training with resume, evaluation."""

import csv
import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from agents.maskgen import (
    CPU,
    MaskGenerator,
    ResNet18,
    evaluate_masks,
    load_maskgen,
    make_targets,
    read_checkpoint,
    train_maskgen,
)
from moca_sim.data.datasets import CLASS_VOCAB, FrameDataset
from moca_sim.data.generate import GenerationOptions, generate_dataset
from moca_sim.errors import InvalidValueError

#: A tiny model and run: width 0.25 at 64×64, a handful of steps.
TINY = replace(CPU, image_size=64, width=0.25, batch_size=4, eval_max_frames=4, sources=("trials",),
               trial_frame_every=1, epochs=1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("maskgen_data")
    options = GenerationOptions(width=64, height=64, instance_masks=True)
    generate_dataset(root, {"train": 1, "valid_seen": 1}, options=options, progress=False)
    return root


def test_resnet18_matches_torchvision_trunk():
    net = ResNet18()
    # torchvision resnet18 without fc: conv1 9,408 + bn1 128 + layer1 147,968 + layer2 525,568
    # + layer3 2,099,712 + layer4 8,393,728
    assert sum(p.numel() for p in net.parameters()) == 11_176_512
    assert {"conv1.weight", "layer2.0.downsample.0.weight", "layer4.1.bn2.running_var"} <= set(net.state_dict())
    assert net.encode(torch.zeros(2, 3, 224, 224)).shape == (2, 512, 7, 7)
    stages = net.forward_features(torch.zeros(1, 3, 64, 64))
    assert {k: v.shape[1:] for k, v in stages.items()} == {
        "C1": (64, 32, 32),
        "C2": (64, 16, 16),
        "C3": (128, 8, 8),
        "C4": (256, 4, 4),
        "C5": (512, 2, 2),
    }
    # the policies' encoder: any frame size in, 512×7×7 out
    frame = torch.randint(0, 256, (1, 3, 90, 120), dtype=torch.uint8)
    assert MaskGenerator().encode(frame).shape == (1, 512, 7, 7)


def test_targets_cut_touching_instances_of_one_class_only():
    instances = torch.full((6, 10), -1, dtype=torch.int32)
    instances[1:5, 1:4] = 0  # two cabinets side by side (columns 1-3 and 4-6) ...
    instances[1:5, 4:7] = 1
    instances[1:5, 7:9] = 2  # ... and a fridge touching the second
    cabinet, fridge = CLASS_VOCAB.index("Cabinet"), CLASS_VOCAB.index("Fridge")
    targets = make_targets({"instances": instances, "classes": torch.tensor([cabinet, cabinet, fridge])})
    expected = torch.zeros(6, 10, dtype=torch.long)
    expected[1:5, 1:7] = cabinet
    expected[1:5, 7:9] = fridge
    assert torch.equal(targets["semantic"], expected)
    boundary = torch.zeros(6, 10, dtype=torch.bool)
    boundary[1:5, 3:5] = True  # both sides of the cabinet-cabinet edge; edges against nothing or the fridge are not cut
    assert torch.equal(targets["boundary"], boundary)


def test_predict_splits_same_class_blobs_at_predicted_boundaries(monkeypatch):
    model = MaskGenerator(width=0.25, input_size=64)
    mug = CLASS_VOCAB.index("Mug")
    class_logits = torch.zeros(1, len(CLASS_VOCAB), 32, 32)
    class_logits[0, 0] = 5.0
    class_logits[0, mug, 8:24, 4:28] = 10.0  # one mug-class region ...
    class_logits[0, mug, 0:2, 0:2] = 10.0  # ... and a 4-pixel speck, under min_pixels
    boundary_logits = torch.full((1, 1, 32, 32), -10.0)
    boundary_logits[0, 0, 8:24, 15:17] = 10.0  # ... cut in two by a predicted boundary
    monkeypatch.setattr(model, "forward", lambda frames: (class_logits, boundary_logits))
    (detections,) = model.predict(np.zeros((32, 32, 3), dtype=np.uint8), min_pixels=8)
    assert [(d.class_id, d.class_name) for d in detections] == [(mug, "Mug")] * 2
    assert all(0 < d.score <= 1 for d in detections)
    left, right = sorted((d.mask for d in detections), key=lambda m: np.argwhere(m)[:, 1].mean())
    region = np.zeros((32, 32), dtype=bool)
    region[8:24, 4:28] = True
    assert not (left & right).any() and np.array_equal(left | right, region)  # boundary pixels given back
    assert left[8:24, 4:16].all() and right[8:24, 16:28].all()


class _Oracle(torch.nn.Module):
    """A "model" that returns confident logits of each frame's ground truth (looked up by the frame's pixels)."""

    def __init__(self, root, split):
        super().__init__()
        self.truth = {}
        for item in FrameDataset(root, split):
            targets = make_targets(item)
            logits = torch.nn.functional.one_hot(targets["semantic"], len(CLASS_VOCAB)).permute(2, 0, 1).float() * 20
            self.truth[item["frame"].numpy().tobytes()] = (logits, targets["boundary"][None].float() * 40 - 20)

    def forward(self, frames):
        pairs = [self.truth[f.numpy().tobytes()] for f in frames]
        return torch.stack([p[0] for p in pairs]), torch.stack([p[1] for p in pairs])


def test_evaluate_masks_scores_the_ground_truth_highly(dataset):
    metrics = evaluate_masks(_Oracle(dataset, "valid_seen"), dataset, "valid_seen", max_frames=6)
    assert metrics["n_frames"] == 6 and metrics["n_instances"] > 0
    assert metrics["semantic_miou"] == 1.0
    # not 1: an instance seen in pieces (a basin behind its faucet) decodes as one detection per piece
    assert min(metrics[k] for k in ("instance_mean_best_iou", "instance_recall50", "instance_precision50")) > 0.85


def _log(out):
    with (out / "log.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_train_checkpoints_resumes_exactly_and_evaluates(dataset, tmp_path):
    straight = train_maskgen(dataset, tmp_path / "straight", replace(TINY, max_steps=3, eval_splits=()), progress=False)
    assert straight["step"] == 3 and math.isfinite(straight["loss"])

    out = tmp_path / "resumed"
    first = train_maskgen(dataset, out, replace(TINY, max_steps=2, eval_splits=()), progress=False)
    assert first["step"] == 2
    ckpt = read_checkpoint(out / "checkpoint.pt")
    assert (ckpt["kind"], ckpt["step"], ckpt["config"]["width"]) == ("maskgen", 2, 0.25)
    metrics = train_maskgen(dataset, out, replace(TINY, max_steps=3), progress=False)
    rows = _log(out)
    assert [int(r["step"]) for r in rows] == [1, 2, 3] and list(rows[0]) == [
        "step",
        "epoch",
        "lr",
        "loss",
        "class_loss",
        "boundary_loss",
        "seconds",
    ]
    assert all(math.isfinite(float(r[k])) for r in rows for k in ("loss", "class_loss", "boundary_loss"))
    assert [r["loss"] for r in rows] == [r["loss"] for r in _log(tmp_path / "straight")]  # resumed = uninterrupted
    assert not list(out.glob("*.tmp"))

    for key in ("semantic_miou", "instance_mean_best_iou", "instance_recall50", "instance_precision50"):
        assert 0 <= metrics["valid_seen"][key] <= 1
    assert (
        all(0 <= v <= 1 for v in metrics["valid_seen"]["class_iou"].values()) and metrics["valid_seen"]["n_frames"] == 4
    )
    assert "valid_unseen" not in metrics  # the dataset has no such split

    model = load_maskgen(out / "checkpoint.pt")
    frames = FrameDataset(dataset, "valid_seen")[0]["frame"][None]
    assert len(model.predict(frames)) == 1
    with pytest.raises(InvalidValueError, match="width=0.25"):
        train_maskgen(dataset, out, replace(TINY, width=0.5), progress=False)


def test_checkpoint_of_another_kind_is_refused(tmp_path):
    torch.save({"kind": "moca_policy", "model": {}}, tmp_path / "checkpoint.pt")
    with pytest.raises(InvalidValueError, match="kind 'moca_policy'; expected kind 'maskgen'"):
        read_checkpoint(tmp_path / "checkpoint.pt")
    with pytest.raises(InvalidValueError, match="expected kind 'maskgen'"):
        train_maskgen(tmp_path / "no_data", tmp_path, TINY, progress=False)


def test_peak_region_finds_a_small_object_the_argmax_misses():
    from agents.maskgen.model import peak_region

    probs = np.full((20, 20), 0.02, dtype=np.float32)
    probs[5:8, 5:8] = 0.3          # a small object: likelier here than anywhere, but never the argmax class
    probs[6, 6] = 0.4
    probs[15:18, 15:18] = 0.1      # a weaker blob elsewhere is not part of it
    region = peak_region(probs)
    assert region.sum() == 9 and region[5:8, 5:8].all()
    assert peak_region(probs, relative=1.0).sum() == 1
    assert peak_region(np.zeros((4, 4), np.float32)) is None
    with pytest.raises(InvalidValueError, match="relative"):
        peak_region(probs, relative=0.0)
