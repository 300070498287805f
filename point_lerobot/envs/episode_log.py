"""Per-episode metrics that LeRobot's eval loop does not keep (`progress`, the final `score`, the seed),
appended as JSON lines while `lerobot-eval` runs, so analyses need no second rollout."""

import json
import os
from pathlib import Path

import gymnasium as gym

FIELDS = ("score", "is_success", "progress", "n_distractors_in", "magical_score")


class EpisodeLog(gym.Wrapper):
    """Appends one JSON line per finished seeded episode: task, seed, steps and the final info's metrics.

    Only episodes started with an explicit seed are logged, as LeRobot counts them: the episodes a vector
    env autoresets into while the rest of its batch finishes are not part of the evaluation.
    """

    def __init__(self, env: gym.Env, path: str | Path, task: str):
        super().__init__(env)
        self.path, self.task = Path(path), task
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._seed: int | None = None
        self._steps = 0
        self._open = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._seed, self._steps, self._open = seed, 0, seed is not None
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        if (terminated or truncated) and self._open:
            record = {"task": self.task, "seed": self._seed, "steps": self._steps}
            record |= {k: _plain(info[k]) for k in FIELDS if k in info}
            line = json.dumps(record) + "\n"
            # One write per line with O_APPEND: the workers of an AsyncVectorEnv never interleave lines.
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, line.encode())
            finally:
                os.close(fd)
            self._open = False
        return obs, reward, terminated, truncated, info


def _plain(value):
    return value.item() if hasattr(value, "item") else value


def read_episode_log(path: str | Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
