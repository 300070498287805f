"""Simulated worlds; importing this registers their gym ids."""

from point_lerobot.envs import arm, magical  # noqa: F401
