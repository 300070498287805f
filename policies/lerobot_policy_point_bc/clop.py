"""CLOP baseline (Bertoin & Rachelson 2022, https://arxiv.org/abs/2205.09939): a channel-consistent local
permutation of the last feature map during training; positions visited in a random order each swap with
a random 4-neighbour with probability alpha, the same permutation in every channel."""

from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from .regularizers import Regularizer

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig

NEIGHBOURS = ((-1, 0), (1, 0), (0, -1), (0, 1))  # (row, col) steps: up, down, left, right


def local_permutation(batch: int, height: int, width: int, alpha: float, device: torch.device) -> Tensor:
    """(B, h * w) long: output position p reads input position perm[b, p]; one permutation per sample.

    The swaps are sequential (a value can travel on), vectorised over the batch: h * w small steps.
    """
    n = height * width
    perm = torch.arange(n, device=device).repeat(batch, 1)  # (B, n)
    steps = torch.tensor(NEIGHBOURS, device=device)  # (4, 2)
    swap = torch.rand(batch, n, device=device) < alpha  # (B, n)
    step = steps[torch.randint(0, len(NEIGHBOURS), (batch, n), device=device)]  # (B, n, 2)
    rows = torch.arange(n, device=device) // width
    cols = torch.arange(n, device=device) % width
    target_rows, target_cols = rows + step[..., 0], cols + step[..., 1]  # (B, n)
    inside = (target_rows >= 0) & (target_rows < height) & (target_cols >= 0) & (target_cols < width)
    partner = torch.where(swap & inside, target_rows * width + target_cols, rows * width + cols)  # (B, n)
    for p in torch.randperm(n).tolist():
        q = partner[:, p : p + 1]  # (B, 1); q == p means no swap
        here, there = perm[:, p : p + 1].clone(), perm.gather(1, q)
        perm[:, p : p + 1] = there
        perm.scatter_(1, q, here)
    return perm


def clop(fmap: Tensor, alpha: float, perm: Tensor | None = None) -> Tensor:
    """(B, C, h, w) with positions permuted by `perm` (B, h * w) (drawn when None), values untouched."""
    batch, channels, height, width = fmap.shape
    if perm is None:
        perm = local_permutation(batch, height, width, alpha, fmap.device)
    flat = fmap.flatten(2)  # (B, C, h * w)
    return flat.gather(2, perm[:, None, :].expand(-1, channels, -1)).view_as(fmap)


class ClopRegularizer(Regularizer):
    """CLOP on each regularised camera's last-stage map (a permutation commutes with the ReLU after it)."""

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.keys = set(config.point_image_keys)
        self.alpha = config.clop_alpha

    def feature_map(self, key: str, fmap: Tensor) -> Tensor:
        return clop(fmap, self.alpha) if key in self.keys else fmap
