"""Arm env steps per second: both 64 px cameras in one process (the issue's target is 1,500), each camera
alone, physics alone, and a 2-worker AsyncVectorEnv.

Prints one JSON line per figure. Usage: python benchmarks/arm_env_speed.py [--steps 5000] [--distractors 1]
"""

import argparse
import json
import os
import platform
import time

import cv2
import gymnasium as gym
import numpy as np

import point_lerobot  # noqa: F401
from point_lerobot.envs.arm.physics import N_ACTIONS, World

GYM_ID = "gym_point_arm/PickPlace-v0"


def _line(**fields) -> None:
    base = {"benchmark": "arm_env_speed", "machine": platform.processor() or platform.machine()}
    load = {"cpus": os.cpu_count(), "cv2_threads": cv2.getNumThreads(), "load_1min": os.getloadavg()[0]}
    print(json.dumps(base | fields | load), flush=True)


def _timed(step, steps: int) -> float:
    actions = np.random.default_rng(0).integers(N_ACTIONS, size=steps)
    start = time.perf_counter()
    for a in actions:
        step(int(a))
    return steps / (time.perf_counter() - start)


def single_process(n_distractors: int, steps: int) -> float:
    env = gym.make(GYM_ID, n_distractors=n_distractors)
    env.reset(seed=0)

    def step(a: int) -> None:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()

    return _timed(step, steps)


def camera_alone(n_distractors: int, camera: str, steps: int) -> float:
    env = gym.make(GYM_ID, n_distractors=n_distractors).unwrapped
    env.reset(seed=0)
    draw = env._camera.draw_workspace if camera == "workspace" else env._camera.draw_gripper

    def step(a: int) -> None:
        env.world.step(a)
        draw(env.world, env.layout.area)

    return _timed(step, steps)


def physics_alone(n_distractors: int, steps: int) -> float:
    env = gym.make(GYM_ID, n_distractors=n_distractors).unwrapped
    env.reset(seed=0)
    layout = env.layout
    world = World(
        layout.gripper, [(i.kind, i.colour, i.x, i.y, i.angle, i.size, i.height) for i in layout.items]
    )
    return _timed(world.step, steps)


def async_vector(n_distractors: int, steps: int, workers: int = 2) -> float:
    def make():
        import point_lerobot.envs  # noqa: F401  (registers the ids inside forkserver workers)

        return gym.make(GYM_ID, n_distractors=n_distractors)

    vec = gym.vector.AsyncVectorEnv([make] * workers, context="forkserver")
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    n = steps // workers
    start = time.perf_counter()
    for _ in range(n):
        vec.step(rng.integers(N_ACTIONS, size=workers))
    rate = n * workers / (time.perf_counter() - start)
    vec.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--distractors", type=int, default=1)
    args = parser.parse_args()
    d, n = args.distractors, args.steps
    _line(setting="both 64 px cameras, one process", distractors=d, steps_per_s=round(single_process(d, n)))
    for camera in ("workspace", "gripper"):
        rate = camera_alone(d, camera, n)
        _line(setting=f"physics + {camera} camera 64 px", distractors=d, steps_per_s=round(rate))
    _line(setting="physics alone (5 substeps)", distractors=d, steps_per_s=round(physics_alone(d, n)))
    rate = async_vector(d, n)
    _line(setting="AsyncVectorEnv, 2 workers, both cameras 64 px", distractors=d, steps_per_s=round(rate))


if __name__ == "__main__":
    main()
