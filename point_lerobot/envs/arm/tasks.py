"""The arm's task table; gym ids are generated from it."""

from dataclasses import dataclass

from point_lerobot.envs.registration import register_tasks as register

NAMESPACE = "gym_point_arm"
MAX_DISTRACTORS = 3


@dataclass(frozen=True)
class TaskSpec:
    n_distractors: int
    max_episode_steps: int


TASKS: dict[str, TaskSpec] = {"PickPlace-v0": TaskSpec(n_distractors=1, max_episode_steps=150)}
"""PickPlace: the paper's real-robot test, one distractor by default (`n_distractors` 0..3 overrides it).
The scripted expert needs 49 steps on average and at most 78 on seeds 0-199 with 0-3 distractors
(benchmarks/arm_expert_rates.py): the limit leaves a policy about three times the expert's average."""


def register_tasks() -> None:
    register(NAMESPACE, "point_lerobot.envs.arm.env:PickPlaceEnv", TASKS)
