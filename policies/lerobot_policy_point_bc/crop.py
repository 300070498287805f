"""Crop baseline: DrQ's random shift (Kostrikov et al. 2020, https://arxiv.org/abs/2004.13649): pad each
image by 4 px with replicated borders and crop it back to its size at a random offset, per sample."""

from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from .regularizers import Regularizer

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig


def random_shift(images: Tensor, pad: int, offsets: Tensor | None = None) -> Tensor:
    """(B, C, H, W) -> (B, C, H, W): the replicate-padded image cropped at `offsets` (B, 2) = (row, col)
    in [0, 2 * pad] (drawn uniformly per sample when None), so content moves by at most `pad` px.

    One gather on the images' device: no per-sample loop.
    """
    batch, _, height, width = images.shape
    if offsets is None:
        offsets = torch.randint(0, 2 * pad + 1, (batch, 2), device=images.device)
    padded = F.pad(images, (pad, pad, pad, pad), mode="replicate").permute(0, 2, 3, 1)  # (B, H+2p, W+2p, C)
    rows = torch.arange(height, device=images.device)[None] + offsets[:, :1]  # (B, H)
    cols = torch.arange(width, device=images.device)[None] + offsets[:, 1:]  # (B, W)
    samples = torch.arange(batch, device=images.device)[:, None, None]
    return padded[samples, rows[:, :, None], cols[:, None, :]].permute(0, 3, 1, 2)  # (B, C, H, W)


class CropRegularizer(Regularizer):
    """Random shift of every regularised camera's images, drawn independently per camera and sample; a
    sample's stacked frames (`n_obs_steps`, on channels) all move by the same shift."""

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.keys = set(config.point_image_keys)
        self.pad = config.crop_pad

    def augment(self, images: dict[str, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        return {key: random_shift(x, self.pad) if key in self.keys else x for key, x in images.items()}
