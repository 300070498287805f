"""The scripted arm expert: demos are generated with it, so it must solve, and do so reproducibly."""

import gymnasium as gym
import pytest

import point_lerobot  # noqa: F401
from point_lerobot.envs.arm.expert import PickPlaceExpert
from point_lerobot.envs.arm.physics import N_ACTIONS

GYM_ID = "gym_point_arm/PickPlace-v0"
SEEDS = range(500, 520)
MIN_RATE = 0.9
"""Below the rates measured on seeds 0..199 (1.0 for 0-3 distractors), so only a broken expert fails."""


def rollout(env: gym.Env, expert: PickPlaceExpert, seed: int) -> tuple[list[int], bool]:
    env.reset(seed=seed)
    expert.reset()
    actions, info, done = [], {}, False
    while not done:
        action = expert.act()
        actions.append(action)
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    return actions, bool(info["is_success"])


@pytest.mark.parametrize("n_distractors", [0, 3])
def test_expert_solves_most_layouts_well_within_the_step_limit(n_distractors):
    env = gym.make(GYM_ID, n_distractors=n_distractors, image_size=16)
    expert = PickPlaceExpert(env)
    results = [rollout(env, expert, seed) for seed in SEEDS]
    assert sum(solved for _, solved in results) / len(results) >= MIN_RATE
    assert max(len(actions) for actions, solved in results if solved) < 0.75 * env.spec.max_episode_steps


def test_actions_are_ints_in_range_and_use_every_kind_of_move():
    env = gym.make(GYM_ID, n_distractors=2, image_size=16)
    actions = [a for seed in range(5) for a in rollout(env, PickPlaceExpert(env), seed)[0]]
    assert all(type(a) is int and 0 <= a < N_ACTIONS for a in actions)
    assert set(actions) == set(range(N_ACTIONS))


def test_same_seed_gives_the_same_actions():
    env = gym.make(GYM_ID, n_distractors=3, image_size=16)
    expert = PickPlaceExpert(env)
    first, _ = rollout(env, expert, seed=11)
    rollout(env, expert, seed=12)
    second, _ = rollout(env, expert, seed=11)
    other_env = gym.make(GYM_ID, n_distractors=3, image_size=16)
    third, _ = rollout(other_env, PickPlaceExpert(other_env), seed=11)
    assert first == second == third
