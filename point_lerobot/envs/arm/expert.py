"""A scripted PickPlace expert that reads the true state, to generate demos and bound what BC can reach:
travel high, stand over the cube within half a step, descend, close until held, lift, travel over the
area's centre, lower the cube near the table and open; a slipped grasp is let go and tried again."""

from point_lerobot.envs.arm.physics import (
    CLOSE,
    CUBE_SIDE,
    DISTRACTOR_HEIGHT,
    GRASP_Z,
    MOVE_STEP,
    OPEN,
    OPEN_MAX,
    X_MINUS,
    X_PLUS,
    Y_MINUS,
    Y_PLUS,
    Z_MINUS,
    Z_PLUS,
)

TRAVEL_Z = DISTRACTOR_HEIGHT[1] + 0.04
"""Fingertips this high clear every distractor, and a held cube (hanging below them by at most GRASP_Z)."""
CARRY_Z = TRAVEL_Z + GRASP_Z
PLACE_Z = CUBE_SIDE / 2
"""A held cube is let go once its bottom is this close to the table."""
ALIGN = MOVE_STEP / 2


class PickPlaceExpert:
    """Solves PickPlace from `env.unwrapped.world` and `env.unwrapped.layout`; deterministic per layout."""

    def __init__(self, env):
        self.env = env

    def reset(self) -> None:
        """Nothing to forget: the expert decides from the current state alone."""

    def act(self) -> int:
        world = self.env.unwrapped.world
        area = self.env.unwrapped.layout.area
        g, cube = world.gripper, world.cube
        cx, cy = cube.body.position
        if g.held is None:
            if cube.state != "table":
                return OPEN  # a released cube still falling: wait with the fingers open
            over = abs(cx - g.x) <= ALIGN and abs(cy - g.y) <= ALIGN
            if not over:
                if g.z < TRAVEL_Z:
                    return Z_PLUS
                if g.opening < OPEN_MAX:
                    return OPEN
                return self._towards(g, cx, cy)
            if g.opening < OPEN_MAX and g.z > GRASP_Z:
                return OPEN
            if g.z > GRASP_Z:
                return Z_MINUS
            if g.opening <= CUBE_SIDE:  # closed on the cube without holding it: let go and start again
                return OPEN if g.opening < OPEN_MAX else Z_PLUS
            return CLOSE
        tx, ty = (area[0] + area[2]) / 2, (area[1] + area[3]) / 2
        over = abs(tx - g.x) <= ALIGN and abs(ty - g.y) <= ALIGN
        if not over:
            return Z_PLUS if g.z < CARRY_Z else self._towards(g, tx, ty)
        return Z_MINUS if g.held.z > PLACE_Z else OPEN

    @staticmethod
    def _towards(g, x: float, y: float) -> int:
        """One step along the axis with the larger error."""
        dx, dy = x - g.x, y - g.y
        if abs(dx) >= abs(dy):
            return X_PLUS if dx > 0 else X_MINUS
        return Y_PLUS if dy > 0 else Y_MINUS
