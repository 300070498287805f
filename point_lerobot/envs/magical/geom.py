"""Pure geometry of MatchRegion: block outlines, convex parts and overlap tests (no pymunk here)."""

import math

import numpy as np

BLOCK_SIZE = 0.12
"""MAGICAL's size parameter: a circle's radius; the other shapes have the same area."""
SHAPES = ("square", "pentagon", "star", "circle")
STAR_OUTER, STAR_INNER = 0.156, 0.078


def _regular_polygon(n: int, radius: float, phase: float = math.pi / 2) -> np.ndarray:
    angles = phase + 2 * math.pi * np.arange(n) / n
    return np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)


def _equal_area_radius(n: int) -> float:
    """Circumradius of a regular n-gon whose area is that of the circle of radius BLOCK_SIZE."""
    return math.sqrt(2 * math.pi * BLOCK_SIZE**2 / (n * math.sin(2 * math.pi / n)))


def outline(shape: str) -> np.ndarray:
    """Outline of a block in its own frame, (N, 2) counter-clockwise; a circle is given as a 32-gon."""
    if shape == "square":
        return _regular_polygon(4, _equal_area_radius(4), phase=math.pi / 4)
    if shape == "pentagon":
        return _regular_polygon(5, _equal_area_radius(5))
    if shape == "star":
        outer = _regular_polygon(5, STAR_OUTER)
        inner = _regular_polygon(5, STAR_INNER, phase=math.pi / 2 + math.pi / 5)
        return np.stack([outer, inner], axis=1).reshape(10, 2)
    if shape == "circle":
        return _regular_polygon(32, BLOCK_SIZE)
    raise ValueError(f"`shape` must be one of {SHAPES}. Got {shape!r}.")


def convex_parts(shape: str) -> list[np.ndarray]:
    """Convex pieces for the physics engine; only the star is concave, it is a pentagon and five tips."""
    if shape != "star":
        return [outline(shape)]
    pts = outline("star")
    inner = pts[1::2]
    tips = [np.stack([inner[i - 1], pts[2 * i], inner[i]]) for i in range(5)]
    return [inner, *tips]


def bounding_radius(shape: str) -> float:
    return BLOCK_SIZE if shape == "circle" else float(np.linalg.norm(outline(shape), axis=1).max())


def polygon_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def rotate(pts: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return pts @ np.array([[c, s], [-s, c]])


def rect_distance(x: float, y: float, rect: tuple[float, float, float, float]) -> float:
    """Distance from a point to an axis-aligned rectangle (x0, y0, x1, y1); 0 inside."""
    x0, y0, x1, y1 = rect
    dx = max(x0 - x, 0.0, x - x1)
    dy = max(y0 - y, 0.0, y - y1)
    return math.hypot(dx, dy)


def point_in_rect(x: float, y: float, rect: tuple[float, float, float, float]) -> bool:
    x0, y0, x1, y1 = rect
    return x0 <= x <= x1 and y0 <= y <= y1


def polygon_overlaps_rect(pts: np.ndarray, rect: tuple[float, float, float, float]) -> bool:
    """Separating-axis test of a convex polygon against an axis-aligned rectangle."""
    x0, y0, x1, y1 = rect
    if pts[:, 0].max() < x0 or pts[:, 0].min() > x1 or pts[:, 1].max() < y0 or pts[:, 1].min() > y1:
        return False
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    edges = np.roll(pts, -1, axis=0) - pts
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    for n in normals:
        p, r = pts @ n, corners @ n
        if p.max() < r.min() or r.max() < p.min():
            return False
    return True
