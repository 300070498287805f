"""A scripted MatchRegion expert that reads the true state, to generate demos and bound what BC can reach.

A state machine over the discrete actions: pick a target and a free slot in the goal, drive to a pre-grasp
pose, creep in, close, carry the block to its slot, release and back off; on trouble, back off and retry.
"""

import math
import zlib
from dataclasses import dataclass

import numpy as np

from point_lerobot.envs.magical.expert_geometry import (
    Circle,
    Point,
    depth_in_rect,
    fingers_clear_walls,
    forward,
    heading_to,
    inset,
    inside_arena,
    next_waypoint,
    segment_distance,
    slot_candidates,
    to_local,
    wrap,
)
from point_lerobot.envs.magical.geom import bounding_radius
from point_lerobot.envs.magical.physics import ROBOT_RADIUS, Block, encode_action
from point_lerobot.envs.magical.scoring import block_in_goal

FORWARD, BACKWARD, LEFT, RIGHT, NONE = 1, 2, 1, 2, 0
TURN_DEADBAND = 0.14
"""Heading error left alone: one turning frame rotates about 0.3 rad, so a smaller error would overshoot."""
MOVE_CONE = 0.6
"""Heading error under which the robot drives forward while it turns; above it, it turns in place."""
HOLD = 0.32
"""Distance from the robot's centre to a grasped block's centre (measured: 0.30-0.34 for every shape)."""
PRE_GRASP = 0.5
GRASP_AHEAD = 0.36
GRASP_SIDE = 0.08
"""The block is between the fingers when it is this close ahead and this centred (tolerance ~0.1)."""
HELD_AHEAD, HELD_SIDE = (0.22, 0.45), 0.13
AT_POSE = 0.08
SLOT_MARGIN = 0.13
SLOT_SPACING = 0.3
"""Slots keep delivered blocks this far apart, so carrying one in does not knock another out."""
CLEARANCE = 0.05
CLOSE_FRAMES, RELEASE_FRAMES, BACKOFF_FRAMES = 2, 2, 4
TIMEOUTS = {"approach": 60, "align": 12, "creep": 14, "carry": 70}
N_HEADINGS = 24


@dataclass
class Plan:
    """What the expert is doing with one target: the block, its slot and the grasp direction."""

    block: Block
    slot: Point
    approach: float
    """Heading the robot has while it grasps the block."""


class MatchRegionExpert:
    """Solves MatchRegion from `env.unwrapped.world` and `env.unwrapped.layout`; deterministic per layout.

    Call `reset()` after every `env.reset()`, then `act()` once per step.
    """

    def __init__(self, env):
        self.env = env
        self.reset()

    def reset(self) -> None:
        self._phase = "choose"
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
                if self._phase in TIMEOUTS and self._timer > TIMEOUTS[self._phase]:
                    self._fail()
                return action
        return encode_action(NONE, NONE, False)

    def _go(self, phase: str) -> None:
        self._phase, self._timer = phase, 0

    def _fail(self) -> None:
        """Remember the grasp direction that failed and back off, so the retry comes from elsewhere."""
        if self._plan is not None:
            self._failures.setdefault(self._world.blocks.index(self._plan.block), []).append(
                self._plan.approach
            )
        self._plan = None
        self._go("backoff")

    def _steer(self, target: Point, close: bool) -> int:
        pos, heading = self._robot()
        err = wrap(heading_to(pos, target) - heading)
        turn = LEFT if err > TURN_DEADBAND else RIGHT if err < -TURN_DEADBAND else NONE
        move = FORWARD if abs(err) < MOVE_CONE else NONE
        return encode_action(move, turn, close)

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
        pre = block - forward(plan.approach) * self._pre_grasp(block, plan.approach)
        if np.linalg.norm(pos - pre) < AT_POSE:
            self._go("align")
            return None
        obstacles = self._obstacles(exclude=None)
        return self._steer(next_waypoint(pos, pre, obstacles), close=False)

    def _align(self) -> int | None:
        pos, heading = self._robot()
        block = np.array(self._plan.block.body.position)
        err = wrap(heading_to(pos, block) - heading)
        if abs(err) < TURN_DEADBAND:
            self._go("creep")
            return None
        return encode_action(NONE, LEFT if err > 0 else RIGHT, False)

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
        d = plan.slot - pos
        stop = plan.slot - d / max(float(np.linalg.norm(d)), 1e-9) * HOLD
        obstacles = self._obstacles(exclude=plan.block)
        waypoint = next_waypoint(pos, stop, obstacles)
        if np.linalg.norm(waypoint - stop) < 1e-9:
            waypoint = plan.slot
        return self._steer(waypoint, close=True)

    def _release(self) -> int | None:
        if self._timer >= RELEASE_FRAMES:
            self._plan = None
            self._go("backoff")
            return None
        return encode_action(NONE, NONE, False)

    def _backoff(self) -> int | None:
        if self._timer >= BACKOFF_FRAMES:
            self._go("choose")
            return None
        return encode_action(BACKWARD, NONE, False)

    # Planning.

    def _obstacles(self, exclude: Block | None) -> list[Circle]:
        """Every block as a circle the robot's centre keeps out of; delivered blocks get a wider berth."""
        out = []
        for b in self._world.blocks:
            if b is exclude:
                continue
            r = ROBOT_RADIUS + bounding_radius(b.shape) + CLEARANCE
            if block_in_goal(b, self._goal):
                r += CLEARANCE
            x, y = b.body.position
            out.append((float(x), float(y), r))
        return out

    def _pre_grasp(self, block: Point, heading: float) -> float:
        """Distance of the pre-grasp pose from the block, shortened where a wall is behind it."""
        f = forward(heading)
        for dist in np.linspace(PRE_GRASP, HOLD + 0.06, 6):
            if inside_arena(block - f * dist):
                return float(dist)
        return HOLD + 0.06

    def _plan_for(self, block: Block, pos: Point) -> tuple[Plan, float]:
        """The cheapest grasp direction and slot for a block, with the cost of doing it."""
        centre = np.array(block.body.position)
        slot = self._slot_for(centre, block)
        others = [b for b in self._world.blocks if b is not block]
        failed = self._failures.get(self._world.blocks.index(block), [])
        offset = float(self._rng.uniform(0, 2 * math.pi / N_HEADINGS)) if failed else 0.0
        best, best_cost = 0.0, math.inf
        for k in range(N_HEADINGS):
            heading = wrap(offset + 2 * math.pi * k / N_HEADINGS)
            cost = self._grasp_cost(centre, heading, slot, pos, others)
            cost += sum(2.0 * max(0.0, 1.0 - abs(wrap(heading - h)) / 0.8) for h in failed)
            if cost < best_cost:
                best, best_cost = heading, cost
        return Plan(block, slot, best), best_cost + float(np.linalg.norm(slot - centre))

    def _grasp_cost(
        self, centre: Point, heading: float, slot: Point, pos: Point, others: list[Block]
    ) -> float:
        f = forward(heading)
        grasp = centre - f * HOLD
        pre = centre - f * self._pre_grasp(centre, heading)
        cost = float(np.linalg.norm(pre - pos))
        if not inside_arena(grasp) or not fingers_clear_walls(grasp, heading):
            cost += 10.0
        for b in others:
            c, r = np.array(b.body.position), ROBOT_RADIUS + bounding_radius(b.shape) + 0.02
            if segment_distance(pre, grasp + f * 0.1, c) < r:
                cost += 5.0
        carry = heading_to(centre, slot)
        cost += 0.15 * abs(wrap(carry - heading))
        return cost

    def _slot_for(self, centre: Point, block: Block) -> Point:
        """The free spot of the goal nearest the block, at least SLOT_SPACING from blocks already there."""
        inner = inset(self._goal, SLOT_MARGIN)
        occupied = [
            np.array(b.body.position)
            for b in self._world.blocks
            if b is not block and depth_in_rect(np.array(b.body.position), self._goal) > -0.1
        ]
        best, best_cost = None, math.inf
        for s in slot_candidates(inner, 7):
            gap = min((float(np.linalg.norm(s - o)) for o in occupied), default=math.inf)
            cost = float(np.linalg.norm(s - centre)) + (10.0 - gap if gap < SLOT_SPACING else 0.0)
            if cost < best_cost:
                best, best_cost = s, cost
        return best
