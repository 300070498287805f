"""PickPlace's score and `progress`, in one place: the cube must rest released inside the green area."""

from point_lerobot.envs.arm.layout import Rect, point_in_rect, rect_distance
from point_lerobot.envs.arm.physics import World


def cube_placed(world: World, area: Rect) -> bool:
    """The cube's centre is inside the area and it rests on the table, released (not held, not falling)."""
    cube = world.cube
    return cube.state == "table" and point_in_rect(*cube.body.position, area)


class Scorer:
    """Scores one episode; remembers the cube's initial distance to the area for `progress`."""

    def __init__(self, world: World, area: Rect, n_distractors: int):
        self.world, self.area, self.n_distractors = world, area, n_distractors
        self.initial = max(rect_distance(*world.cube.body.position, area), 1e-9)

    def info(self) -> dict[str, float | int | bool]:
        placed = cube_placed(self.world, self.area)
        distance = rect_distance(*self.world.cube.body.position, self.area)
        progress = 1.0 if placed else min(max(1.0 - distance / self.initial, 0.0), 1.0)
        return {
            "score": float(placed),
            "is_success": placed,
            "progress": progress,
            "cube_held": self.world.gripper.held is not None,
            "n_distractors": self.n_distractors,
        }
