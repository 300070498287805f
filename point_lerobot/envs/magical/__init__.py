"""MAGICAL-style MatchRegion tasks on pymunk 7 (ids `gym_magical/MR-T1-v0` ... `MR-T3D-v0`)."""

from point_lerobot.envs.magical.env import MatchRegionEnv
from point_lerobot.envs.magical.tasks import TASKS, register_tasks

register_tasks()

__all__ = ["MatchRegionEnv", "TASKS"]
