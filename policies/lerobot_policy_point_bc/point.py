"""POINT (Algorithm 1 of "Spatial Generalization of Visual Imitation Learning with Position-Invariant
Regularization"): penalise features from which a discriminator can tell where the target model looked."""

import copy
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from .discriminator import (
    PointDiscriminator,
    confusion_penalty,
    discriminator_loss,
    minimax_penalty,
    position_penalty,
    random_partners,
)
from .index_cache import IndexCache
from .regularizers import Regularizer, StepContext

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig


def sample_points(maps: Tensor, n: int, temperature: float = 1.0) -> Tensor:
    """Draw n points per map (B, h, w) -> (B, n, 2) as (x, y) in [-1, 1], uniformly jittered in the cell.

    A cell is chosen with probability proportional to map ** (1 / temperature); a map with no mass
    (all zero) is sampled uniformly.
    """
    batch, height, width = maps.shape
    weights = maps.clamp_min(0).flatten(1)  # (B, h * w)
    if temperature != 1.0:
        weights = weights.pow(1.0 / temperature)
    empty = weights.sum(dim=1, keepdim=True) <= 0
    weights = torch.where(empty, torch.ones_like(weights), weights)
    cells = torch.multinomial(weights, n, replacement=True)  # (B, n)
    jitter = torch.rand(batch, n, 2, device=maps.device)
    x = (cells % width + jitter[..., 0]) * (2.0 / width) - 1.0
    y = (cells // width + jitter[..., 1]) * (2.0 / height) - 1.0
    return torch.stack([x, y], dim=-1)


class PointRegularizer(Regularizer):
    """L_BC + lambda * mean(log D(p_i, f_i)), with p_i drawn from a frozen target copy's GradCAM++ maps.

    One discriminator per regularised camera, trained `point_disc_repeat` times per batch on detached
    features with its own Adam (not in the checkpoint's optimizer state; rebuilt on load).
    """

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.config = config
        self.keys = config.point_image_keys
        self.target = copy.deepcopy(model).requires_grad_(False)
        self.discs = nn.ModuleDict(
            {
                key.replace(".", "_"): PointDiscriminator(config.feature_dim, config.point_embed_dim)
                for key in self.keys
            }
        )
        self._disc_optimizer: torch.optim.Optimizer | None = None
        self._caches = {key: IndexCache() for key in self.keys}

    def disc(self, key: str) -> PointDiscriminator:
        return self.discs[key.replace(".", "_")]

    def disc_optimizer(self) -> torch.optim.Optimizer:
        if self._disc_optimizer is None:
            self._disc_optimizer = torch.optim.Adam(self.discs.parameters(), lr=self.config.point_disc_lr)
        return self._disc_optimizer

    def target_maps(self, ctx: StepContext) -> dict[str, Tensor]:
        """(B, h, w) target GradCAM++ map per regularised camera, from the cache where it can."""
        classes = ctx.actions if self.config.gradcam_class == "expert" else None
        images, state = ctx.images, ctx.state
        if not self.config.point_cache_maps or ctx.index is None:
            return self.target.gradcam_maps(images, state, self.keys, classes, self.config.point_gradcam_relu)
        index = ctx.index.reshape(-1).long().to(ctx.logits.device)  # LeRobot may leave `index` on the CPU
        cached = {key: self._caches[key].lookup(index, self.target.encoder(key).map_hw) for key in self.keys}
        miss = ~cached[self.keys[0]][1]
        maps = {key: cached[key][0] for key in self.keys}
        if miss.any():
            sub = {key: x[miss] for key, x in images.items()}
            fresh = self.target.gradcam_maps(
                sub,
                None if state is None else state[miss],
                self.keys,
                None if classes is None else classes[miss],
                self.config.point_gradcam_relu,
            )
            for key in self.keys:
                self._caches[key].store(index[miss], fresh[key])
                maps[key][miss] = fresh[key]
        return maps

    def train_disc(self, disc: PointDiscriminator, points: Tensor, features: Tensor) -> tuple[float, float]:
        """`point_disc_repeat` Adam steps of Eqn. 3 on detached features; -> (loss, accuracy) of the last."""
        features = features.detach()
        if self.config.point_disc_repeat == 0:
            with torch.no_grad():
                loss, acc = discriminator_loss(
                    disc, points, features, random_partners(len(points), points.device)
                )
            return loss.item(), acc.item()
        optimizer = self.disc_optimizer()
        with torch.enable_grad():
            for _ in range(self.config.point_disc_repeat):
                loss, acc = discriminator_loss(
                    disc, points, features, random_partners(len(points), points.device)
                )
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
        optimizer.zero_grad(set_to_none=True)  # leave nothing for LeRobot's gradient clipping to see
        return loss.item(), acc.item()

    def loss(self, model: nn.Module, ctx: StepContext) -> tuple[Tensor, dict[str, float]]:
        zero = torch.zeros((), device=ctx.logits.device)
        if ctx.step < self.config.point_warmup_steps or ctx.logits.shape[0] < 2:
            return zero, {}
        maps = self.target_maps(ctx)
        penalty, disc_loss, disc_acc = zero, 0.0, 0.0
        # D, its loss and the penalty run in fp32 under autocast too: D is tiny, and its logits feed
        # log-sigmoids and BCE, where bf16's rounding would show in the penalty's gradient.
        with torch.autocast(ctx.logits.device.type, enabled=False):
            for key in self.keys:
                points = sample_points(maps[key], self.config.point_sample_n, self.config.point_temperature)
                features = ctx.features[key].float()
                disc = self.disc(key)
                d_loss, acc = self.train_disc(disc, points, features)
                disc_loss += d_loss / len(self.keys)
                disc_acc += acc / len(self.keys)
                # D is frozen here: the penalty's gradient reaches the encoder only, never D's weights.
                disc.requires_grad_(False)
                penalty = penalty + self.penalty(disc, points, features) / len(self.keys)
                disc.requires_grad_(True)
        logs = {"reg_loss": penalty.item(), "disc_loss": disc_loss, "disc_acc": disc_acc}
        return self.config.point_lambda * penalty, logs

    def penalty(self, disc: PointDiscriminator, points: Tensor, features: Tensor) -> Tensor:
        """The encoder's loss against a frozen D (`point_loss`)."""
        if self.config.point_loss == "positive":
            return position_penalty(disc, points, features)
        partners = random_partners(len(points), points.device)
        if self.config.point_loss == "confusion":
            return confusion_penalty(disc, points, features, partners)
        return minimax_penalty(disc, points, features, partners)

    def on_step(self, model: nn.Module, step: int) -> None:
        warmup = self.config.point_warmup_steps
        if step >= warmup and (step - warmup) % self.config.target_update_period == 0:
            self.target.load_state_dict(model.state_dict())
            for cache in self._caches.values():
                cache.clear()
