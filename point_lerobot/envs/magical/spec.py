"""MatchRegion as the rest of the project sees it (see `point_lerobot.envs.world`)."""

import gymnasium as gym

from point_lerobot.envs.expert_rollout import Expert
from point_lerobot.envs.magical.env import VIEWS
from point_lerobot.envs.magical.physics import N_ACTIONS, encode_action
from point_lerobot.envs.magical.tasks import NAMESPACE, TASKS
from point_lerobot.envs.world import Keyboard, WorldSpec


def _cameras(view: str) -> tuple[str, ...] | None:
    return ("allo", "ego") if view == "both" else None


def _expert(env: gym.Env) -> Expert:
    from point_lerobot.envs.magical.expert import MatchRegionExpert

    return MatchRegionExpert(env)


def _action(held: frozenset[str]) -> int:
    move = 1 if "up" in held and "down" not in held else 2 if "down" in held and "up" not in held else 0
    turn = 1 if "left" in held and "right" not in held else 2 if "right" in held and "left" not in held else 0
    return encode_action(move, turn, "space" in held)


SPEC = WorldSpec(
    name="magical",
    label="MatchRegion task",
    namespace=NAMESPACE,
    tasks=TASKS,
    robot_type="magical_robot",
    n_actions=N_ACTIONS,
    state_names=("x", "y", "cos_heading", "sin_heading"),
    views=VIEWS,
    cameras=_cameras,
    make_expert=_expert,
    keyboard=Keyboard(
        drive_keys={
            "up": "drive forward",
            "down": "drive backward",
            "left": "turn left",
            "right": "turn right",
            "space": "close the gripper (while held)",
        },
        action=_action,
        line="arrows drive/turn  space grip",
    ),
)
