"""The scripted arm expert: demos are generated with it, so it must solve, and do so reproducibly."""

import gymnasium as gym
import pytest

import point_lerobot  # noqa: F401
from point_lerobot.envs.arm.expert import PickPlaceExpert
from point_lerobot.envs.arm.physics import N_ACTIONS
from point_lerobot.envs.expert_rollout import rollout_expert

GYM_ID = "gym_point_arm/PickPlace-v0"
SEEDS = range(500, 520)
MIN_RATE = 0.9
"""Below the rates measured on seeds 0..199 (1.0 for 0-3 distractors), so only a broken expert fails."""


@pytest.mark.parametrize("n_distractors", [0, 3])
def test_expert_solves_most_layouts_well_within_the_step_limit(n_distractors):
    env = gym.make(GYM_ID, n_distractors=n_distractors, image_size=16)
    expert = PickPlaceExpert(env)
    results = [rollout_expert(env, expert, seed) for seed in SEEDS]
    assert sum(info["is_success"] for _, info in results) / len(results) >= MIN_RATE
    assert (
        max(len(actions) for actions, info in results if info["is_success"])
        < 0.75 * env.spec.max_episode_steps
    )


def test_actions_are_ints_in_range_and_use_every_kind_of_move():
    env = gym.make(GYM_ID, n_distractors=2, image_size=16)
    actions = [a for seed in range(5) for a in rollout_expert(env, PickPlaceExpert(env), seed)[0]]
    assert all(type(a) is int and 0 <= a < N_ACTIONS for a in actions)
    assert set(actions) == set(range(N_ACTIONS))


def test_same_seed_gives_the_same_actions():
    env = gym.make(GYM_ID, n_distractors=3, image_size=16)
    expert = PickPlaceExpert(env)
    first, _ = rollout_expert(env, expert, seed=11)
    rollout_expert(env, expert, seed=12)
    second, _ = rollout_expert(env, expert, seed=11)
    other_env = gym.make(GYM_ID, n_distractors=3, image_size=16)
    third, _ = rollout_expert(other_env, PickPlaceExpert(other_env), seed=11)
    assert first == second == third
