"""A scripted MatchRegion expert that reads the true state, to generate demos and bound what BC can reach.

A state machine over the discrete actions: pick a target and a free slot in the goal, drive to a pre-grasp
pose, creep in, close, carry the block to its slot, release and back off; on trouble, back off and retry.
"""

import math
import zlib
from dataclasses import dataclass

import numpy as np

from point_lerobot.envs.magical.expert_geometry import (
    HOLD,
    SLOT_MARGIN,
    TURN_LIMIT,
    Circle,
    Point,
    choose_slot,
    depth_in_rect,
    fingers_clear_walls,
    forward,
    heading_to,
    inside_arena,
    next_waypoint,
    pre_grasp_distance,
    segment_distance,
    to_local,
    wrap,
)
from point_lerobot.envs.magical.geom import bounding_radius
from point_lerobot.envs.magical.physics import FINGER_OPEN, ROBOT_RADIUS, Block, encode_action
from point_lerobot.envs.magical.scoring import block_in_goal

FORWARD, BACKWARD, LEFT, RIGHT, NONE = 1, 2, 1, 2, 0
TURN_DEADBAND = 0.14
"""Heading error left alone: one turning frame rotates about 0.3 rad, so a smaller error would overshoot."""
MOVE_CONE = 0.6
NEAR_MOVE_CONE = 0.3
"""Heading error under which the robot drives forward while it turns; above it, it turns in place.
Within TURNING_RADIUS of the target the cone narrows, or the robot would circle the target for ever."""
TURN_STEP = 0.31
"""Heading change of one turning frame (the gear's max_bias, 2.5 rad/s, over 1/8 s)."""
WALL_GAP = 0.01
"""Margin between the open fingers and a wall below which turning in place backs up."""
TURNING_RADIUS = 0.35
"""Driving forward and turning at once traces a circle this big (0.1 u and 0.3 rad per frame)."""
GRASP_AHEAD = 0.36
GRASP_SIDE = 0.08
"""The block is between the fingers when it is this close ahead and this centred (tolerance ~0.1)."""
HELD_AHEAD, HELD_SIDE = (0.22, 0.45), 0.13
AT_POSE = 0.08
CLEARANCE = 0.05
CLOSE_FRAMES, MAX_RELEASE_FRAMES, BACKOFF_FRAMES, MAX_BACKOFF_FRAMES = 2, 6, 3, 8
FINGER_SLACK = 0.05
TIMEOUTS = {"approach": 45, "align": 12, "creep": 14, "carry": 70}
N_HEADINGS = 24
CARRY_TURN_COST = 0.3
"""Cost per radian the robot must turn with the block after grasping, in units of driving distance."""
SWING_LIMIT = 0.72
"""A held block whose centre is farther out than this (per axis) would hit the wall if swung around."""
STUCK_FRAMES = 4
STUCK_MOTION = 0.015
"""Frames without moving or turning more than this, in radians or units, before the expert gives up."""
UNJAM_FRAMES = 2
"""Frames a turn in place may stall (fingers or a held block caught on a wall or a block) before the robot
backs up while it turns."""
REPLAN_SHIFT = 0.05
"""A block pushed this far since the plan was made (by the robot's leading fingers, say) invalidates the
grasp direction: its pre-grasp pose may now lie in a wall or another block, so the approach re-plans."""


@dataclass
class Plan:
    """What the expert is doing with one target: the block, its slot and the grasp direction."""

    block: Block
    slot: Point
    approach: float
    """Heading the robot has while it grasps the block."""
    centres: np.ndarray
    """Every block's centre when the plan was made, to notice when one has been pushed."""


class MatchRegionExpert:
    """Solves MatchRegion from `env.unwrapped.world` and `env.unwrapped.layout`; deterministic per layout.

    Call `reset()` after every `env.reset()`, then `act()` once per step.
    """

    def __init__(self, env):
        self.env = env
        self.reset()

    def reset(self) -> None:
        self._go("choose")
        self._plan: Plan | None = None
        self._timer = 0
        self._failures: dict[int, list[float]] = {}
        """Block index -> grasp headings that failed on it."""
        self._rng: np.random.Generator | None = None

    # State.

    @property
    def _world(self):
        return self.env.unwrapped.world

    @property
    def _goal(self):
        return self.env.unwrapped.layout.goal

    def _robot(self) -> tuple[Point, float]:
        body = self._world.robot.body
        return np.array(body.position), float(body.angle)

    def _targets_left(self) -> list[Block]:
        colour = self.env.unwrapped.layout.goal_colour
        return [b for b in self._world.blocks if b.colour == colour and not block_in_goal(b, self._goal)]

    def _seed(self) -> None:
        layout = self.env.unwrapped.layout
        values = [*layout.goal, *layout.robot] + [v for b in layout.blocks for v in (b.x, b.y, b.angle)]
        self._rng = np.random.default_rng(zlib.crc32(np.asarray(values, dtype=np.float64).tobytes()))

    # Acting.

    def act(self) -> int:
        """The next action id, from the env's true state."""
        if self._rng is None:
            self._seed()
        for _ in range(4):
            action = getattr(self, f"_{self._phase}")()
            if action is not None:
                self._timer += 1
                if self._phase in TIMEOUTS and (self._timer > TIMEOUTS[self._phase] or self._stuck()):
                    self._fail()
                return action
        return encode_action(NONE, NONE, False)

    def _stuck(self) -> bool:
        """True once the robot has stayed put for STUCK_FRAMES frames (pushing at a wall, say)."""
        pos, heading = self._robot()
        pose = np.array([*pos, heading])
        if self._last_pose is not None and np.all(np.abs(pose - self._last_pose) < STUCK_MOTION):
            self._still += 1
        else:
            self._still = 0
        self._last_pose = pose
        return self._still >= STUCK_FRAMES

    def _go(self, phase: str) -> None:
        self._phase, self._timer, self._still, self._last_pose = phase, 0, 0, None
        self._detour: tuple[int, float] | None = None

    def _fail(self) -> None:
        """Remember the grasp direction that failed and back off, so the retry comes from elsewhere."""
        if self._plan is not None:
            self._failures.setdefault(self._world.blocks.index(self._plan.block), []).append(
                self._plan.approach
            )
        self._plan = None
        self._go("backoff")

    def _steer(self, target: Point, close: bool) -> int:
        """Turn toward the target, driving forward once roughly facing it.

        A held block swings out HOLD ahead of the robot, so near a wall the robot backs up while it turns.
        """
        pos, heading = self._robot()
        err = wrap(heading_to(pos, target) - heading)
        turn = LEFT if err > TURN_DEADBAND else RIGHT if err < -TURN_DEADBAND else NONE
        cone = MOVE_CONE if np.linalg.norm(target - pos) > TURNING_RADIUS else NEAR_MOVE_CONE
        move = FORWARD if abs(err) < cone else self._turn_move(turn, close)
        return encode_action(move, turn, close)

    def _turn_move(self, turn: int, close: bool) -> int:
        """Turning in place, back up where a held block or the open fingers would swing into a wall (the
        wall's friction stops the turn), or once a turn has stalled against anything."""
        pos, heading = self._robot()
        if self._still >= UNJAM_FRAMES:
            return BACKWARD
        if close:
            return BACKWARD if not inside_arena(pos + forward(heading) * HOLD, SWING_LIMIT) else NONE
        step = {LEFT: TURN_STEP, RIGHT: -TURN_STEP}.get(turn, 0.0)
        return BACKWARD if not fingers_clear_walls(pos, heading + step, WALL_GAP) else NONE

    # Phases: each returns an action, or None after switching phase.

    def _choose(self) -> int | None:
        targets = self._targets_left()
        if not targets:
            return encode_action(NONE, NONE, False)
        pos, _ = self._robot()
        plans = [self._plan_for(b, pos) for b in targets]
        self._plan = min(plans, key=lambda pc: pc[1])[0]
        self._go("approach")
        return None

    def _approach(self) -> int | None:
        plan = self._plan
        pos, _ = self._robot()
        block = np.array(plan.block.body.position)
        pre = block - forward(plan.approach) * pre_grasp_distance(block, plan.approach)
        if np.linalg.norm(pos - pre) < AT_POSE:
            self._go("align")
            return None
        # A pushed block (the target shoved against a wall, say) moves the pre-grasp pose where the robot
        # may never reach it; re-plan the grasp direction for the same block, keeping the phase's timer.
        if np.max(np.linalg.norm(self._centres() - plan.centres, axis=1)) > REPLAN_SHIFT:
            self._plan = self._plan_for(plan.block, pos)[0]
            return None
        if self._too_close(pos, plan.block):
            return encode_action(BACKWARD, NONE, False)
        waypoint, self._detour = next_waypoint(pos, pre, self._obstacles(exclude=None), self._detour)
        return self._steer(waypoint, close=False)

    def _align(self) -> int | None:
        pos, heading = self._robot()
        block = np.array(self._plan.block.body.position)
        err = wrap(heading_to(pos, block) - heading)
        if abs(err) < TURN_DEADBAND:
            self._go("creep")
            return None
        turn = LEFT if err > 0 else RIGHT
        return encode_action(self._turn_move(turn, False), turn, False)

    def _creep(self) -> int | None:
        pos, heading = self._robot()
        block = np.array(self._plan.block.body.position)
        x, y = to_local(block, pos, heading)
        if y < GRASP_AHEAD and abs(x) < GRASP_SIDE:
            self._go("grasp")
            return None
        if y < HELD_AHEAD[0] or abs(x) > max(HELD_SIDE, y):
            self._fail()
            return None
        return self._steer(block, close=False)

    def _grasp(self) -> int | None:
        if self._timer >= CLOSE_FRAMES:
            self._go("carry")
            return None
        return encode_action(NONE, NONE, True)

    def _carry(self) -> int | None:
        plan = self._plan
        pos, heading = self._robot()
        block = np.array(plan.block.body.position)
        x, y = to_local(block, pos, heading)
        if not (HELD_AHEAD[0] < y < HELD_AHEAD[1] and abs(x) < HELD_SIDE):
            self._fail()
            return None
        if np.linalg.norm(block - plan.slot) < AT_POSE / 2 or (
            block_in_goal(plan.block, self._goal) and depth_in_rect(block, self._goal) > SLOT_MARGIN
        ):
            self._go("release")
            return None
        # The held block leads, so its path is the one planned around the other blocks.
        obstacles = self._obstacles(exclude=plan.block)
        waypoint, self._detour = next_waypoint(block, plan.slot, obstacles, self._detour)
        return self._steer(waypoint, close=True)

    def _release(self) -> int | None:
        """Open fully before moving: the fingers' friction would drag a half-released block back out."""
        angles = self._world.robot.finger_angles()
        if all(abs(a) > FINGER_OPEN - FINGER_SLACK for a in angles) or self._timer >= MAX_RELEASE_FRAMES:
            self._plan = None
            self._go("backoff")
            return None
        return encode_action(NONE, NONE, False)

    def _backoff(self) -> int | None:
        """Reverse a few frames, and on until no block is right in front (so turning will not sweep it)."""
        pos, _ = self._robot()
        if self._timer >= MAX_BACKOFF_FRAMES or (
            self._timer >= BACKOFF_FRAMES and not self._too_close(pos, exclude=None)
        ):
            self._go("choose")
            return None
        return encode_action(BACKWARD, NONE, False)

    # Planning.

    def _too_close(self, pos: Point, exclude: Block | None) -> bool:
        """Whether a delivered block (other than `exclude`) sits in front of the robot, where turning would
        sweep it out of the goal."""
        _, heading = self._robot()
        for b in self._world.blocks:
            if b is exclude or not block_in_goal(b, self._goal):
                continue
            x, y = to_local(np.array(b.body.position), pos, heading)
            if y > 0 and math.hypot(x, y) < ROBOT_RADIUS + CLEARANCE + bounding_radius(b.shape):
                return True
        return False

    def _centres(self) -> np.ndarray:
        """Every block's centre, in world order (as `Plan.centres` stores them)."""
        return np.array([b.body.position for b in self._world.blocks])

    def _obstacles(self, exclude: Block | None) -> list[Circle]:
        """Every block as a circle the robot's centre keeps out of; delivered blocks get a wider berth."""
        out = []
        for b in self._world.blocks:
            if b is exclude:
                continue
            reach = ROBOT_RADIUS + CLEARANCE if block_in_goal(b, self._goal) else ROBOT_RADIUS
            r = reach + bounding_radius(b.shape) + CLEARANCE
            x, y = b.body.position
            out.append((float(x), float(y), r))
        return out

    def _plan_for(self, block: Block, pos: Point) -> tuple[Plan, float]:
        """The cheapest grasp direction and slot for a block, with the cost of doing it."""
        centre = np.array(block.body.position)
        occupied = [np.array(b.body.position) for b in self._world.blocks if b is not block]
        slot = choose_slot(self._goal, centre, occupied)
        failed = self._failures.get(self._world.blocks.index(block), [])
        offset = float(self._rng.uniform(0, 2 * math.pi / N_HEADINGS)) if failed else 0.0
        best, best_cost = 0.0, math.inf
        for k in range(N_HEADINGS):
            heading = wrap(offset + 2 * math.pi * k / N_HEADINGS)
            cost = self._grasp_cost(block, heading, slot, pos)
            cost += sum(2.0 * max(0.0, 1.0 - abs(wrap(heading - h)) / 0.8) for h in failed)
            if cost < best_cost:
                best, best_cost = heading, cost
        return Plan(block, slot, best, self._centres()), best_cost + float(np.linalg.norm(slot - centre))

    def _grasp_cost(self, block: Block, heading: float, slot: Point, pos: Point) -> float:
        """Driving distance to the pre-grasp pose plus the turn left to carry, with penalties for poses
        where a wall or another block is in the way."""
        centre = np.array(block.body.position)
        f = forward(heading)
        grasp = centre - f * HOLD
        pre = centre - f * pre_grasp_distance(centre, heading)
        cost = float(np.linalg.norm(pre - pos))
        if not inside_arena(grasp) or not fingers_clear_walls(grasp, heading):
            cost += 10.0
        if not inside_arena(pre, TURN_LIMIT):
            cost += 3.0
        for x, y, r in self._obstacles(exclude=block):
            if segment_distance(pre, grasp + f * 0.1, np.array([x, y])) < r:
                cost += 5.0
        carry = heading_to(centre, slot)
        cost += CARRY_TURN_COST * abs(wrap(carry - heading))
        return cost
