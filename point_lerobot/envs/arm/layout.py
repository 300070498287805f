"""Random tabletop layouts by rejection sampling: the green area, the red cube, round distractors and the
gripper's start. A `Layout` is the whole initial state, so an episode can be replayed or constructed
(``env.reset(options={"layout": layout})``)."""

import math
from dataclasses import dataclass

import numpy as np

from point_lerobot.envs.arm.physics import (
    CUBE_SIDE,
    DISTRACTOR_HEIGHT,
    DISTRACTOR_RADIUS,
    OPEN_MAX,
    REACH,
)

AREA_SIDE_RANGE = (0.08, 0.12)
"""Side of the square green area; its centre is within the gripper's reach."""
DISTRACTOR_COLOURS = ("blue", "yellow", "purple")
PLACE_HALF = REACH - 0.01
"""Objects start this close to the centre, so the gripper can stand over each of them."""
CLEARANCE = 0.04
"""Gap between objects (and from the area) at reset: room for a finger beside each."""
START_Z_RANGE = (0.10, 0.20)
START_OPENING_RANGE = (CUBE_SIDE, OPEN_MAX)
TRIES_PER_OBJECT, MAX_RESTARTS = 200, 1000

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class ItemSpec:
    kind: str
    """"cube" or "cylinder"."""
    colour: str
    x: float
    y: float
    angle: float
    size: float
    """Half the cube's side, or the cylinder's radius."""
    height: float


@dataclass(frozen=True)
class Layout:
    area: Rect
    """The green area (x0, y0, x1, y1), axis-aligned."""
    gripper: tuple[float, float, float, float]
    """The gripper's start: x, y, fingertip height z and finger opening."""
    items: tuple[ItemSpec, ...]
    """The cube first, then the distractors."""


def rect_distance(x: float, y: float, rect: Rect) -> float:
    """Distance from a point to an axis-aligned rectangle; 0 inside."""
    x0, y0, x1, y1 = rect
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def point_in_rect(x: float, y: float, rect: Rect) -> bool:
    x0, y0, x1, y1 = rect
    return x0 <= x <= x1 and y0 <= y <= y1


def _place(rng: np.random.Generator, radius: float, area: Rect, placed: list) -> tuple[float, float] | None:
    for _ in range(TRIES_PER_OBJECT):
        x, y = rng.uniform(-PLACE_HALF, PLACE_HALF, size=2)
        if rect_distance(x, y, area) <= radius + CLEARANCE:
            continue
        if all(math.hypot(x - px, y - py) > radius + pr + CLEARANCE for px, py, pr in placed):
            placed.append((x, y, radius))
            return float(x), float(y)
    return None


def sample_layout(rng: np.random.Generator, n_distractors: int) -> Layout:
    """The area first, then the cube, then the distractors, each clear of all placed before; a layout with
    no room for the next object is drawn again from the area."""
    for _ in range(MAX_RESTARTS):
        layout = _try_layout(rng, n_distractors)
        if layout is not None:
            return layout
    raise RuntimeError(f"no room for {n_distractors} distractors after {MAX_RESTARTS} layouts")


def _try_layout(rng: np.random.Generator, n_distractors: int) -> Layout | None:
    side = rng.uniform(*AREA_SIDE_RANGE)
    cx, cy = rng.uniform(-REACH + side / 2, REACH - side / 2, size=2)
    area = (float(cx - side / 2), float(cy - side / 2), float(cx + side / 2), float(cy + side / 2))
    placed: list[tuple[float, float, float]] = []
    half = CUBE_SIDE / 2
    xy = _place(rng, half * math.sqrt(2), area, placed)
    if xy is None:
        return None
    items = [ItemSpec("cube", "red", *xy, float(rng.uniform(-math.pi / 4, math.pi / 4)), half, CUBE_SIDE)]
    for _ in range(n_distractors):
        radius = float(rng.uniform(*DISTRACTOR_RADIUS))
        xy = _place(rng, radius, area, placed)
        if xy is None:
            return None
        colour = DISTRACTOR_COLOURS[int(rng.integers(len(DISTRACTOR_COLOURS)))]
        items.append(ItemSpec("cylinder", colour, *xy, 0.0, radius, float(rng.uniform(*DISTRACTOR_HEIGHT))))
    gx, gy = rng.uniform(-REACH, REACH, size=2)
    gripper = (
        float(gx),
        float(gy),
        float(rng.uniform(*START_Z_RANGE)),
        float(rng.uniform(*START_OPENING_RANGE)),
    )
    return Layout(area=area, gripper=gripper, items=tuple(items))
