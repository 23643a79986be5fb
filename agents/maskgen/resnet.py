"""ResNet-18 (He et al. 2016) in plain torch: the mask generator's backbone and the policies' frozen visual encoder.

The layout and parameter names follow torchvision's ``resnet18`` (``conv1``, ``bn1``, ``layer1`` ..
``layer4``, each block ``conv1``/``bn1``/``conv2``/``bn2`` and a ``downsample`` of 1×1 conv + BN where the
shape changes), without the average pool and ``fc`` classifier. With the default ``width=1.0`` the trunk
is exactly torchvision's: 11,176,512 parameters, stage widths 64-128-256-512, and a 224×224 input gives
512×7×7 features (MOCA's visual input). ``width`` scales every stage's channels for a cheaper CPU model.
"""

from __future__ import annotations

import torch
from torch import nn

from moca_sim.errors import InvalidValueError

#: Stage channels of ResNet-18 at ``width=1.0``.
STAGE_WIDTHS = (64, 128, 256, 512)
#: Stage names: C2..C5 have strides 4, 8, 16 and 32.
STAGES = ("C2", "C3", "C4", "C5")
#: The stem's output (conv1, BN, ReLU; before the max-pool), at stride 2.
STEM = "C1"


class BasicBlock(nn.Module):
    """Two 3×3 conv-BN layers with a residual connection (1×1 conv-BN on the shortcut where the shape changes)."""

    def __init__(self, in_channels: int, channels: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, channels, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(channels)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or in_channels != channels:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_channels, channels, 1, stride, bias=False), nn.BatchNorm2d(channels)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shortcut = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(out)) + shortcut)


class ResNet18(nn.Module):
    """The ResNet-18 trunk (stem + four stages of two :class:`BasicBlock` each), no classifier.

    Input: a normalised float image batch [B, in_channels, H, W]. ``channels`` maps each stage name
    to its width (``round(w * width)``, at least 8).
    """

    def __init__(self, in_channels: int = 3, width: float = 1.0):
        super().__init__()
        if width <= 0:
            raise InvalidValueError(f"ResNet18 width multiplier must be positive, got {width}")
        widths = [max(8, round(w * width)) for w in STAGE_WIDTHS]
        self.channels = dict(zip(STAGES, widths, strict=True))
        self.conv1 = nn.Conv2d(in_channels, widths[0], 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(widths[0])
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        previous = widths[0]
        for k, channels in enumerate(widths):
            stride = 1 if k == 0 else 2
            setattr(
                self,
                f"layer{k + 1}",
                nn.Sequential(BasicBlock(previous, channels, stride), BasicBlock(channels, channels)),
            )
            previous = channels
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        for m in self.modules():  # zero-init the last BN of each residual branch: every block starts as the identity
            if isinstance(m, BasicBlock):
                nn.init.zeros_(m.bn2.weight)

    def forward_features(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """The stem's and every stage's output: ``{"C1": stride 2, "C2": 4, "C3": 8, "C4": 16, "C5": 32}``."""
        stem = self.relu(self.bn1(self.conv1(x)))
        x = self.maxpool(stem)
        out = {STEM: stem}
        for name, layer in zip(STAGES, (self.layer1, self.layer2, self.layer3, self.layer4), strict=True):
            x = layer(x)
            out[name] = x
        return out

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """The last stage's features [B, channels["C5"], H/32, W/32] (512×7×7 for a 224×224 input at width 1)."""
        return self.forward_features(x)["C5"]
