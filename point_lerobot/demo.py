"""`make demo`: the scripted expert on every MatchRegion task, a table of its scores and a PNG strip.

Usage: python -m point_lerobot.demo [--episodes 20] [--out demo_out]
"""

import argparse
import time
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from tqdm import tqdm

from point_lerobot.envs.magical import TASKS
from point_lerobot.envs.magical.expert import MatchRegionExpert

STRIP_FRAMES = 8
DEMO_SEED = 50_000
"""Far from LeRobot's evaluation seeds (1000 + i)."""


def roll(env: gym.Env, expert: MatchRegionExpert, seed: int, keep_frames: bool) -> tuple[dict, list]:
    env.reset(seed=seed)
    expert.reset()
    frames = [env.render()] if keep_frames else []
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(expert.act())
        steps += 1
        done = terminated or truncated
        if keep_frames:
            frames.append(env.render())
    return info | {"steps": steps}, frames


def strip(frames: list[np.ndarray], n: int = STRIP_FRAMES) -> np.ndarray:
    picks = np.linspace(0, len(frames) - 1, n).round().astype(int)
    return np.concatenate([frames[i] for i in picks], axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20, help="layouts per task")
    parser.add_argument("--out", type=Path, default=Path("demo_out"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows, strips = [], []
    start = time.perf_counter()
    for task, spec in TASKS.items():
        env = gym.make(f"gym_magical/{task}")
        expert = MatchRegionExpert(env)
        results = []
        for i in tqdm(range(args.episodes), desc=task, leave=False):
            info, frames = roll(env, expert, DEMO_SEED + i, keep_frames=i == 0)
            results.append(info)
            if frames:
                strips.append(strip(frames))
        success = np.mean([r["is_success"] for r in results])
        score = np.mean([r["score"] for r in results])
        steps = np.mean([r["steps"] for r in results])
        rows.append((task, spec.n_targets, spec.n_distractors, success, score, steps, spec.max_episode_steps))
    print(f"\nScripted expert, {args.episodes} layouts per task (seeds from {DEMO_SEED}):\n")
    print(f"{'task':<11} {'targets':>7} {'distr.':>6} {'success':>8} {'score':>6} {'steps':>6} {'limit':>6}")
    for task, nt, nd, success, score, steps, limit in rows:
        print(f"{task:<11} {nt:>7} {nd:>6} {success:>8.2f} {score:>6.2f} {steps:>6.1f} {limit:>6}")
    path = args.out / "expert_episodes.png"
    cv2.imwrite(str(path), cv2.cvtColor(np.concatenate(strips, axis=0), cv2.COLOR_RGB2BGR))
    print(f"\nwrote {path} (one episode per task, {STRIP_FRAMES} frames each) in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
