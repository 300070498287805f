"""What every world of the project does on a step: parse a discrete action the way LeRobot hands it over,
advance the physics one frame, and reward the change of the score that ends the episode at success."""

import math
from typing import Any

import gymnasium as gym
import numpy as np


def parse_action(action: Any, n_actions: int) -> int:
    """Accepts an int, a 0-d array or a (1,) float array (LeRobot's vector env hands floats), or a vector
    of `n_actions` scores, one per action (a one-hot label, or what ACT or diffusion regress towards it),
    which plays its argmax."""
    a = np.asarray(action)
    if a.size == n_actions and n_actions > 1 and a.ndim >= 1:
        scores = a.reshape(-1).astype(np.float64)
        if not np.isfinite(scores).all():
            raise ValueError(f"action scores must be finite, got {scores.tolist()}")
        return int(np.argmax(scores))
    if a.size != 1:
        raise ValueError(
            f"action must be a single integer id or a vector of {n_actions} action scores, "
            f"got an array of shape {a.shape}"
        )
    value = float(a.reshape(()))
    if not math.isfinite(value):
        raise ValueError(f"action must be finite, got {value}")
    rounded = round(value)
    if abs(value - rounded) > 1e-6 or not 0 <= rounded < n_actions:
        raise ValueError(f"action must be an integer in [0, {n_actions - 1}], got {value:g}")
    return int(rounded)


class ScoredEnv(gym.Env):
    """A subclass sets `self.world` (with `step(action_id)`), `self._scorer` (with `info()`) and
    `self._info` in `reset`, and implements `_observation` and `task_description`.

    LeRobot's eval loop reads `task` and `task_description` from every env (an AsyncVectorEnv worker
    that lacks them shuts down); the description is also the task string stored in datasets.
    """

    @property
    def task(self) -> str:
        return self.spec.id.split("/")[-1] if self.spec is not None else type(self).__name__

    @property
    def task_description(self) -> str:
        raise NotImplementedError

    def step(self, action):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        self.world.step(parse_action(action, self.action_space.n))
        previous = self._info["score"]
        self._info = self._scorer.info()
        reward = self._info["score"] - previous
        return self._observation(), reward, self._info["is_success"], False, dict(self._info)

    def _observation(self) -> dict[str, Any]:
        raise NotImplementedError
