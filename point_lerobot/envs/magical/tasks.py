"""The MatchRegion task table; gym ids are generated from it."""

from dataclasses import dataclass

from point_lerobot.envs.registration import register_tasks as register

NAMESPACE = "gym_magical"
MAX_DISTRACTORS = 4


@dataclass(frozen=True)
class TaskSpec:
    n_targets: int
    n_distractors: int
    max_episode_steps: int


TASKS: dict[str, TaskSpec] = {
    f"MR-T{n}{'D' if d else ''}-v0": TaskSpec(n, d, 200 if n == 3 else 120) for n in (1, 2, 3) for d in (0, 1)
}
"""TX: X green targets; D: one distractor block of another colour. T3 needs a longer limit (MAGICAL.md)."""


def task_description(n_targets: int, n_distractors: int) -> str:
    """The language instruction LeRobot stores with each frame and hands to language-conditioned policies."""
    blocks = "the green block" if n_targets == 1 else "every green block"
    return f"push {blocks} into the green region" + (
        ", leaving the other blocks out" if n_distractors else ""
    )


def register_tasks() -> None:
    register(NAMESPACE, "point_lerobot.envs.magical.env:MatchRegionEnv", TASKS)
