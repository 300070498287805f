"""A world as the collectors open it: its spec, its env and its dataset schema, with every bad option
turned into one `DataError` line before anything is recorded."""

import gymnasium as gym

from point_lerobot.data.errors import DataError
from point_lerobot.data.schema import Schema
from point_lerobot.envs.world import WorldSpec
from point_lerobot.envs.worlds import get_world

MAX_IMAGE_SIZE = 512
"""An episode is buffered in memory before it is kept: 200 frames of a 512 px camera are 157 MB, of a
10000 px one 60 GB. The POINT paper uses 64 px, MAGICAL 96."""


def open_world(name: str) -> WorldSpec:
    try:
        return get_world(name)
    except ValueError as e:
        raise DataError(f"--env: {e}") from None


def make_env(world: WorldSpec, task: str, image_size: int, view: str) -> gym.Env:
    if image_size > MAX_IMAGE_SIZE:
        raise DataError(
            f"--image-size must be at most {MAX_IMAGE_SIZE} (an episode's frames are held in memory until it "
            f"is kept; the paper uses 64). Got {image_size}."
        )
    try:
        return world.make_env(task, image_size, view)
    except ValueError as e:
        raise DataError(f"--env {world.name}: {e}") from None


def schema_of(world: WorldSpec, env: gym.Env, view: str, action_encoding: str = "id") -> Schema:
    schema = Schema.from_space(
        env.observation_space, camera=view, state_names=world.state_names, n_actions=int(env.action_space.n)
    )
    return schema.with_action_encoding(action_encoding)
