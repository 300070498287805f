"""Dropout baseline (Srivastava et al. 2014, https://jmlr.org/papers/v15/srivastava14a.html): zero the
flattened 32x8x8 encoder features with probability p and scale the rest by 1 / (1 - p), as the
dropout baselines of OREO and CLOP do."""

from typing import TYPE_CHECKING

from torch import Tensor, nn

from .regularizers import Regularizer

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig


class DropoutRegularizer(Regularizer):
    """Element-wise dropout on each regularised camera's last-stage map.

    The hook sees the map before its ReLU; a 0/1 mask and a positive scale commute with the ReLU, so this
    is dropout on the flattened features the encoder's linear layer reads.
    """

    def __init__(self, config: "PointBCConfig", model: nn.Module):
        super().__init__(config, model)
        self.keys = set(config.point_image_keys)
        self.dropout = nn.Dropout(config.dropout_p)

    def feature_map(self, key: str, fmap: Tensor) -> Tensor:
        return self.dropout(fmap) if key in self.keys else fmap
