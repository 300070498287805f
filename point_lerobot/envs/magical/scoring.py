"""MatchRegion's score, MAGICAL's distractor-penalised score and the continuous `progress`, in one place."""

import numpy as np

from point_lerobot.envs.magical.geom import point_in_rect, polygon_overlaps_rect, rect_distance, rotate
from point_lerobot.envs.magical.physics import Block

Rect = tuple[float, float, float, float]


def block_in_goal(block: Block, goal: Rect) -> bool:
    """MAGICAL's rule: the centre of mass is inside and every convex part of the block overlaps the goal."""
    x, y = block.body.position
    if not point_in_rect(x, y, goal):
        return False
    if block.shape == "circle":
        return True
    pos, angle = np.array((x, y)), block.body.angle
    return all(polygon_overlaps_rect(rotate(part, angle) + pos, goal) for part in block.parts)


class Scorer:
    """Scores one episode; remembers each target's initial distance to the goal for `progress`."""

    def __init__(self, blocks: list[Block], goal: Rect, goal_colour: str):
        self.goal = goal
        self.targets = [b for b in blocks if b.colour == goal_colour]
        self.distractors = [b for b in blocks if b.colour != goal_colour]
        self.initial = [max(rect_distance(*b.body.position, goal), 1e-9) for b in self.targets]

    def info(self) -> dict[str, float | int | bool]:
        targets_in = [block_in_goal(b, self.goal) for b in self.targets]
        n_in, n_distractors_in = sum(targets_in), sum(block_in_goal(b, self.goal) for b in self.distractors)
        score = n_in / len(self.targets)
        blocks_in = n_in + n_distractors_in
        closed = [
            1.0 if inside else min(max(1.0 - rect_distance(*b.body.position, self.goal) / d0, 0.0), 1.0)
            for b, d0, inside in zip(self.targets, self.initial, targets_in, strict=True)
        ]
        return {
            "score": score,
            "is_success": n_in == len(self.targets),
            "n_targets_in": n_in,
            "n_distractors_in": n_distractors_in,
            "magical_score": score * (1.0 - n_distractors_in / blocks_in) if blocks_in else 0.0,
            "progress": float(np.mean(closed)),
        }
