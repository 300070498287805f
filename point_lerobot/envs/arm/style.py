"""The arm scene's palette (RGB) and light, named once so both cameras and the tests agree."""

import numpy as np

COLOURS = {
    "red": (220, 55, 55),
    "blue": (70, 115, 220),
    "yellow": (235, 200, 60),
    "purple": (150, 85, 200),
}
AREA = (110, 200, 110)
TABLE, BACKGROUND = (228, 226, 220), (120, 118, 125)
SHADOW = (190, 188, 182)
GRIPPER, ARM = (105, 107, 118), (150, 152, 162)
LIGHT = np.array([0.35, -0.6, 0.0]) / np.linalg.norm([0.35, -0.6, 0.0])
"""Horizontal direction the light comes from; side faces turned toward it are brighter."""
SIDE_AMBIENT, SIDE_DIFFUSE = 0.55, 0.35
