"""Evaluate on a chosen list of layouts (say, a dataset's training layouts) through lerobot-eval, which
can only seed episode i with 1000 + i: the wrapper turns that seed into the i-th seed of the list."""

import json
from pathlib import Path

import gymnasium as gym

from point_lerobot.seeds import LEROBOT_EVAL_SEED as EVAL_SEED


def read_seeds(path: str | Path) -> list[int]:
    seeds = json.loads(Path(path).read_text())
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) for s in seeds):
        raise ValueError(f"`layout_seeds` must name a JSON file holding a non-empty list of ints: {path}")
    return seeds


class LayoutSeeds(gym.Wrapper):
    """reset(seed=1000 + i) draws the layout of `seeds[i]`; a reset without a seed is left alone."""

    def __init__(self, env: gym.Env, seeds: list[int]):
        super().__init__(env)
        self.seeds = seeds

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            i = seed - EVAL_SEED
            if not 0 <= i < len(self.seeds):
                raise ValueError(
                    f"seed {seed} has no layout: `layout_seeds` holds {len(self.seeds)} layouts for seeds "
                    f"{EVAL_SEED}-{EVAL_SEED + len(self.seeds) - 1} (keep --seed=1000, --eval.n_episodes <= "
                    f"{len(self.seeds)})"
                )
            seed = self.seeds[i]
        return self.env.reset(seed=seed, options=options)
