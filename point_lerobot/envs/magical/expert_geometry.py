"""Plane geometry for the scripted MatchRegion expert: headings, a detour planner, grasp poses and goal slots.

Kept apart from the state machine in `expert.py` so each part reads alone; nothing here touches pymunk.
"""

import math

import numpy as np

from point_lerobot.envs.magical.physics import (
    ARENA_HALF,
    FINGER_OPEN,
    FINGER_PIVOT,
    ROBOT_RADIUS,
    finger_parts,
)

Point = np.ndarray
Circle = tuple[float, float, float]
"""An obstacle for the planner: x, y and the radius the robot's centre must keep away from."""
Rect = tuple[float, float, float, float]

ROBOT_LIMIT = ARENA_HALF - ROBOT_RADIUS - 0.02
"""How far from the arena's centre (per axis) the robot's centre can go without touching a wall."""
DETOUR_PAD = 0.06
"""Extra clearance a detour waypoint keeps beyond an obstacle's radius, so the next leg clears it too."""


def _open_finger_points() -> np.ndarray:
    """Outer corners of both open fingers in the robot frame: what hits a wall first during a grasp."""
    points = []
    for side in (-1, 1):
        pivot = np.array([side * FINGER_PIVOT[0], FINGER_PIVOT[1]])
        angle = -side * FINGER_OPEN
        c, s = math.cos(angle), math.sin(angle)
        for part in finger_parts(side):
            points.extend(pivot + part @ np.array([[c, s], [-s, c]]))
    return np.array(points)


OPEN_FINGERS = _open_finger_points()


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def forward(heading: float) -> Point:
    """Heading 0 faces +y, so forward is (-sin, cos)."""
    return np.array([-math.sin(heading), math.cos(heading)])


def heading_to(src: Point, dst: Point) -> float:
    dx, dy = dst - src
    return math.atan2(-dx, dy)


def to_local(point: Point, origin: Point, heading: float) -> Point:
    """A world point in the robot frame: x to the robot's right, y ahead."""
    d = point - origin
    f = forward(heading)
    return np.array([d[0] * f[1] - d[1] * f[0], d @ f])


def segment_distance(a: Point, b: Point, c: Point) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom < 1e-12 else min(max(float((c - a) @ ab) / denom, 0.0), 1.0)
    return float(np.linalg.norm(a + t * ab - c))


def inside_arena(point: Point, limit: float = ROBOT_LIMIT) -> bool:
    return bool(np.all(np.abs(point) <= limit))


def _blocking(start: Point, end: Point, obstacles: list[Circle]) -> list[Circle]:
    """Obstacles the straight leg passes through, nearest first; one that holds start or end is ignored,
    since the robot is already touching it or is meant to."""
    hits = []
    for x, y, r in obstacles:
        c = np.array([x, y])
        if np.linalg.norm(start - c) < r or np.linalg.norm(end - c) < r:
            continue
        if segment_distance(start, end, c) < r:
            hits.append((float(np.linalg.norm(start - c)), (x, y, r)))
    return [h for _, h in sorted(hits)]


def next_waypoint(start: Point, end: Point, obstacles: list[Circle]) -> Point:
    """Where to steer now: the end if the leg is clear, else a point beside the first obstacle in the way.

    Re-run every frame, this walks around obstacles like a tangent bug, which is enough for four blocks.
    """
    hits = _blocking(start, end, obstacles)
    if not hits:
        return end
    x, y, r = hits[0]
    c = np.array([x, y])
    d = end - start
    n = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-9)
    best, best_cost = end, math.inf
    for side in (1.0, -1.0):
        w = np.clip(c + side * n * (r + DETOUR_PAD), -ROBOT_LIMIT, ROBOT_LIMIT)
        cost = float(np.linalg.norm(w - start) + np.linalg.norm(end - w))
        cost += 1.0 * len(_blocking(start, w, obstacles))
        if np.linalg.norm(w - c) < r:
            cost += 2.0
        if cost < best_cost:
            best, best_cost = w, cost
    return best


def fingers_clear_walls(centre: Point, heading: float, margin: float = 0.01) -> bool:
    f = forward(heading)
    right = np.array([f[1], -f[0]])
    points = centre + OPEN_FINGERS[:, :1] * right + OPEN_FINGERS[:, 1:] * f
    return bool(np.all(np.abs(points) <= ARENA_HALF - margin))


def inset(rect: Rect, margin: float) -> Rect:
    """The rectangle shrunk by margin on every side (collapsed to its centre line where it is too small)."""
    x0, y0, x1, y1 = rect
    mx, my = min(margin, (x1 - x0) / 2), min(margin, (y1 - y0) / 2)
    return (x0 + mx, y0 + my, x1 - mx, y1 - my)


def slot_candidates(rect: Rect, n: int) -> list[Point]:
    x0, y0, x1, y1 = rect
    return [np.array([x, y]) for x in np.linspace(x0, x1, n) for y in np.linspace(y0, y1, n)]


def depth_in_rect(point: Point, rect: Rect) -> float:
    """How far inside the rectangle a point is (negative outside)."""
    x0, y0, x1, y1 = rect
    return float(min(point[0] - x0, x1 - point[0], point[1] - y0, y1 - point[1]))
