"""The scripted MatchRegion expert: demos are generated with it, so it must solve, and do so reproducibly."""

import gymnasium as gym
import pytest

import point_lerobot  # noqa: F401
from point_lerobot.envs.expert_rollout import rollout_expert
from point_lerobot.envs.magical.expert import MatchRegionExpert
from point_lerobot.envs.magical.physics import N_ACTIONS

SEEDS = range(500, 520)
MIN_RATES = {"MR-T1-v0": 0.9, "MR-T2D-v0": 0.6}
"""Set below the rates measured on these seeds (1.0 and 0.90; 1.0 and 0.885 over seeds 0..199, with the
physics matched to the original's), so only a broken expert fails."""


@pytest.mark.parametrize("task", list(MIN_RATES))
def test_expert_solves_most_layouts(task):
    env = gym.make(f"gym_magical/{task}", image_size=16)
    expert = MatchRegionExpert(env)
    solved = [rollout_expert(env, expert, seed)[1]["is_success"] for seed in SEEDS]
    assert sum(solved) / len(solved) >= MIN_RATES[task]


def test_actions_are_ints_in_range():
    env = gym.make("gym_magical/MR-T3D-v0", image_size=16)
    actions, _ = rollout_expert(env, MatchRegionExpert(env), seed=7)
    assert all(type(a) is int and 0 <= a < N_ACTIONS for a in actions)


def test_same_seed_gives_the_same_actions():
    env = gym.make("gym_magical/MR-T3D-v0", image_size=16)
    expert = MatchRegionExpert(env)
    first, _ = rollout_expert(env, expert, seed=11)
    rollout_expert(env, expert, seed=12)
    second, _ = rollout_expert(env, expert, seed=11)
    other_env = gym.make("gym_magical/MR-T3D-v0", image_size=16)
    third, _ = rollout_expert(other_env, MatchRegionExpert(other_env), seed=11)
    assert first == second == third
