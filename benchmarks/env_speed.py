"""Env steps per second: one process per camera setting, physics alone, and a 2-worker AsyncVectorEnv.

Prints one JSON line per figure. Usage: python benchmarks/env_speed.py [--task MR-T1D-v0] [--steps 5000]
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
from point_lerobot.envs.magical.physics import World

SETTINGS = [("allo", 64), ("ego", 64), ("both", 96)]


def _line(**fields) -> None:
    base = {"benchmark": "env_speed", "machine": platform.processor() or platform.machine()}
    threads = {"cpus": os.cpu_count(), "cv2_threads": cv2.getNumThreads()}
    print(json.dumps(base | fields | threads), flush=True)


def single_process(task: str, view: str, size: int, steps: int) -> float:
    env = gym.make(f"gym_magical/{task}", view=view, image_size=size)
    actions = np.random.default_rng(0).integers(18, size=steps)
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def physics_alone(task: str, steps: int) -> float:
    env = gym.make(f"gym_magical/{task}", image_size=16)
    env.reset(seed=0)
    layout = env.unwrapped.layout
    world = World(layout.robot, [(b.shape, b.colour, b.x, b.y, b.angle) for b in layout.blocks])
    actions = np.random.default_rng(0).integers(18, size=steps)
    start = time.perf_counter()
    for a in actions:
        world.step(int(a))
    return steps / (time.perf_counter() - start)


def async_vector(task: str, steps: int, workers: int = 2) -> float:
    def make():
        import point_lerobot.envs  # noqa: F401  (registers the ids inside forkserver workers)

        return gym.make(f"gym_magical/{task}")

    vec = gym.vector.AsyncVectorEnv([make] * workers, context="forkserver")
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    n = steps // workers
    start = time.perf_counter()
    for _ in range(n):
        vec.step(rng.integers(18, size=workers))
    rate = n * workers / (time.perf_counter() - start)
    vec.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="MR-T1D-v0")
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    for view, size in SETTINGS:
        rate = single_process(args.task, view, size, args.steps)
        _line(task=args.task, setting=f"{view} {size}px, one process", steps_per_s=round(rate))
    _line(task=args.task, setting="physics alone", steps_per_s=round(physics_alone(args.task, args.steps)))
    rate = async_vector(args.task, args.steps)
    _line(task=args.task, setting="AsyncVectorEnv, 2 workers, allo 64px", steps_per_s=round(rate))


if __name__ == "__main__":
    main()
