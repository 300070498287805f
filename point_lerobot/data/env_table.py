"""The envs the collectors know: how to build each, its scripted expert, its keyboard mapping.

A new env (``point_arm``) is one more entry in `ENVS`; the collectors take the name from `--env`.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import gymnasium as gym

from point_lerobot.data.errors import DataError
from point_lerobot.data.schema import Schema


class Expert(Protocol):
    def reset(self) -> None: ...
    def act(self) -> int: ...


@dataclass(frozen=True)
class EnvEntry:
    name: str
    tasks: tuple[str, ...]
    make_env: Callable[[str, int, str], gym.Env]
    """(task, image size, view) -> env; raises DataError on a bad value."""
    make_expert: Callable[[gym.Env], Expert]
    drive_keys: dict[str, str]
    """pygame key name -> what holding it does (for --help and the window)."""
    action_from_keys: Callable[[frozenset[str]], int]
    """The set of held pygame key names -> the action id."""
    task_text: Callable[[str], str]
    """Task id -> the language instruction stored as the dataset's task."""
    robot_type: str
    state_names: tuple[str, ...]

    def schema(self, env: gym.Env, view: str) -> Schema:
        return Schema.from_space(env.observation_space, camera=view, state_names=self.state_names)


def _magical_env(task: str, image_size: int, view: str) -> gym.Env:
    from point_lerobot.envs.magical.tasks import NAMESPACE, TASKS

    if task not in TASKS:
        raise DataError(f"unknown task {task!r} for --env magical; known tasks: {', '.join(TASKS)}")
    try:
        return gym.make(f"{NAMESPACE}/{task}", image_size=image_size, view=view)
    except ValueError as e:
        raise DataError(str(e)) from None


def _magical_expert(env: gym.Env) -> Expert:
    from point_lerobot.envs.magical.expert import MatchRegionExpert

    return MatchRegionExpert(env)


def _magical_action(held: frozenset[str]) -> int:
    from point_lerobot.envs.magical.physics import encode_action

    move = 1 if "up" in held and "down" not in held else 2 if "down" in held and "up" not in held else 0
    turn = 1 if "left" in held and "right" not in held else 2 if "right" in held and "left" not in held else 0
    return encode_action(move, turn, "space" in held)


def _magical_task_text(task: str) -> str:
    from point_lerobot.envs.magical.tasks import TASKS

    spec = TASKS[task]
    text = (
        "push the green block into the green region"
        if spec.n_targets == 1
        else ("push every green block into the green region")
    )
    return text + (", leaving the other blocks out" if spec.n_distractors else "")


def _magical_tasks() -> tuple[str, ...]:
    from point_lerobot.envs.magical.tasks import TASKS

    return tuple(TASKS)


ENVS: dict[str, EnvEntry] = {
    "magical": EnvEntry(
        name="magical",
        tasks=_magical_tasks(),
        make_env=_magical_env,
        make_expert=_magical_expert,
        drive_keys={
            "up": "drive forward",
            "down": "drive backward",
            "left": "turn left",
            "right": "turn right",
            "space": "close the gripper (while held)",
        },
        action_from_keys=_magical_action,
        task_text=_magical_task_text,
        robot_type="magical_robot",
        state_names=("x", "y", "cos_heading", "sin_heading"),
    ),
}


def get_env(name: str) -> EnvEntry:
    if name not in ENVS:
        raise DataError(f"unknown --env {name!r}; known envs: {', '.join(ENVS)}")
    return ENVS[name]
