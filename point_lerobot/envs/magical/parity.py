"""Open-floor motion of the robot, measured the way MAGICAL.md measures the original, so physics changes can
be checked against the original's numbers (forward and backward displacement, turning, frame by frame)."""

import math

import numpy as np

from point_lerobot.envs.magical.physics import World, encode_action

MOTIONS = {
    "forward": encode_action(1, 0, False),
    "backward": encode_action(2, 0, False),
    "left": encode_action(0, 1, False),
}
"""Repeated action per motion: move up / move down / turn left, gripper open."""
START_RADIUS = 0.3
"""The robot starts within this distance of the arena's centre."""


def start_poses(n_layouts: int, seed: int = 0) -> list[tuple[float, float, float]]:
    """Robot poses (x, y, heading) uniform over the disc of START_RADIUS, any heading."""
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(n_layouts):
        r = START_RADIUS * math.sqrt(rng.uniform())
        a, heading = rng.uniform(-math.pi, math.pi, size=2)
        poses.append((r * math.cos(a), r * math.sin(a), float(heading)))
    return poses


def open_floor_motion(motion: str, frames: int = 8, n_layouts: int = 28, seed: int = 0) -> np.ndarray:
    """Mean over layouts, after each of `frames` frames of the repeated action, of the robot's distance from
    its start ("forward", "backward") or its cumulative unwrapped heading change ("left"); no blocks."""
    if motion not in MOTIONS:
        raise ValueError(f"`motion` must be one of {list(MOTIONS)}. Got {motion!r}.")
    runs = np.zeros((n_layouts, frames))
    for i, pose in enumerate(start_poses(n_layouts, seed)):
        world = World(pose, [])
        body = world.robot.body
        start, angle0 = np.array(body.position), body.angle
        for t in range(frames):
            world.step(MOTIONS[motion])
            # pymunk's body angle is not wrapped, so it is the cumulative heading already.
            runs[i, t] = body.angle - angle0 if motion == "left" else np.linalg.norm(body.position - start)
    return runs.mean(axis=0)
