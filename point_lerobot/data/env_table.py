"""The envs the collectors know: how to build each, its scripted expert, its keyboard mapping.

A new env (``point_arm``) is one more entry in `ENVS`; the collectors take the name from `--env`.
"""

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym

from point_lerobot.data.errors import DataError
from point_lerobot.data.schema import Schema
from point_lerobot.envs.expert_rollout import Expert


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
    robot_type: str
    state_names: tuple[str, ...]
    toggle_keys: frozenset[str] = frozenset()
    """Keys that flip on a press instead of acting while held (they stay in the held set until pressed
    again)."""
    keys_line: str = "arrows drive/turn  space grip"
    """The drive keys in short, for the window's status line."""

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


def _magical_tasks() -> tuple[str, ...]:
    from point_lerobot.envs.magical.tasks import TASKS

    return tuple(TASKS)


def _arm_env(task: str, image_size: int, view: str) -> gym.Env:
    from point_lerobot.envs.arm.tasks import NAMESPACE, TASKS

    if task not in TASKS:
        raise DataError(f"unknown task {task!r} for --env point_arm; known tasks: {', '.join(TASKS)}")
    if view != "allo":
        raise DataError(
            f"--view does not apply to --env point_arm: it always records its two cameras. Got {view!r}."
        )
    try:
        return gym.make(f"{NAMESPACE}/{task}", image_size=image_size)
    except ValueError as e:
        raise DataError(str(e)) from None


def _arm_expert(env: gym.Env) -> Expert:
    from point_lerobot.envs.arm.expert import PickPlaceExpert

    return PickPlaceExpert(env)


ARM_KEYS = {"d": "x+", "a": "x-", "w": "y+", "s": "y-", "e": "z+", "q": "z-"}
"""W/S move away from / towards the workspace camera (y), A/D left / right (x), Q/E down / up (z)."""


def _arm_action(held: frozenset[str]) -> int:
    """The first held drive key's move; with none held, the gripper command (space toggles it), which
    repeats harmlessly once the fingers are fully open or closed on something."""
    from point_lerobot.envs.arm.physics import ACTION_NAMES, CLOSE, OPEN

    for key, name in ARM_KEYS.items():
        if key in held:
            return ACTION_NAMES.index(name)
    return CLOSE if "space" in held else OPEN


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
        robot_type="magical_robot",
        state_names=("x", "y", "cos_heading", "sin_heading"),
    ),
    "point_arm": EnvEntry(
        name="point_arm",
        tasks=("PickPlace-v0",),
        make_env=_arm_env,
        make_expert=_arm_expert,
        drive_keys={
            "w": "gripper +y (away from the workspace camera)",
            "s": "gripper -y",
            "a": "gripper -x (left)",
            "d": "gripper +x (right)",
            "q": "gripper down",
            "e": "gripper up",
            "space": "toggle the gripper: close / open (releases the cube)",
        },
        action_from_keys=_arm_action,
        robot_type="point_arm",
        state_names=("z", "opening"),
        toggle_keys=frozenset({"space"}),
        keys_line="W/S A/D move y/x  Q/E down/up  space toggle grip",
    ),
}


def get_env(name: str) -> EnvEntry:
    if name not in ENVS:
        raise DataError(f"unknown --env {name!r}; known envs: {', '.join(ENVS)}")
    return ENVS[name]
