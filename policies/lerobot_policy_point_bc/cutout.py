"""Cutout baseline (DeVries & Taylor 2017, https://arxiv.org/abs/1708.04552): one square hole per image,
centred uniformly over the image (so it may hang over a border and be clipped there), filled with 0."""

from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from .regularizers import Regularizer

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig


def cutout_holes(
    shape: tuple[int, ...], size: int, centres: Tensor | None = None, device: torch.device | None = None
) -> Tensor:
    """(B, H, W) bool, True inside each sample's size x size square at `centres` (B, 2) = (row, col),
    drawn uniformly over the pixels when None, clipped at the borders."""
    batch, height, width = shape[0], shape[-2], shape[-1]
    if centres is None:
        centres = torch.stack(
            [
                torch.randint(0, height, (batch,), device=device),
                torch.randint(0, width, (batch,), device=device),
            ],
            dim=1,
        )
    start = centres - size // 2  # (B, 2) top-left corner, possibly outside the image
    rows = torch.arange(height, device=centres.device)[None]  # (1, H)
    cols = torch.arange(width, device=centres.device)[None]  # (1, W)
    in_rows = (rows >= start[:, :1]) & (rows < start[:, :1] + size)  # (B, H)
    in_cols = (cols >= start[:, 1:]) & (cols < start[:, 1:] + size)  # (B, W)
    return in_rows[:, :, None] & in_cols[:, None, :]


def cutout(images: Tensor, size: int, centres: Tensor | None = None) -> Tensor:
    """(B, C, H, W) with one clipped square per sample set to 0 in every channel."""
    holes = cutout_holes(images.shape, size, centres, images.device)
    return images.masked_fill(holes[:, None], 0.0)


class CutoutRegularizer(Regularizer):
    """Cutout on every regularised camera's images, one hole per camera and sample, in the same place on
    every stacked frame (`n_obs_steps`, on channels)."""

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.keys = set(config.point_image_keys)
        self.size = config.cutout_size

    def augment(self, images: dict[str, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        return {key: cutout(x, self.size) if key in self.keys else x for key, x in images.items()}
