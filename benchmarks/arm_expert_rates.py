"""How often the scripted arm expert solves PickPlace within the registered step limit, per distractor
count (the issue's bar: 95% for 0-3 distractors on 200 seeds each).

Prints one JSON line per distractor count.
Usage: python benchmarks/arm_expert_rates.py [--episodes 200] [--seed-offset 0] [--distractors 0,1,2,3]
"""

import argparse
import json

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import point_lerobot  # noqa: F401
from point_lerobot.envs.arm.expert import PickPlaceExpert
from point_lerobot.envs.expert_rollout import rollout_expert

GYM_ID = "gym_point_arm/PickPlace-v0"


def measure(n_distractors: int, episodes: int, seed_offset: int = 0) -> dict:
    env = gym.make(GYM_ID, n_distractors=n_distractors)
    expert = PickPlaceExpert(env)
    seeds = range(seed_offset, seed_offset + episodes)
    results = [
        rollout_expert(env, expert, s) for s in tqdm(seeds, desc=f"{n_distractors} distractors", leave=False)
    ]
    solved = np.array([info["is_success"] for _, info in results])
    steps = np.array([len(actions) for actions, _ in results])
    return {
        "benchmark": "arm_expert_rates",
        "task": "PickPlace-v0",
        "n_distractors": n_distractors,
        "episodes": episodes,
        "seed_offset": seed_offset,
        "success_rate": round(float(solved.mean()), 4),
        "mean_steps": round(float(steps.mean()), 2),
        "max_steps_solved": int(steps[solved].max()) if solved.any() else None,
        "step_limit": env.spec.max_episode_steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--episodes", type=int, default=200, help="layouts per count, seeds offset..offset+N-1"
    )
    parser.add_argument("--seed-offset", type=int, default=0)
    parser.add_argument("--distractors", default="0,1,2,3", help="comma-separated distractor counts")
    args = parser.parse_args()
    for d in args.distractors.split(","):
        print(json.dumps(measure(int(d), args.episodes, args.seed_offset)), flush=True)


if __name__ == "__main__":
    main()
