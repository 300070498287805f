"""The IMPALA ResNet encoder of the POINT paper, split at the last conv stage so that GradCAM++ and
feature-map regularizers can reach the 32x8x8 activations (https://arxiv.org/abs/1802.01561)."""

import torch
from torch import Tensor, nn

IMPALA_CHANNELS = (16, 32, 32)


def impala_map_size(size: int, n_stages: int = len(IMPALA_CHANNELS)) -> int:
    """Side of the last stage's map: each 3x3 stride-2 pad-1 max-pool maps n to ceil(n / 2)."""
    for _ in range(n_stages):
        size = (size + 1) // 2
    return size


class ResidualBlock(nn.Module):
    """relu, conv3x3, relu, conv3x3, plus the identity."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv0 = nn.Conv2d(channels, channels, 3, padding=1)
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1)

    def forward(self, x: Tensor) -> Tensor:
        return x + self.conv1(torch.relu(self.conv0(torch.relu(x))))


class ConvSequence(nn.Sequential):
    """One IMPALA stage: conv3x3, max-pool 3x3 stride 2 pad 1, two residual blocks."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__(
            nn.Conv2d(in_channels, out_channels, 3, padding=1),
            nn.MaxPool2d(3, stride=2, padding=1),
            ResidualBlock(out_channels),
            ResidualBlock(out_channels),
        )


def impala_stages(in_channels: int) -> nn.Sequential:
    """The three IMPALA stages (16, 32, 32 channels): (B, C, H, W) -> (B, 32, h, w) before the last ReLU."""
    channels = (in_channels, *IMPALA_CHANNELS)
    return nn.Sequential(
        *(ConvSequence(c_in, c_out) for c_in, c_out in zip(channels[:-1], channels[1:], strict=True))
    )


class ImpalaEncoder(nn.Module):
    """(B, C, H, W) image -> (B, feature_dim) feature; 622,144 parameters at 64x64x3 and 256 features.

    `stages` ends at the raw last-stage output (before the ReLU); `out_relu` is a module, so the
    map after the ReLU is also a layer that hooks (pytorch-grad-cam) can target.
    """

    def __init__(self, in_channels: int, image_hw: tuple[int, int], feature_dim: int = 256):
        super().__init__()
        self.stages = impala_stages(in_channels)
        self.out_relu = nn.ReLU()
        self.map_hw = (impala_map_size(image_hw[0]), impala_map_size(image_hw[1]))
        self.fc = nn.Linear(IMPALA_CHANNELS[-1] * self.map_hw[0] * self.map_hw[1], feature_dim)

    def feature_map(self, images: Tensor) -> Tensor:
        return self.stages(images)  # (B, 32, h, w), before the ReLU

    def head(self, fmap: Tensor, relu_applied: bool = False) -> Tensor:
        """The part behind the last stage: relu (unless already applied), flatten, linear, relu."""
        x = fmap if relu_applied else self.out_relu(fmap)
        return torch.relu(self.fc(torch.flatten(x, 1)))  # (B, feature_dim)

    def forward(self, images: Tensor) -> Tensor:
        return self.head(self.feature_map(images))
