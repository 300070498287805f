"""What the rest of the project needs to know about a world, in one record: the LeRobot env configs, the
collectors, the keyboard window and the analysis tools all read it instead of keeping their own copies."""

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from point_lerobot.envs.expert_rollout import Expert

DEFAULT_VIEW = "allo"


@dataclass(frozen=True)
class Keyboard:
    """How a person drives the world from a keyboard (pygame key names)."""

    drive_keys: dict[str, str]
    """Key -> what holding it does (for --help and the window)."""
    action: Callable[[frozenset[str]], int]
    """The set of held keys -> the action id."""
    line: str
    """The drive keys in short, for the window's key line."""
    toggle_keys: frozenset[str] = frozenset()
    """Keys that flip on a press instead of acting while held."""
    grip_key: str = "space"
    """Held (or toggled on), the gripper is closed: the window shows its state from it."""


@dataclass(frozen=True)
class WorldSpec:
    name: str
    """`--env NAME` of the collectors and `--env.type=NAME` of LeRobot."""
    label: str
    """How messages call its tasks ("MatchRegion task")."""
    namespace: str
    tasks: Mapping[str, Any]
    """Task name -> its spec dataclass (the env's constructor arguments and its step limit)."""
    robot_type: str
    n_actions: int
    """The size of the Discrete action space."""
    state_names: tuple[str, ...]
    """`agent_pos`, entry by entry (LeRobot's `names` of `observation.state`)."""
    views: tuple[str, ...]
    """The `view` values the world accepts; empty when its cameras are fixed."""
    cameras: Callable[[str], tuple[str, ...] | None]
    """view -> the camera names of a dict `pixels`, or None for a single image."""
    make_expert: Callable[[gym.Env], Expert]
    keyboard: Keyboard

    @property
    def state_dim(self) -> int:
        return len(self.state_names)

    def check_task(self, task: str) -> Any:
        if task not in self.tasks:
            raise ValueError(f"unknown {self.label} {task!r}; known tasks: {', '.join(self.tasks)}")
        return self.tasks[task]

    def check_view(self, view: str) -> None:
        if self.views and view not in self.views:
            raise ValueError(f"`view` must be one of {list(self.views)}. Got {view!r}.")
        if not self.views and view != DEFAULT_VIEW:
            cameras = " and ".join(self.cameras(view) or ())
            raise ValueError(f"`view` does not apply to {self.name}: it always has its cameras {cameras}.")

    def make_env(self, task: str, image_size: int = 64, view: str = DEFAULT_VIEW, **kwargs: Any) -> gym.Env:
        """The registered gym env; a bad task, view or image size raises ValueError before it is built."""
        self.check_task(task)
        self.check_view(view)
        if self.views:
            kwargs["view"] = view
        return gym.make(f"{self.namespace}/{task}", image_size=image_size, **kwargs)
