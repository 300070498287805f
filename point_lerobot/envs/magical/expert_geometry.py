"""Plane geometry for the scripted MatchRegion expert: headings, a detour planner, grasp poses and goal slots.

Kept apart from the state machine in `expert.py` so each part reads alone; nothing here touches pymunk.
"""

import math

import numpy as np

from point_lerobot.envs.magical.physics import (
    ARENA_HALF,
    FINGER_OPEN,
    FINGER_PIVOT,
    ROBOT_FOOTPRINT,
    ROBOT_RADIUS,
    finger_parts,
)

Point = np.ndarray
Circle = tuple[float, float, float]
"""An obstacle for the planner: x, y and the radius the robot's centre must keep away from."""
Rect = tuple[float, float, float, float]

ROBOT_LIMIT = ARENA_HALF - ROBOT_RADIUS - 0.02
"""How far from the arena's centre (per axis) the robot's centre can go without touching a wall."""
HOLD = 0.32
"""Distance from the robot's centre to a grasped block's centre (measured: 0.30-0.34 for every shape)."""
PRE_GRASP, MIN_PRE_GRASP = 0.5, HOLD + 0.06
TURN_LIMIT = ARENA_HALF - ROBOT_FOOTPRINT + 0.1
"""Where (per axis) a pre-grasp pose may lie: the robot turns there, and its open fingers may brush a
wall a little (a stricter limit, ARENA_HALF - ROBOT_FOOTPRINT, measured worse: too few poses fit)."""
SLOT_MARGIN = 0.13
"""Depth inside the goal a delivered block is left at; a star needs 0.08 for all its tips to count."""
SLOT_SPACING = 0.3
"""Slots keep delivered blocks this far apart, so carrying one in does not knock another out."""
SLOT_GRID = 7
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


def _blocking(start: Point, end: Point, obstacles: list[Circle]) -> list[int]:
    """Indices of the obstacles the straight leg passes through, nearest first. One that holds the end is
    ignored (the robot is meant to go there), and so is one that holds the start if the leg leads away."""
    hits = []
    for i, (x, y, r) in enumerate(obstacles):
        c = np.array([x, y])
        if np.linalg.norm(end - c) < r:
            continue
        if np.linalg.norm(start - c) < r and float((end - start) @ (c - start)) <= 0:
            continue
        if segment_distance(start, end, c) < r:
            hits.append((float(np.linalg.norm(start - c)), i))
    return [i for _, i in sorted(hits)]


def next_waypoint(
    start: Point, end: Point, obstacles: list[Circle], keep: tuple[int, float] | None = None
) -> tuple[Point, tuple[int, float] | None]:
    """Where to steer now: the end if the leg is clear, else a point beside the first obstacle in the way.

    Re-run every frame, this walks around obstacles like a tangent bug, which is enough for four blocks.
    Returns the detour taken (obstacle index, side); passing it back as `keep` holds the robot to that
    side, so it does not dither between the two.
    """
    hits = _blocking(start, end, obstacles)
    if not hits:
        return end, None
    i = hits[0]
    x, y, r = obstacles[i]
    c = np.array([x, y])
    d = end - start
    n = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-9)
    options = []
    for side in (1.0, -1.0):
        w = c + side * n * (r + DETOUR_PAD)
        cost = float(np.linalg.norm(w - start) + np.linalg.norm(end - w))
        cost += 1.0 * len(_blocking(start, w, obstacles))
        if not inside_arena(w):
            cost += 5.0
        if keep == (i, side):
            cost -= 0.5
        options.append((cost, side, np.clip(w, -ROBOT_LIMIT, ROBOT_LIMIT)))
    cost, side, w = min(options, key=lambda o: o[0])
    return w, (i, side)


def fingers_clear_walls(centre: Point, heading: float, margin: float = 0.01) -> bool:
    f = forward(heading)
    right = np.array([f[1], -f[0]])
    points = centre + OPEN_FINGERS[:, :1] * right + OPEN_FINGERS[:, 1:] * f
    return bool(np.all(np.abs(points) <= ARENA_HALF - margin))


def pre_grasp_distance(block: Point, heading: float) -> float:
    """Distance of the pre-grasp pose from the block, shortened where a wall is behind it."""
    f = forward(heading)
    for dist in np.linspace(PRE_GRASP, MIN_PRE_GRASP, 6):
        if inside_arena(block - f * dist, TURN_LIMIT):
            return float(dist)
    return MIN_PRE_GRASP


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


def choose_slot(goal: Rect, block: Point, others: list[Point]) -> Point:
    """The spot of the goal nearest the block that is at least SLOT_SPACING from every block at or in the
    goal, so the robot barely enters the goal and never drives over delivered blocks."""
    occupied = [o for o in others if depth_in_rect(o, goal) > -0.1]
    best, best_cost = None, math.inf
    for s in slot_candidates(inset(goal, SLOT_MARGIN), SLOT_GRID):
        gap = min((float(np.linalg.norm(s - o)) for o in occupied), default=math.inf)
        cost = float(np.linalg.norm(s - block)) + (10.0 - gap if gap < SLOT_SPACING else 0.0)
        if cost < best_cost:
            best, best_cost = s, cost
    return best
