"""Pre- and post-processors of the `point_bc` policy, as LeRobot's own policies build them: rename, batch,
device, normalize (images and action ids pass unchanged) in; unnormalize and back to the CPU out."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_point_bc import PointBCConfig


def make_point_bc_pre_post_processors(
    config: PointBCConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Build the (preprocessor, postprocessor) pair for `config` with the dataset's statistics."""
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
