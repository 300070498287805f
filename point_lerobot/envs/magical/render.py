"""Anti-aliased OpenCV drawing of a MatchRegion scene in MAGICAL's look: no OpenGL, no display.

Shapes are drawn straight at the output size with sub-pixel coordinates (``shift``), which keeps a
64 px frame sharp and costs a fraction of a millisecond.
"""

import math

import cv2
import numpy as np

from point_lerobot.envs.magical import style
from point_lerobot.envs.magical.geom import BLOCK_SIZE
from point_lerobot.envs.magical.physics import ARENA_HALF, ROBOT_RADIUS, World, finger_parts

VIEW_HALF = 1.02
"""Half-width of the area a camera sees (MAGICAL: the arena plus a margin)."""
EGO_ROBOT_FROM_BOTTOM = 0.15
SHIFT = 4
SCALE = 1 << SHIFT
EYE_OFFSETS = np.array(
    [[-0.4 * ROBOT_RADIUS, 0.45 * ROBOT_RADIUS], [0.4 * ROBOT_RADIUS, 0.45 * ROBOT_RADIUS]]
)
EYE_RADIUS, PUPIL_RADIUS = 0.22 * ROBOT_RADIUS, 0.11 * ROBOT_RADIUS
DASHES = 24
"""Dashes per goal side."""
ARENA_CORNERS = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64) * ARENA_HALF
ORIGIN = np.zeros((1, 2))
FINGER_LOCAL = [np.concatenate([np.array(part) for part in finger_parts(side)]) for side in (-1, 1)]


def _dashes(rect: tuple[float, float, float, float]) -> np.ndarray:
    """Dash segments along the rectangle's border, (N, 2, 2)."""
    x0, y0, x1, y1 = rect
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    segs = []
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        t = np.linspace(0.0, 1.0, 2 * DASHES + 1)
        pts = a + (b - a) * t[:, None]
        segs.append(np.stack([pts[0:-1:2], pts[1::2]], axis=1))
    return np.concatenate(segs)


ROBOT_POINTS = np.concatenate([[[0.0, 0.0]], EYE_OFFSETS, EYE_OFFSETS + [0.0, EYE_RADIUS - PUPIL_RADIUS]])
"""Robot centre, eye centres and pupil centres (looking ahead) in the robot's frame."""


class Renderer:
    """Draws the allocentric or egocentric camera of one `World` at a fixed square size."""

    def __init__(self, size: int):
        self.size = size
        self.scale = size / (2 * VIEW_HALF)
        self.thickness = max(1, round(size / 128))
        self._radius = {
            r: int(round(r * self.scale * SCALE))
            for r in (BLOCK_SIZE, ROBOT_RADIUS, EYE_RADIUS, PUPIL_RADIUS)
        }
        self._static_key: tuple | None = None
        self._static: np.ndarray | None = None

    def _affine(self, world: World, view: str) -> np.ndarray:
        """(2, 3) world -> pixel transform, y pointing down."""
        s = self.scale
        if view == "allo":
            rot, centre = np.eye(2), np.zeros(2)
        else:
            theta = world.robot.body.angle
            c, si = math.cos(theta), math.sin(theta)
            rot = np.array([[c, si], [-si, c]])  # world -> robot frame, heading up
            fwd = np.array([-si, c])
            pos = np.array(world.robot.body.position)
            centre = pos + fwd * (0.5 - EGO_ROBOT_FROM_BOTTOM) * 2 * VIEW_HALF
        m = np.diag([s, -s]) @ rot
        offset = self.size / 2 - 0.5 - m @ centre
        return np.concatenate([m, offset[:, None]], axis=1)

    @staticmethod
    def _px(affine: np.ndarray, pts: np.ndarray) -> np.ndarray:
        return np.rint((pts @ affine[:, :2].T + affine[:, 2]) * SCALE).astype(np.int32)

    @staticmethod
    def _body_px(affine: np.ndarray, local: np.ndarray, body) -> np.ndarray:
        """Pixel coordinates of points given in a body's frame: one composed transform per body."""
        c, s = math.cos(body.angle), math.sin(body.angle)
        m = affine[:, :2] @ np.array([[c, -s], [s, c]])
        t = affine[:, :2] @ np.array(body.position) + affine[:, 2]
        return np.rint((local @ m.T + t) * SCALE).astype(np.int32)

    def _poly(self, img: np.ndarray, pts: np.ndarray, fill, edge) -> None:
        cv2.fillPoly(img, [pts], fill, cv2.LINE_AA, SHIFT)
        cv2.polylines(img, [pts], True, edge, self.thickness, cv2.LINE_AA, SHIFT)

    def _circle(self, img: np.ndarray, centre: np.ndarray, radius: float, fill, edge=None) -> None:
        c, r = (int(centre[0]), int(centre[1])), self._radius[radius]
        cv2.circle(img, c, r, fill, -1, cv2.LINE_AA, SHIFT)
        if edge is not None:
            cv2.circle(img, c, r, edge, self.thickness, cv2.LINE_AA, SHIFT)

    def _floor(
        self, affine: np.ndarray, goal: tuple[float, float, float, float], goal_colour: str
    ) -> np.ndarray:
        """Background, arena and the dashed goal: everything that does not move."""
        img = np.empty((self.size, self.size, 3), dtype=np.uint8)
        img[:] = style.BACKGROUND
        cv2.fillPoly(img, [self._px(affine, ARENA_CORNERS)], style.ARENA, cv2.LINE_AA, SHIFT)
        x0, y0, x1, y1 = goal
        goal_pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        cv2.fillPoly(img, [self._px(affine, goal_pts)], style.GOAL_FILL[goal_colour], cv2.LINE_AA, SHIFT)
        dashes = self._px(affine, _dashes(goal).reshape(-1, 2)).reshape(-1, 2, 2)
        edge = style.COLOURS[goal_colour][1]
        cv2.polylines(img, list(dashes), False, edge, self.thickness, cv2.LINE_AA, SHIFT)
        return img

    def draw(self, world: World, goal: tuple[float, float, float, float], goal_colour: str, view: str):
        """Returns an (size, size, 3) uint8 RGB frame."""
        affine = self._affine(world, view)
        if view == "allo":  # the floor of the fixed camera is drawn once per episode
            if self._static_key != (goal, goal_colour):
                self._static_key, self._static = (goal, goal_colour), self._floor(affine, goal, goal_colour)
            img = self._static.copy()
        else:
            img = self._floor(affine, goal, goal_colour)

        for block in world.blocks:
            fill, edge = style.COLOURS[block.colour]
            if block.shape == "circle":
                self._circle(img, self._body_px(affine, ORIGIN, block.body)[0], BLOCK_SIZE, fill, edge)
            else:
                self._poly(img, self._body_px(affine, block.outline, block.body), fill, edge)

        robot = world.robot
        for finger, local in zip(robot.fingers, FINGER_LOCAL, strict=True):
            pts = self._body_px(affine, local, finger)
            self._poly(img, pts[:4], style.FINGER_FILL, style.FINGER_OUTLINE)
            self._poly(img, pts[4:], style.FINGER_FILL, style.FINGER_OUTLINE)
        centre, *eyes = self._body_px(affine, ROBOT_POINTS, robot.body)
        self._circle(img, centre, ROBOT_RADIUS, style.ROBOT_FILL, style.ROBOT_OUTLINE)
        for eye in eyes[:2]:
            self._circle(img, eye, EYE_RADIUS, style.EYE_WHITE)
        for pupil in eyes[2:]:
            self._circle(img, pupil, PUPIL_RADIUS, style.PUPIL)
        return img
