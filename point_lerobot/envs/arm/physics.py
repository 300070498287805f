"""The tabletop arm's physics: pymunk for the table plane (objects slide with friction and are pushed by
the gripper's fingers), heights kept by hand (the gripper's own z, a held cube carried, a released one
falling). Two shapes collide only where their height ranges overlap. Units: metres, seconds, kilograms."""

import math
from dataclasses import dataclass, field

import pymunk

FPS = 10
SUBSTEPS = 5
FRAME_DT = 1.0 / FPS
DT = FRAME_DT / SUBSTEPS
GRAVITY = 9.81

TABLE_HALF = 0.30
RIM_RADIUS = 0.05
MOVE_STEP, GRIP_STEP = 0.02, 0.01
"""One action moves the gripper 2 cm along x, y or z, or opens or closes the fingers by 1 cm."""
Z_MAX, OPEN_MAX = 0.24, 0.08
"""Fingertip height above the table and finger opening (between the inner faces), both from 0."""
FINGER_WIDTH, FINGER_DEPTH, FINGER_LENGTH = 0.012, 0.02, 0.06
"""A finger's size along x (the closing axis), along y and along z."""
CUBE_SIDE, ITEM_MASS, FRICTION = 0.04, 0.1, 0.5
DISTRACTOR_RADIUS, DISTRACTOR_HEIGHT = (0.02, 0.03), (0.03, 0.06)
GRASP_Z = CUBE_SIDE / 2
"""The fingers grasp the cube only if their tips reach its middle or lower..."""
GRASP_SIDE = CUBE_SIDE / 2
"""...and the cube's centre is this close to the fingers' centre line (along y)."""
CONTACT_SLOP = 0.002
GRIPPER_HALF_X = OPEN_MAX / 2 + FINGER_WIDTH
REACH = TABLE_HALF - GRIPPER_HALF_X - 2 * DISTRACTOR_RADIUS[1] - 0.01
"""The gripper's centre stays within +-REACH, so a finger can never squeeze an object against the rim."""

N_ACTIONS = 8
X_PLUS, X_MINUS, Y_PLUS, Y_MINUS, Z_PLUS, Z_MINUS, OPEN, CLOSE = range(N_ACTIONS)
ACTION_NAMES = ("x+", "x-", "y+", "y-", "z+", "z-", "open", "close")
MOVES = {
    X_PLUS: (1, 0, 0),
    X_MINUS: (-1, 0, 0),
    Y_PLUS: (0, 1, 0),
    Y_MINUS: (0, -1, 0),
    Z_PLUS: (0, 0, 1),
    Z_MINUS: (0, 0, -1),
}


@dataclass
class Item:
    """A cube or a cylinder: a pymunk body on the table plane, with its height range kept here."""

    kind: str
    """"cube" or "cylinder"."""
    colour: str
    size: float
    """Half the cube's side, or the cylinder's radius."""
    height: float
    body: pymunk.Body
    shape: pymunk.Shape
    z: float = 0.0
    """Height of the bottom face above the table."""
    vz: float = 0.0
    state: str = "table"
    """"table" (dynamic, on the table), "held" (kinematic, carried) or "falling" (kinematic, dropping)."""
    joints: list[pymunk.Constraint] = field(default_factory=list)

    @property
    def top(self) -> float:
        return self.z + self.height

    def half_extent(self) -> float:
        """Half the footprint's width along x (and, for a square, along y)."""
        if self.kind == "cylinder":
            return self.size
        a = self.body.angle
        return self.size * (abs(math.cos(a)) + abs(math.sin(a)))


class Gripper:
    """A Cartesian gripper: two kinematic fingers that close along x; its height is its own state."""

    def __init__(self, space: pymunk.Space, x: float, y: float, z: float, opening: float):
        self.x, self.y, self.z, self.opening = x, y, z, opening
        self.held: Item | None = None
        self.hold_offset = 0.0
        """Fingertip height above the held cube's bottom."""
        self.hold_dy = 0.0
        self.fingers: list[pymunk.Body] = []
        self.shapes: list[pymunk.Shape] = []
        for side in (-1, 1):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = self.finger_centre(side, x, y, opening)
            shape = pymunk.Poly.create_box(body, (FINGER_WIDTH, FINGER_DEPTH))
            shape.friction = FRICTION
            space.add(body, shape)
            self.fingers.append(body)
            self.shapes.append(shape)

    @property
    def top(self) -> float:
        return self.z + FINGER_LENGTH

    @staticmethod
    def finger_centre(side: int, x: float, y: float, opening: float) -> tuple[float, float]:
        return x + side * (opening / 2 + FINGER_WIDTH / 2), y


class World:
    """One tabletop scene; `step(action)` advances one frame of SUBSTEPS physics steps."""

    def __init__(self, gripper: tuple[float, float, float, float], items: list[tuple]):
        """`gripper` = (x, y, z, opening); `items` = (kind, colour, x, y, angle, size, height) each."""
        self.space = pymunk.Space()
        self.space.iterations = 10
        self.space.collision_slop = 0.001
        far = TABLE_HALF + RIM_RADIUS
        corners = [(-far, -far), (far, -far), (far, far), (-far, far)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            self.space.add(pymunk.Segment(self.space.static_body, a, b, RIM_RADIUS))
        self.gripper = Gripper(self.space, *gripper)
        self.items = [self._add_item(*spec) for spec in items]
        self.cube = next(i for i in self.items if i.kind == "cube")
        self._owner: dict[pymunk.Shape, Item | Gripper] = {s: self.gripper for s in self.gripper.shapes}
        self._owner |= {i.shape: i for i in self.items}
        self.space.on_collision(pre_solve=self._only_at_overlapping_heights)

    def _add_item(self, kind: str, colour: str, x: float, y: float, angle: float, size: float, height: float):
        body = pymunk.Body()
        body.position, body.angle = (x, y), angle
        if kind == "cube":
            shape = pymunk.Poly.create_box(body, (2 * size, 2 * size))
        else:
            shape = pymunk.Circle(body, size)
        shape.mass, shape.friction = ITEM_MASS, FRICTION
        self.space.add(body, shape)
        item = Item(kind, colour, size, height, body, shape)
        self._add_floor_friction(item)
        return item

    def _add_floor_friction(self, item: Item) -> None:
        """Coulomb-like table friction: joints that cancel sliding and turning up to mu * m * g."""
        pivot = pymunk.PivotJoint(self.space.static_body, item.body, item.body.position, (0, 0))
        pivot.max_bias, pivot.max_force = 0.0, FRICTION * ITEM_MASS * GRAVITY
        gear = pymunk.GearJoint(self.space.static_body, item.body, 0.0, 1.0)
        gear.max_bias, gear.max_force = 0.0, FRICTION * ITEM_MASS * GRAVITY * item.size
        self.space.add(pivot, gear)
        item.joints = [pivot, gear]

    def _only_at_overlapping_heights(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        a, b = (self._owner.get(s) for s in arbiter.shapes)
        if a is not None and b is not None and (a.z >= b.top or b.z >= a.top):
            arbiter.process_collision = False

    def below(self, shape: pymunk.Shape, bottom: float) -> float:
        """Top of the highest item under `shape` that lies wholly below `bottom` (0: the bare table)."""
        shape.cache_bb()
        tops = [0.0]
        for hit in self.space.shape_query(shape):
            item = self._owner.get(hit.shape)
            if isinstance(item, Item) and item.top <= bottom + 1e-9:
                tops.append(item.top)
        return max(tops)

    def step(self, action: int) -> None:
        g = self.gripper
        dx, dy, dz = MOVES.get(action, (0, 0, 0))
        x = min(max(g.x + dx * MOVE_STEP, -REACH), REACH)
        y = min(max(g.y + dy * MOVE_STEP, -REACH), REACH)
        z, opening = g.z, g.opening
        if dz > 0:
            z = min(g.z + MOVE_STEP, Z_MAX)
        elif dz < 0:
            z = max(g.z - MOVE_STEP, self._lowest_z())
        elif action == OPEN:
            opening = min(g.opening + GRIP_STEP, OPEN_MAX)
            if g.held is not None:
                self._release()
        elif action == CLOSE and g.held is None:
            opening = self._close()
        self._move(x, y, z, opening)

    def _lowest_z(self) -> float:
        """The fingertips stop on whatever is under a finger, and a held cube on whatever is under it."""
        g = self.gripper
        floor = max(self.below(s, g.z) for s in g.shapes)
        if g.held is not None:
            floor = max(floor, self.below(g.held.shape, g.held.z) + g.hold_offset)
        return floor

    def _between_fingers(self) -> list[tuple[float, Item]]:
        """(opening at which the fingers touch it, item) for each item between the fingers at their height."""
        g = self.gripper
        found = []
        for item in self.items:
            if item.state == "held" or item.z >= g.top or item.top <= g.z:
                continue
            px, py = item.body.position
            ex = item.half_extent()
            if abs(py - g.y) > ex + FINGER_DEPTH / 2 or abs(px - g.x) + ex > g.opening / 2 + CONTACT_SLOP:
                continue
            found.append((2 * (ex + abs(px - g.x)), item))
        return found

    def _close(self) -> float:
        """Closes by one step; stops at the first item touched, and grasps it if it is the cube held low."""
        g = self.gripper
        opening = max(g.opening - GRIP_STEP, 0.0)
        touched = [(width, item) for width, item in self._between_fingers() if width >= opening]
        if not touched:
            return opening
        width, item = max(touched, key=lambda t: t[0])
        cy = item.body.position.y
        if item is self.cube and item.state == "table" and g.z <= GRASP_Z and abs(cy - g.y) <= GRASP_SIDE:
            self._grasp(item)
            return CUBE_SIDE
        return width

    def _grasp(self, item: Item) -> None:
        """The fingers square the cube and centre it between them; it is carried from now on."""
        g = self.gripper
        self.space.remove(*item.joints)
        item.joints = []
        item.body.body_type = pymunk.Body.KINEMATIC
        item.body.angle = round(item.body.angle / (math.pi / 2)) * (math.pi / 2)
        item.body.position = (g.x, item.body.position.y)
        item.body.velocity, item.body.angular_velocity = (0, 0), 0.0
        item.state = "held"
        g.held, g.hold_offset, g.hold_dy = item, g.z - item.z, item.body.position.y - g.y

    def _release(self) -> None:
        item = self.gripper.held
        self.gripper.held = None
        item.state, item.vz = "falling", 0.0
        item.body.velocity = (0, 0)
        if item.z <= 0.0:
            self._land(item)

    def _land(self, item: Item) -> None:
        item.z, item.vz, item.state = 0.0, 0.0, "table"
        item.body.body_type = pymunk.Body.DYNAMIC
        item.body.velocity, item.body.angular_velocity = (0, 0), 0.0
        self._add_floor_friction(item)

    def _move(self, x: float, y: float, z: float, opening: float) -> None:
        """Drives the kinematic fingers (and a held cube) to their targets over one frame, so they push."""
        g = self.gripper
        g.z = z
        targets = [g.finger_centre(side, x, y, opening) for side in (-1, 1)]
        held_target = (x, y + g.hold_dy)
        if g.held is not None:
            g.held.z = z - g.hold_offset
        moving = list(zip(g.fingers, targets, strict=True))
        if g.held is not None:
            moving.append((g.held.body, held_target))
        for body, (tx, ty) in moving:
            px, py = body.position
            body.velocity = ((tx - px) / FRAME_DT, (ty - py) / FRAME_DT)
        for _ in range(SUBSTEPS):
            for item in self.items:
                if item.state == "falling":
                    item.vz -= GRAVITY * DT
                    item.z += item.vz * DT
                    if item.z <= 0.0:
                        self._land(item)
            self.space.step(DT)
        for body, target in moving:
            body.position, body.velocity = target, (0, 0)
        g.x, g.y, g.opening = x, y, opening
