"""Pinhole cameras for the arm's 3D scene: world points (x, y, z up) to sub-pixel image coordinates, so
the OpenCV rasteriser can draw a projected scene without OpenGL."""

import math

import numpy as np

SHIFT = 4
"""Fractional bits of the coordinates handed to OpenCV (1/16 px)."""
SCALE = 1 << SHIFT
NEAR = 1e-3


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """World -> camera rotation (rows: image right, image down, forward)."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, up)
    right = right / np.linalg.norm(right)
    return np.stack([right, np.cross(forward, right), forward])


LOOK_DOWN = look_at(np.zeros(3), np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]))
"""Straight down with +y at the top of the image (the gripper camera)."""


class Camera:
    """A square pinhole camera of `fov_deg` horizontal field of view; `eye` may move every frame."""

    def __init__(self, size: int, fov_deg: float, rotation: np.ndarray, eye: np.ndarray | None = None):
        self.size = size
        self.focal = (size / 2) / math.tan(math.radians(fov_deg) / 2)
        self.centre = size / 2
        self.rotation = rotation
        self.eye = np.zeros(3) if eye is None else np.asarray(eye, dtype=np.float64)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) int32 image points in 1/SCALE pixels (x right, y down)."""
        cam = (points - self.eye) @ self.rotation.T
        depth = np.maximum(cam[:, 2], NEAR)
        uv = cam[:, :2] * (self.focal / depth)[:, None] + self.centre
        return np.rint(uv * SCALE).astype(np.int32)

    def distance(self, point: np.ndarray) -> float:
        return float(np.linalg.norm(point - self.eye))
