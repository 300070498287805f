"""How often the scripted expert solves each MatchRegion task within the registered step limit.

The issue's bar: 95% of T1/T1D, 90% of T2/T2D, 70% of T3/T3D layouts (seeds 0..N-1). Prints one JSON line
per task. Usage: python benchmarks/expert_rates.py [--episodes 200] [--seed-offset 0] [--tasks MR-T1-v0,...]
A second seed set (--seed-offset 200) checks that a change to the expert is not tuned to seeds 0..N-1.
"""

import argparse
import json

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import point_lerobot  # noqa: F401
from point_lerobot.envs.expert_rollout import rollout_expert
from point_lerobot.envs.magical import TASKS
from point_lerobot.envs.magical.expert import MatchRegionExpert


def measure(task: str, episodes: int, image_size: int | None = None, seed_offset: int = 0) -> dict:
    """Success rate, mean score and mean steps over seeds seed_offset .. seed_offset + episodes - 1."""
    kwargs = {} if image_size is None else {"image_size": image_size}
    env = gym.make(f"gym_magical/{task}", **kwargs)
    expert = MatchRegionExpert(env)
    seeds = range(seed_offset, seed_offset + episodes)
    results = [rollout_expert(env, expert, s) for s in tqdm(seeds, desc=task, leave=False)]
    solved = np.array([info["is_success"] for _, info in results])
    scores = np.array([info["score"] for _, info in results])
    steps = np.array([len(actions) for actions, _ in results])
    return {
        "benchmark": "expert_rates",
        "task": task,
        "episodes": episodes,
        "seed_offset": seed_offset,
        "success_rate": round(float(solved.mean()), 4),
        "mean_score": round(float(scores.mean()), 4),
        "mean_steps": round(float(steps.mean()), 2),
        "step_limit": env.spec.max_episode_steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=200, help="layouts per task, seeds 0..N-1")
    parser.add_argument("--seed-offset", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma-separated task names")
    parser.add_argument("--image-size", type=int, default=None, help="camera size (default: the env's)")
    args = parser.parse_args()
    for task in args.tasks.split(","):
        print(json.dumps(measure(task.strip(), args.episodes, args.image_size, args.seed_offset)), flush=True)


if __name__ == "__main__":
    main()
