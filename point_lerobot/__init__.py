"""POINT-LeRobot: worlds, datasets and tools for spatial generalisation in visual imitation learning.

Importing the package registers the gym ids (`gym_magical/MR-T1-v0`, ...).
"""

from point_lerobot import envs  # noqa: F401
