"""The discriminator and POINT's losses on synthetic data with a known answer: D finds a planted
position in features, and the penalty removes position from features that vanilla BC keeps."""

import math

import pytest
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot_policy_point_bc.discriminator import (
    PointDiscriminator,
    confusion_penalty,
    discriminator_loss,
    minimax_penalty,
    position_penalty,
    random_partners,
)
from torch import nn

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def positions_and_points(batch: int, n: int = 4) -> tuple[torch.Tensor, torch.Tensor]:
    """Uniform positions in [-1, 1]^2 and n points jittered around each, as the map sampler would give."""
    pos = torch.rand(batch, 2) * 2 - 1
    return pos, (pos[:, None, :] + 0.05 * torch.randn(batch, n, 2)).clamp(-1, 1)


def train_disc(disc: nn.Module, optimizer, points, features, repeat: int = 4) -> float:
    for _ in range(repeat):
        loss, acc = discriminator_loss(disc, points, features.detach(), random_partners(points.shape[0]))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return acc.item()


def test_random_partners_are_never_the_sample_itself():
    torch.manual_seed(0)
    partners = torch.stack([random_partners(5) for _ in range(2_000)])
    assert (partners != torch.arange(5)).all()
    assert set(partners[:, 0].tolist()) == {1, 2, 3, 4}


def test_fresh_discriminator_loss_is_two_ln_two():
    torch.manual_seed(0)
    pos, points = positions_and_points(512)
    loss, acc = discriminator_loss(PointDiscriminator(), points, torch.randn(512, 256), random_partners(512))
    assert abs(loss.item() - 2 * math.log(2)) < 0.05
    assert abs(acc.item() - 0.5) < 0.1


def test_discriminator_finds_a_planted_position():
    torch.manual_seed(0)
    embed = nn.Sequential(nn.Linear(2, 256), nn.Tanh())  # features that encode the position
    disc = PointDiscriminator(feature_dim=256, embed_dim=64)
    optimizer = torch.optim.Adam(disc.parameters(), lr=1e-3)
    for _ in range(150):
        pos, points = positions_and_points(128)
        with torch.no_grad():
            features = embed(pos)
        acc = train_disc(disc, optimizer, points, features)
    assert acc > 0.75
    # Features that hold no position leave D at chance.
    pos, points = positions_and_points(512)
    _, acc = discriminator_loss(disc, points, embed(torch.rand(512, 2) * 2 - 1), random_partners(512))
    assert abs(acc.item() - 0.5) < 0.1


PENALTIES = {
    "positive": lambda disc, points, features: position_penalty(disc, points, features),
    "confusion": lambda disc, points, features: confusion_penalty(
        disc, points, features, random_partners(points.shape[0])
    ),
    "minimax": lambda disc, points, features: minimax_penalty(
        disc, points, features, random_partners(points.shape[0])
    ),
}


def short_training(point_lambda: float, steps: int = 250, seed: int = 0, loss: str = "positive") -> float:
    """BC of a label that ignores position, from inputs that hold it; -> D's final accuracy."""
    torch.manual_seed(seed)
    encoder = nn.Sequential(nn.Linear(4, 64), nn.ReLU(), nn.Linear(64, 32), nn.ReLU())
    head = nn.Linear(32, 2)
    disc = PointDiscriminator(feature_dim=32, embed_dim=64)
    bc_opt = torch.optim.Adam([*encoder.parameters(), *head.parameters()], lr=3e-3)
    disc_opt = torch.optim.Adam(disc.parameters(), lr=1e-3)
    accs = []
    for _ in range(steps):
        pos, points = positions_and_points(128)
        label = torch.randint(0, 2, (128,))
        inputs = torch.cat([pos, F.one_hot(label, 2).float()], dim=1)
        features = encoder(inputs)
        accs.append(train_disc(disc, disc_opt, points, features))
        disc.requires_grad_(False)
        penalty = PENALTIES[loss](disc, points, features)
        total = F.cross_entropy(head(features), label) + point_lambda * penalty
        disc.requires_grad_(True)
        bc_opt.zero_grad()
        total.backward()
        bc_opt.step()
    return sum(accs[-50:]) / 50


def test_point_penalty_lowers_the_accuracy_that_vanilla_bc_keeps_high():
    """Measured on 3 seeds: vanilla 0.92-0.96, POINT (lambda 1) 0.81-0.87. The positive-pairs penalty
    of Eqn. 4/5 moves D toward chance but, in 250 steps, not to it (see the README's notes)."""
    vanilla, point = short_training(0.0), short_training(1.0)
    assert vanilla > 0.85
    assert point < vanilla - 0.05


@pytest.mark.parametrize("loss", ["confusion", "minimax"])
def test_the_other_point_losses_also_lower_what_vanilla_keeps(loss):
    assert short_training(1.0, loss=loss) < short_training(0.0) - 0.05


def test_confusion_penalty_is_smallest_where_d_cannot_tell():
    points, features = torch.rand(64, 4, 2), torch.randn(64, 8)
    partners = random_partners(64)
    blind = PointDiscriminator(feature_dim=8)
    nn.init.zeros_(blind.joint_net[-1][-1].weight)
    nn.init.zeros_(blind.joint_net[-1][-1].bias)  # logit 0 everywhere: D says 1/2 to every pair
    assert confusion_penalty(blind, points, features, partners).item() == pytest.approx(2 * math.log(2))
    sure = PointDiscriminator(feature_dim=8)
    nn.init.constant_(sure.joint_net[-1][-1].bias, 3.0)
    assert confusion_penalty(sure, points, features, partners).item() > 2 * math.log(2) + 0.5


def test_minimax_penalty_is_d_loss_with_its_gradient_reversed():
    torch.manual_seed(0)
    disc = PointDiscriminator(feature_dim=8)
    points, partners = torch.rand(16, 4, 2), random_partners(16)
    f1 = torch.randn(16, 8, requires_grad=True)
    f2 = f1.detach().clone().requires_grad_(True)
    value = minimax_penalty(disc, points, f1, partners)
    reference, _ = discriminator_loss(disc, points, f2, partners)
    assert torch.allclose(value, reference)
    value.backward()
    reference.backward()
    assert torch.allclose(f1.grad, -f2.grad)
