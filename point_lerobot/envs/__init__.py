"""Simulated worlds; importing this registers their gym ids."""

from point_lerobot.envs import magical  # noqa: F401
