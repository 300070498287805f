"""The simulated arm as the rest of the project sees it (see `point_lerobot.envs.world`)."""

import gymnasium as gym

from point_lerobot.envs.arm.env import CAMERAS
from point_lerobot.envs.arm.physics import ACTION_NAMES, CLOSE, N_ACTIONS, OPEN
from point_lerobot.envs.arm.tasks import NAMESPACE, TASKS
from point_lerobot.envs.expert_rollout import Expert
from point_lerobot.envs.world import Keyboard, WorldSpec

DRIVE_KEYS = {"d": "x+", "a": "x-", "w": "y+", "s": "y-", "e": "z+", "q": "z-"}
"""W/S move away from / towards the workspace camera (y), A/D left / right (x), Q/E down / up (z)."""


def _expert(env: gym.Env) -> Expert:
    from point_lerobot.envs.arm.expert import PickPlaceExpert

    return PickPlaceExpert(env)


def _action(held: frozenset[str]) -> int:
    """The first held drive key's move; with none held, the gripper command (space toggles it), which
    repeats harmlessly once the fingers are fully open or closed on something."""
    for key, name in DRIVE_KEYS.items():
        if key in held:
            return ACTION_NAMES.index(name)
    return CLOSE if "space" in held else OPEN


SPEC = WorldSpec(
    name="point_arm",
    label="arm task",
    namespace=NAMESPACE,
    tasks=TASKS,
    robot_type="point_arm",
    n_actions=N_ACTIONS,
    state_names=("z", "opening"),
    views=(),
    cameras=lambda _view: CAMERAS,
    make_expert=_expert,
    keyboard=Keyboard(
        drive_keys={
            "w": "gripper +y (away from the workspace camera)",
            "s": "gripper -y",
            "a": "gripper -x (left)",
            "d": "gripper +x (right)",
            "q": "gripper down",
            "e": "gripper up",
            "space": "toggle the gripper: close / open (releases the cube)",
        },
        action=_action,
        line="W/S A/D move y/x  Q/E down/up  space toggle grip",
        toggle_keys=frozenset({"space"}),
    ),
)
