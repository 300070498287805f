"""MixReg baseline (Wang et al. 2020, https://arxiv.org/abs/2010.10814): train on convex mixtures of two
observations, lambda ~ Beta(0.2, 0.2) per sample with a random partner, and for behavioural cloning mix
the two cross-entropies with the same lambda."""

from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from .regularizers import Regularizer

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig


def draw_mixing(batch: int, alpha: float, device: torch.device) -> tuple[Tensor, Tensor]:
    """-> (weights (B,) ~ Beta(alpha, alpha) in [0, 1], partners (B,) a random permutation of the batch)."""
    concentration = torch.tensor(alpha, device=device)
    weights = torch.distributions.Beta(concentration, concentration).sample((batch,))
    return weights, torch.randperm(batch, device=device)


def mix_images(images: Tensor, weights: Tensor, partners: Tensor) -> Tensor:
    """(B, C, H, W): weights * own image + (1 - weights) * the partner's."""
    w = weights.to(images.dtype)[:, None, None, None]
    return w * images + (1 - w) * images[partners]


def mixed_cross_entropy(logits: Tensor, actions: Tensor, weights: Tensor, partners: Tensor) -> Tensor:
    """mean_i [w_i CE(logits_i, a_i) + (1 - w_i) CE(logits_i, a_partner(i))]."""
    own = F.cross_entropy(logits, actions, reduction="none")
    partner = F.cross_entropy(logits, actions[partners], reduction="none")
    return (weights * own + (1 - weights) * partner).mean()


class MixRegRegularizer(Regularizer):
    """Mixes whole observations: every camera with the same weight and partner, so one mixed label fits
    them all (`point_cameras` does not apply; the state is left unmixed). A sample's stacked frames mix
    with the same frames of its partner, with one weight."""

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.alpha = config.mixreg_alpha
        self._mixing: tuple[Tensor, Tensor] | None = None  # this step's (weights, partners)

    def augment(self, images: dict[str, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        first = next(iter(images.values()))
        weights, partners = draw_mixing(first.shape[0], self.alpha, first.device)
        self._mixing = weights, partners
        return {key: mix_images(x, weights, partners) for key, x in images.items()}

    def bc_loss(self, logits: Tensor, actions: Tensor) -> Tensor:
        assert self._mixing is not None, "augment draws the mixing before the BC loss"
        weights, partners = self._mixing
        self._mixing = None
        return mixed_cross_entropy(logits, actions, weights, partners)
