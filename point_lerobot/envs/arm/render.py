"""The arm's two cameras drawn with OpenCV like MAGICAL's: anti-aliased polygons at sub-pixel precision
(``shift``), objects as projected 3D boxes and cylinders with shaded sides painted far to near, all of a
frame's points projected in one call, and the fixed camera's floor drawn once per episode."""

import math

import cv2
import numpy as np

from point_lerobot.envs.arm import style
from point_lerobot.envs.arm.camera import LOOK_DOWN, SHIFT, Camera, look_at
from point_lerobot.envs.arm.layout import Rect
from point_lerobot.envs.arm.physics import FINGER_DEPTH, FINGER_LENGTH, FINGER_WIDTH, TABLE_HALF, Item, World

WORKSPACE_EYE = np.array([0.0, -0.42, 0.75])
WORKSPACE_TARGET = np.array([0.0, 0.0, 0.0])
WORKSPACE_FOV = 40.0
GRIPPER_FOV = 70.0
CAMERA_ABOVE_TIPS = 0.12
"""The gripper camera sits on the wrist this far above the fingertips, looking straight down: its view
of the table is 2 * tan(35 deg) * (z + 0.12) wide: 17 cm with the fingertips on the table, 50 cm at
z = 0.24."""
PALM_HEIGHT, PALM_DEPTH = 0.025, 0.035
ARM_HALF, ARM_TOP = 0.008, 0.9
CYLINDER_SIDES = 20
_ANGLES = 2 * math.pi * np.arange(CYLINDER_SIDES) / CYLINDER_SIDES
RING = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], axis=1)
SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
FACE_NORMALS = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
"""Outward normals of the square's edges i -> i + 1, in its own frame."""
NEXT_CORNER = np.array([1, 2, 3, 0])
FACES = np.array([[i, (i + 1) % 4, (i + 1) % 4 + 4, i + 4] for i in range(4)])
TABLE_RECT = (-TABLE_HALF, -TABLE_HALF, TABLE_HALF, TABLE_HALF)

Box = tuple[float, float, float, float, float, float, float, tuple[int, int, int]]
"""x, y, angle, half width, half depth, bottom z, top z, colour."""
Cylinder = tuple[float, float, float, float, float, tuple[int, int, int]]
"""x, y, radius, bottom z, top z, colour."""


def _rect_points(rect: Rect, z: float = 0.0) -> np.ndarray:
    x0, y0, x1, y1 = rect
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


def _item_solid(item: Item) -> tuple[str, Box | Cylinder]:
    x, y = item.body.position
    colour = style.COLOURS[item.colour]
    if item.kind == "cube":
        return "box", (x, y, item.body.angle, item.size, item.size, item.z, item.top, colour)
    return "cylinder", (x, y, item.size, item.z, item.top, colour)


class Renderer:
    """Draws the workspace camera and the gripper camera of one `World` at a fixed square size."""

    def __init__(self, size: int):
        self.size = size
        up = np.array([0.0, 0.0, 1.0])
        self.workspace = Camera(
            size, WORKSPACE_FOV, look_at(WORKSPACE_EYE, WORKSPACE_TARGET, up), WORKSPACE_EYE
        )
        self.gripper = Camera(size, GRIPPER_FOV, LOOK_DOWN)
        self._floor_key: Rect | None = None
        self._floor: np.ndarray | None = None

    def _fill(self, img: np.ndarray, pts: np.ndarray, colour) -> None:
        cv2.fillPoly(img, [pts], colour, cv2.LINE_AA, SHIFT)

    def _draw_floor(self, cam: Camera, area: Rect) -> np.ndarray:
        img = np.empty((self.size, self.size, 3), dtype=np.uint8)
        img[:] = style.BACKGROUND
        pts = cam.project(np.concatenate([_rect_points(TABLE_RECT), _rect_points(area)]))
        self._fill(img, pts[:4], style.TABLE)
        self._fill(img, pts[4:], style.AREA)
        return img

    def _paint(self, img: np.ndarray, cam: Camera, solids: list[tuple[str, Box | Cylinder]]) -> None:
        """Draws `solids` in the given order: the side faces turned to the camera, then the top."""
        boxes = np.array([s[:7] for kind, s in solids if kind == "box"], dtype=np.float64).reshape(-1, 7)
        cyls = np.array([s[:5] for kind, s in solids if kind == "cylinder"], dtype=np.float64).reshape(-1, 5)
        n, m = len(boxes), len(cyls)
        cos, sin = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
        rot = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)  # (n, 2, 2)
        corners = np.einsum("nij,nkj->nki", rot, SQUARE * boxes[:, None, 3:5]) + boxes[:, None, 0:2]
        pts3 = np.empty((8 * n + 2 * CYLINDER_SIDES * m, 3))
        box_pts = pts3[: 8 * n].reshape(n, 2, 4, 3)
        box_pts[..., :2] = corners[:, None]
        box_pts[:, 0, :, 2], box_pts[:, 1, :, 2] = boxes[:, 5:6], boxes[:, 6:7]
        cyl_pts = pts3[8 * n :].reshape(m, 2, CYLINDER_SIDES, 3)
        cyl_pts[..., :2] = (RING * cyls[:, None, 2:3] + cyls[:, None, 0:2])[:, None]
        cyl_pts[:, 0, :, 2], cyl_pts[:, 1, :, 2] = cyls[:, 3:4], cyls[:, 4:5]
        px = cam.project(pts3)
        box_px = px[: 8 * n].reshape(n, 8, 2)
        faces = np.ascontiguousarray(box_px[:, FACES])  # (n, 4, 4, 2)
        cyl_px = px[8 * n :].reshape(m, 2 * CYLINDER_SIDES, 2)
        normals = np.einsum("nij,kj->nki", rot, FACE_NORMALS)  # (n, 4, 2)
        mids = (corners + corners[:, NEXT_CORNER]) / 2
        facing = (np.einsum("nkj,nkj->nk", normals, cam.eye[:2] - mids) > 0).tolist()
        shade = style.SIDE_AMBIENT + style.SIDE_DIFFUSE * np.maximum(normals @ style.LIGHT[:2], 0.0)
        box_colours = np.array([s[7] for kind, s in solids if kind == "box"], dtype=np.float64).reshape(n, 3)
        side_colours = np.minimum(box_colours[:, None, :] * shade[..., None], 255).astype(int).tolist()
        cyl_side = style.SIDE_AMBIENT + 0.5 * style.SIDE_DIFFUSE
        above = cam.eye[2]
        b = c = 0
        for kind, solid in solids:
            colour = solid[-1]
            if kind == "box":
                for k, visible in enumerate(facing[b]):
                    if visible:
                        cv2.fillPoly(img, [faces[b, k]], side_colours[b][k], cv2.LINE_AA, SHIFT)
                if above > solid[6]:
                    cv2.fillPoly(img, [box_px[b, 4:]], colour, cv2.LINE_AA, SHIFT)
                b += 1
            else:
                pts = cyl_px[c]
                side = tuple(int(v * cyl_side) for v in colour)
                cv2.fillPoly(img, [cv2.convexHull(pts)], side, cv2.LINE_AA, SHIFT)
                if above > solid[4]:
                    cv2.fillPoly(img, [pts[CYLINDER_SIDES:]], colour, cv2.LINE_AA, SHIFT)
                c += 1

    @staticmethod
    def _distance(cam: Camera, x: float, y: float, z: float) -> float:
        ex, ey, ez = cam.eye
        return math.sqrt((x - ex) ** 2 + (y - ey) ** 2 + (z - ez) ** 2)

    def _resting_far_to_near(self, cam: Camera, world: World) -> list[tuple[float, Item]]:
        found = [
            (self._distance(cam, *i.body.position, i.z + i.height / 2), i)
            for i in world.items
            if i is not world.gripper.held
        ]
        return sorted(found, key=lambda t: -t[0])

    @staticmethod
    def _fingers(world: World) -> list[tuple[str, Box]]:
        g = world.gripper
        half = (FINGER_WIDTH / 2, FINGER_DEPTH / 2)
        return [("box", (*body.position, 0.0, *half, g.z, g.top, style.GRIPPER)) for body in g.fingers]

    def draw_workspace(self, world: World, area: Rect) -> np.ndarray:
        """The fixed camera in front of and above the table; the gripper throws a shadow straight down."""
        cam = self.workspace
        if self._floor_key != area:
            self._floor_key, self._floor = area, self._draw_floor(cam, area)
        img = self._floor.copy()
        g = world.gripper
        half_x = g.opening / 2 + FINGER_WIDTH
        shadow = (g.x - half_x, g.y - PALM_DEPTH / 2, g.x + half_x, g.y + PALM_DEPTH / 2)
        self._fill(img, cam.project(_rect_points(shadow)), style.SHADOW)
        gripper_distance = self._distance(cam, g.x, g.y, g.z + FINGER_LENGTH / 2)
        items = self._resting_far_to_near(cam, world)
        solids = [_item_solid(i) for d, i in items if d >= gripper_distance]
        if g.held is not None:
            solids.append(_item_solid(g.held))
        solids += self._fingers(world)
        solids.append(
            ("box", (g.x, g.y, 0.0, half_x, PALM_DEPTH / 2, g.top, g.top + PALM_HEIGHT, style.GRIPPER))
        )
        solids.append(("box", (g.x, g.y, 0.0, ARM_HALF, ARM_HALF, g.top + PALM_HEIGHT, ARM_TOP, style.ARM)))
        solids += [_item_solid(i) for d, i in items if d < gripper_distance]
        self._paint(img, cam, solids)
        return img

    def draw_gripper(self, world: World, area: Rect) -> np.ndarray:
        """The wrist camera looking straight down between the fingers (+y at the top of the image)."""
        g = world.gripper
        cam = self.gripper
        cam.eye = np.array([g.x, g.y, g.z + CAMERA_ABOVE_TIPS])
        img = self._draw_floor(cam, area)
        solids = [_item_solid(i) for _, i in self._resting_far_to_near(cam, world)]
        if g.held is not None:
            solids.append(_item_solid(g.held))
        self._paint(img, cam, solids + self._fingers(world))
        return img
