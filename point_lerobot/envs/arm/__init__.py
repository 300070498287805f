"""The simulated tabletop arm of the POINT paper's real-robot test (id `gym_point_arm/PickPlace-v0`)."""

from point_lerobot.envs.arm.env import PickPlaceEnv
from point_lerobot.envs.arm.tasks import TASKS, register_tasks

register_tasks()

__all__ = ["PickPlaceEnv", "TASKS"]
