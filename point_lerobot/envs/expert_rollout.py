"""One scripted-expert episode on a seeded layout, as the expert benchmarks and tests of every world run it;
and the interface every scripted expert offers."""

from typing import Protocol

import gymnasium as gym


class Expert(Protocol):
    def reset(self) -> None: ...
    def act(self) -> int: ...


def rollout_expert(env: gym.Env, expert: Expert, seed: int) -> tuple[list[int], dict]:
    """-> (the expert's actions, the final info) of the episode on the layout of `seed`."""
    env.reset(seed=seed)
    expert.reset()
    actions, info, done = [], {}, False
    while not done:
        action = expert.act()
        actions.append(action)
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return actions, info
