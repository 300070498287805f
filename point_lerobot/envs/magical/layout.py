"""Random MatchRegion layouts by rejection sampling, as MAGICAL's `pm_randomise_all_poses` does.

A `Layout` is the complete initial state of an episode, so an episode can be replayed or constructed
(``env.reset(options={"layout": layout})``).
"""

import math
from dataclasses import dataclass

import numpy as np

from point_lerobot.envs.magical.geom import SHAPES, bounding_radius, rect_distance
from point_lerobot.envs.magical.physics import ROBOT_FOOTPRINT
from point_lerobot.envs.magical.style import COLOURS

GOAL_COLOUR = "green"
DISTRACTOR_COLOURS = tuple(c for c in COLOURS if c != GOAL_COLOUR)
GOAL_SIDE_RANGE = (0.5, 0.8)
CLEARANCE = 0.03
"""Extra gap between entities at reset, so no contact is active in the first frame."""
TRIES_PER_ENTITY, MAX_RESTARTS = 200, 1000


@dataclass(frozen=True)
class BlockSpec:
    shape: str
    colour: str
    x: float
    y: float
    angle: float


@dataclass(frozen=True)
class Layout:
    goal: tuple[float, float, float, float]
    """Goal rectangle (x0, y0, x1, y1), axis-aligned."""
    robot: tuple[float, float, float]
    """Robot x, y and heading (radians; 0 faces +y)."""
    blocks: tuple[BlockSpec, ...]
    goal_colour: str = GOAL_COLOUR

    @property
    def target_ids(self) -> list[int]:
        return [i for i, b in enumerate(self.blocks) if b.colour == self.goal_colour]


def _place(rng: np.random.Generator, radius: float, goal, placed: list) -> tuple[float, float] | None:
    lim = 1.0 - radius
    for _ in range(TRIES_PER_ENTITY):
        x, y = rng.uniform(-lim, lim, size=2)
        if rect_distance(x, y, goal) <= radius + CLEARANCE:
            continue
        if all(math.hypot(x - px, y - py) > radius + pr + CLEARANCE for px, py, pr in placed):
            placed.append((x, y, radius))
            return float(x), float(y)
    return None


def sample_layout(rng: np.random.Generator, n_targets: int, n_distractors: int) -> Layout:
    """Goal first, then the robot, then the blocks, each clear of the walls and of all placed before;
    a layout with no room left for the next entity is drawn again from the goal."""
    for _ in range(MAX_RESTARTS):
        layout = _try_layout(rng, n_targets, n_distractors)
        if layout is not None:
            return layout
    raise RuntimeError(f"no room for {n_targets + n_distractors} blocks after {MAX_RESTARTS} layouts")


def _try_layout(rng: np.random.Generator, n_targets: int, n_distractors: int) -> Layout | None:
    w, h = rng.uniform(*GOAL_SIDE_RANGE, size=2)
    gx = rng.uniform(-1 + w / 2, 1 - w / 2)
    gy = rng.uniform(-1 + h / 2, 1 - h / 2)
    goal = (float(gx - w / 2), float(gy - h / 2), float(gx + w / 2), float(gy + h / 2))
    placed: list[tuple[float, float, float]] = []
    robot_xy = _place(rng, ROBOT_FOOTPRINT, goal, placed)
    if robot_xy is None:
        return None
    robot = (*robot_xy, float(rng.uniform(-math.pi, math.pi)))
    colours = [GOAL_COLOUR] * n_targets + [
        DISTRACTOR_COLOURS[i] for i in rng.integers(len(DISTRACTOR_COLOURS), size=n_distractors)
    ]
    blocks = []
    for colour in colours:
        shape = SHAPES[int(rng.integers(len(SHAPES)))]
        xy = _place(rng, bounding_radius(shape), goal, placed)
        if xy is None:
            return None
        blocks.append(BlockSpec(shape, colour, *xy, float(rng.uniform(-math.pi, math.pi))))
    return Layout(goal=goal, robot=robot, blocks=tuple(blocks))
