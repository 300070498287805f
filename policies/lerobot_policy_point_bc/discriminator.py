"""POINT's discriminator D(p, f): tells whether a point p came from the image that gave the feature f.
Its losses live here as functions so that tests and analyses can call them without a policy."""

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn


def _mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, out_dim))


class PointDiscriminator(nn.Module):
    """p (..., n, 2) and f (..., feature_dim) -> logits (..., n).

    The architecture is this project's reconstruction (POINT.md, *open*): p through an MLP 2->e->e,
    f through an MLP feature_dim->e->e, concatenated, then an MLP 2e->e->1.
    """

    def __init__(self, feature_dim: int = 256, embed_dim: int = 64):
        super().__init__()
        self.point_net = _mlp(2, embed_dim, embed_dim)
        self.feature_net = _mlp(feature_dim, embed_dim, embed_dim)
        self.joint_net = nn.Sequential(nn.ReLU(), _mlp(2 * embed_dim, embed_dim, 1))

    def forward(self, points: Tensor, features: Tensor) -> Tensor:
        p = self.point_net(points)  # (..., n, e)
        f = self.feature_net(features).unsqueeze(-2).expand_as(p)  # (..., n, e)
        return self.joint_net(torch.cat([p, f], dim=-1)).squeeze(-1)  # (..., n)


def random_partners(batch_size: int, device: torch.device | str = "cpu") -> Tensor:
    """(B,) index j != i for every i, uniform over the other samples of the batch."""
    offsets = torch.randint(1, batch_size, (batch_size,), device=device)
    return (torch.arange(batch_size, device=device) + offsets) % batch_size


def discriminator_loss(
    disc: nn.Module, points: Tensor, features: Tensor, partners: Tensor
) -> tuple[Tensor, Tensor]:
    """Eqn. 3: BCE on positive pairs (p_i, f_i) and negative pairs (p_j, f_i); -> (loss, accuracy).

    The loss is the sum of both BCE means, so a fresh D starts at 2 ln 2 = 1.386.
    """
    pos = disc(points, features)  # (B, n)
    neg = disc(points[partners], features)  # (B, n)
    loss = F.binary_cross_entropy_with_logits(pos, torch.ones_like(pos)) + F.binary_cross_entropy_with_logits(
        neg, torch.zeros_like(neg)
    )
    accuracy = 0.5 * ((pos > 0).float().mean() + (neg < 0).float().mean())
    return loss, accuracy.detach()


def position_penalty(disc: nn.Module, points: Tensor, features: Tensor) -> Tensor:
    """Eqn. 4/5: mean log D(p_i, f_i) on positive pairs, via logsigmoid so it never reaches -inf.

    Minimising it makes the features stop telling where the attended points are.
    """
    return F.logsigmoid(disc(points, features)).mean()


def confusion_penalty(disc: nn.Module, points: Tensor, features: Tensor, partners: Tensor) -> Tensor:
    """Pushes D towards 0.5 on matching and on shuffled pairs alike: BCE of both with target 1/2.

    Unlike Eqn. 4 it cannot be met by features that make D say "no" to every pair: only features that
    leave D unable to tell the pairs apart reach its minimum (ln 2 per pair kind, 2 ln 2 in all).
    """
    pos = disc(points, features)  # (B, n)
    neg = disc(points[partners], features)  # (B, n)
    half = torch.full_like(pos, 0.5)
    return F.binary_cross_entropy_with_logits(pos, half) + F.binary_cross_entropy_with_logits(neg, half)


class _ReverseGradient(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x: Tensor) -> Tensor:
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad: Tensor) -> Tensor:
        return -grad


def minimax_penalty(disc: nn.Module, points: Tensor, features: Tensor, partners: Tensor) -> Tensor:
    """The encoder maximises D's own loss (Eqn. 3) through a gradient-reversal layer on the features
    (Ganin & Lempitsky 2015): the value is D's loss, the gradient the encoder gets is its negative."""
    loss, _ = discriminator_loss(disc, points, _ReverseGradient.apply(features), partners)
    return loss
