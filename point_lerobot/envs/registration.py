"""Gym ids generated from a task table: each spec's fields become the env's kwargs, except its step limit,
which gymnasium's TimeLimit (and so LeRobot's eval loop) reads from the registration."""

from dataclasses import asdict
from typing import Any

import gymnasium as gym


def register_tasks(namespace: str, entry_point: str, tasks: dict[str, Any]) -> None:
    """`tasks`: name -> a dataclass with `max_episode_steps` and the env's constructor arguments."""
    for name, spec in tasks.items():
        gym_id = f"{namespace}/{name}"
        if gym_id in gym.registry:
            continue
        kwargs = {k: v for k, v in asdict(spec).items() if k != "max_episode_steps"}
        gym.register(
            id=gym_id, entry_point=entry_point, max_episode_steps=spec.max_episode_steps, kwargs=kwargs
        )
