"""The regularizer registry: a regularizer is one small module with a `Regularizer` subclass plus one line
in `REGULARIZERS`, and the policy calls its hooks at fixed points of the training step."""

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig
    from .modeling_point_bc import PointBCModel

# name -> "module:Class" inside this package, imported on first use (so the config can validate names
# without importing every regularizer).
REGULARIZERS: dict[str, str] = {
    "none": "regularizers:Regularizer",
    "point": "point:PointRegularizer",
    "dropout": "dropout:DropoutRegularizer",
    "crop": "crop:CropRegularizer",
    "cutout": "cutout:CutoutRegularizer",
    "mixreg": "mixreg:MixRegRegularizer",
    "oreo": "oreo:OreoRegularizer",
    "clop": "clop:ClopRegularizer",
}


@dataclass
class StepContext:
    """What the policy knows at the regularizer's `loss` hook (tensors of the live model)."""

    images: dict[str, Tensor]  # image key -> (B, C, H, W), after `augment`
    state: Tensor | None  # (B, S)
    actions: Tensor  # (B,) long
    logits: Tensor  # (V * B, n_actions): V views when `feature_map` stacks them (OREO's masks), else V = 1
    features: dict[str, Tensor]  # image key -> (V * B, 256)
    index: Tensor | None  # (B,) dataset frame index when the batch carries it
    step: int  # optimizer steps done so far


class Regularizer(nn.Module):
    """No regularization ("none"), and the hooks every regularizer may override.

    Hooks run only while the policy is training, in this order: `augment` on the images and their
    dataset `index` (None when the batch has none) before the encoders (it may remember what later hooks
    of the same step need: mixreg's partners, OREO's codes),
    `feature_map` on every camera's last-stage map (B, 32, h, w) before its ReLU (it may return V views
    stacked as (V * B, ...), the same V for every camera: the state and the actions are repeated to
    match, so the BC loss averages over the views), `bc_loss` on the logits and expert actions, `loss`
    after the BC forward (returns the term added to the BC loss and python floats to log), `on_step`
    after each optimizer step. Per-camera regularizers act on `config.point_image_keys`.
    """

    def __init__(self, config: "PointBCConfig", model: "PointBCModel"):
        super().__init__()

    def augment(self, images: dict[str, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        return images

    def feature_map(self, key: str, fmap: Tensor) -> Tensor:
        return fmap

    def bc_loss(self, logits: Tensor, actions: Tensor) -> Tensor:
        return F.cross_entropy(logits, actions)

    def loss(self, model: "PointBCModel", ctx: StepContext) -> tuple[Tensor, dict[str, float]]:
        return torch.zeros((), device=ctx.logits.device), {}

    def on_step(self, model: "PointBCModel", step: int) -> None:
        return None


def make_regularizer(config: "PointBCConfig", model: "PointBCModel") -> Regularizer:
    """Instantiate the regularizer that `config.regularizer` names."""
    if config.regularizer not in REGULARIZERS:
        raise ValueError(f"`regularizer` must be one of {sorted(REGULARIZERS)}. Got '{config.regularizer}'.")
    module_name, class_name = REGULARIZERS[config.regularizer].split(":")
    module = importlib.import_module(f"{__package__}.{module_name}")
    return getattr(module, class_name)(config, model)
