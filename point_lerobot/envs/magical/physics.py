"""MAGICAL's physics on pymunk 7: a robot steered through a kinematic control body, two squeezing fingers,
and blocks held back by floor-friction joints. Constants are MAGICAL's (see MAGICAL.md)."""

import math

import numpy as np
import pymunk
from pymunk import Vec2d

from point_lerobot.envs.magical.geom import convex_parts, outline, polygon_area, rotate

FPS = 8
SUBSTEPS = 10
DT = 1.0 / (FPS * SUBSTEPS)

ROBOT_RADIUS, ROBOT_MASS, ROBOT_FRICTION = 0.2, 1.0, 0.5
SPEED_FORWARD, SPEED_BACKWARD = 0.8, -0.6
TURN_OFFSET = 1.5
"""Angle the control body leads the robot by when turning; the gear's max_bias caps the rate."""
FINGER_MASS, FINGER_FRICTION = 1.0 / 8, 5.0
FINGER_PIVOT = (0.45 * ROBOT_RADIUS, 0.1 * ROBOT_RADIUS)
FINGER_WIDTH, UPPER_ARM, FOREARM = 0.25 * ROBOT_RADIUS, 1.1 * ROBOT_RADIUS, 0.7 * ROBOT_RADIUS
FOREARM_TILT = math.pi / 8
FINGER_OPEN = math.pi / 8
FINGER_MOTOR_FORCE, FINGER_MOTOR_GAIN, FINGER_MOTOR_MAX_RATE = 4.0, 10.0, 1.0
BLOCK_MASS, BLOCK_FRICTION = 0.5, 0.5
FLOOR_PIVOT_FORCE, FLOOR_GEAR_FORCE = 1.5, 0.1
ARENA_HALF = 1.0
WALL_RADIUS, WALL_FRICTION = 1.0, 0.8

N_ACTIONS = 18
MOVES = (0.0, SPEED_FORWARD, SPEED_BACKWARD)
TURNS = (0.0, TURN_OFFSET, -TURN_OFFSET)
"""Action id = grip * 9 + move * 3 + turn, grip 0 open / 1 close; move none/up/down; turn none/left/right."""


def decode_action(action: int) -> tuple[float, float, bool]:
    """Action id -> (target speed, turn offset, close gripper)."""
    grip, rest = divmod(action, 9)
    move, turn = divmod(rest, 3)
    return MOVES[move], TURNS[turn], bool(grip)


def encode_action(move: int, turn: int, close: bool) -> int:
    return int(close) * 9 + move * 3 + turn


def finger_parts(side: int) -> list[np.ndarray]:
    """Upper arm and inward-tilted forearm of one finger in its pivot frame; side -1 left, +1 right."""
    hw = FINGER_WIDTH / 2
    upper = np.array([[-hw, 0.0], [hw, 0.0], [hw, UPPER_ARM], [-hw, UPPER_ARM]])
    d = np.array([-side * math.sin(FOREARM_TILT), math.cos(FOREARM_TILT)])
    n = np.array([d[1], -d[0]]) * hw
    base = np.array([0.0, UPPER_ARM])
    forearm = np.array([base - n, base + n, base + n + d * FOREARM, base - n + d * FOREARM])
    return [upper, forearm]


def _footprint() -> float:
    pts = [
        (-FINGER_PIVOT[0], FINGER_PIVOT[1]) + rotate(v, FINGER_OPEN)
        for part in finger_parts(-1)
        for v in part
    ]
    return max(ROBOT_RADIUS, max(float(np.hypot(*p)) for p in pts))


ROBOT_FOOTPRINT = _footprint()
"""Radius of a circle around the robot's centre that holds its open fingers (for reset sampling)."""


class Robot:
    """The round robot with two fingers, driven like pymunk's tank demo."""

    def __init__(self, space: pymunk.Space, x: float, y: float, angle: float):
        self.body = pymunk.Body(ROBOT_MASS, pymunk.moment_for_circle(ROBOT_MASS, 0, ROBOT_RADIUS))
        self.body.position, self.body.angle = (x, y), angle
        shape = pymunk.Circle(self.body, ROBOT_RADIUS)
        shape.friction = ROBOT_FRICTION
        shape.filter = pymunk.ShapeFilter(group=1)
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position, self.control.angle = (x, y), angle
        pivot = pymunk.PivotJoint(self.control, self.body, (0, 0), (0, 0))
        pivot.max_bias, pivot.max_force = 0.0, 3.0
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.error_bias, gear.max_bias, gear.max_force = 0.0, 2.5, 1.0
        space.add(self.body, shape, self.control, pivot, gear)
        self.fingers: list[pymunk.Body] = []
        self.motors: list[pymunk.SimpleMotor] = []
        self.speed, self.turn, self.close = 0.0, 0.0, False
        for side in (-1, 1):
            self._add_finger(space, side)

    def _add_finger(self, space: pymunk.Space, side: int) -> None:
        # As in MAGICAL, the body carries the mass and the shapes none, so the finger's centre of mass is
        # its pivot; mass on the shapes would move it 0.2 forward and slow the robot's spin-up.
        parts = finger_parts(side)
        moment = pymunk.moment_for_poly(FINGER_MASS, [tuple(v) for part in parts for v in part])
        body = pymunk.Body(FINGER_MASS, moment)
        anchor = Vec2d(side * FINGER_PIVOT[0], FINGER_PIVOT[1])
        open_angle = -side * FINGER_OPEN
        body.position = self.body.local_to_world(anchor)
        body.angle = self.body.angle + open_angle
        shapes = []
        for verts in parts:
            s = pymunk.Poly(body, [tuple(v) for v in verts])
            s.friction = FINGER_FRICTION
            s.filter = pymunk.ShapeFilter(group=1)
            shapes.append(s)
        pivot = pymunk.PivotJoint(self.body, body, tuple(anchor), (0, 0))
        pivot.error_bias = 0.0
        lo, hi = sorted((0.0, open_angle))
        limit = pymunk.RotaryLimitJoint(self.body, body, lo, hi)
        limit.error_bias = 0.0
        motor = pymunk.SimpleMotor(self.body, body, 0.0)
        motor.max_bias, motor.max_force = 0.0, FINGER_MOTOR_FORCE
        space.add(body, *shapes, pivot, limit, motor)
        self.fingers.append(body)
        self.motors.append(motor)

    def finger_angles(self) -> list[float]:
        return [f.angle - self.body.angle for f in self.fingers]

    def command(self, speed: float, turn: float, close: bool) -> None:
        """Hold a target speed, turn offset and grip until the next command; `update` applies them."""
        self.speed, self.turn, self.close = speed, turn, close

    def update(self) -> None:
        """Aim the control body along the current heading and drive the fingers; MAGICAL does this before
        every physics substep, so a turning robot's velocity follows its heading within the frame."""
        heading = self.body.angle
        self.control.position = self.body.position
        self.control.velocity = Vec2d(-math.sin(heading), math.cos(heading)) * self.speed
        self.control.angle = heading + self.turn
        for side, finger, motor in zip((-1, 1), self.fingers, self.motors, strict=True):
            target = 0.0 if self.close else -side * FINGER_OPEN
            err = target - (finger.angle - heading)
            # Motor rate toward open or closed, proportional to the error (MAGICAL's clip(10 * err, +-1));
            # SimpleMotor holds b.w - a.w = -rate.
            motor.rate = -max(-FINGER_MOTOR_MAX_RATE, min(FINGER_MOTOR_MAX_RATE, FINGER_MOTOR_GAIN * err))


class Block:
    """A pushable block: convex parts on one body, tied to the floor by friction joints."""

    def __init__(self, space: pymunk.Space, shape: str, colour: str, x: float, y: float, angle: float):
        self.shape, self.colour = shape, colour
        self.outline = outline(shape)
        self.parts = convex_parts(shape)
        self.body = pymunk.Body()
        self.body.position, self.body.angle = (x, y), angle
        areas = [polygon_area(p) for p in self.parts]
        shapes = []
        for verts, area in zip(self.parts, areas, strict=True):
            s = (
                pymunk.Circle(self.body, float(np.linalg.norm(verts[0])))
                if shape == "circle"
                else pymunk.Poly(self.body, [tuple(v) for v in verts])
            )
            s.mass, s.friction = BLOCK_MASS * area / sum(areas), BLOCK_FRICTION
            shapes.append(s)
        pivot = pymunk.PivotJoint(space.static_body, self.body, (x, y), (0, 0))
        pivot.max_bias, pivot.max_force = 0.0, FLOOR_PIVOT_FORCE
        gear = pymunk.GearJoint(space.static_body, self.body, 0.0, 1.0)
        gear.max_bias, gear.max_force = 0.0, FLOOR_GEAR_FORCE
        space.add(self.body, *shapes, pivot, gear)


def make_space() -> pymunk.Space:
    space = pymunk.Space()
    space.gravity = (0, 0)
    space.iterations = 10
    space.collision_slop = 0.01
    far = ARENA_HALF + WALL_RADIUS
    corners = [(-far, -far), (far, -far), (far, far), (-far, far)]
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        wall = pymunk.Segment(space.static_body, a, b, WALL_RADIUS)
        wall.friction = WALL_FRICTION
        space.add(wall)
    return space


class World:
    """One MatchRegion scene: walls, robot and blocks; `step` advances one frame of 10 substeps."""

    def __init__(self, robot: tuple[float, float, float], blocks: list[tuple[str, str, float, float, float]]):
        self.space = make_space()
        self.robot = Robot(self.space, *robot)
        self.blocks = [Block(self.space, *spec) for spec in blocks]

    def step(self, action: int) -> None:
        self.robot.command(*decode_action(action))
        for _ in range(SUBSTEPS):
            self.robot.update()  # before every substep, as MAGICAL's frame loop updates its entities
            self.space.step(DT)
