"""The `point_bc` LeRobot policy plugin: importing it registers the policy type and the env types.

LeRobot imports this package by its distribution name (`lerobot_policy_point_bc`), so one installed
distribution brings `--policy.type=point_bc` and `--env.type=magical`.
"""

import point_lerobot.envs.lerobot  # noqa: F401  (registers --env.type=magical)
from point_lerobot.quiet_video import quiet_torchcodec

from .configuration_point_bc import PointBCConfig
from .modeling_point_bc import PointBCPolicy
from .processor_point_bc import make_point_bc_pre_post_processors

# LeRobot imports this plugin before it parses the command line, where it first picks a video decoder.
quiet_torchcodec()

__all__ = ["PointBCConfig", "PointBCPolicy", "make_point_bc_pre_post_processors"]
