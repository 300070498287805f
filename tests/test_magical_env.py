"""Behaviour of the MatchRegion envs that datasets, policies and evaluation rely on."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import point_lerobot  # noqa: F401
from point_lerobot.envs.magical import TASKS
from point_lerobot.envs.magical.env import MatchRegionEnv
from point_lerobot.envs.magical.geom import polygon_overlaps_rect, rotate
from point_lerobot.envs.magical.layout import BlockSpec, Layout, sample_layout
from point_lerobot.envs.magical.physics import encode_action

IDS = [f"gym_magical/{t}" for t in TASKS]
FORWARD = encode_action(1, 0, False)


def test_every_id_passes_the_gymnasium_checker():
    for gym_id in IDS:
        env = gym.make(gym_id)
        check_env(env.unwrapped, skip_render_check=False)
        assert env.spec.max_episode_steps == (200 if "T3" in gym_id else 120)


@pytest.mark.parametrize("gym_id", IDS)
def test_task_has_its_block_counts(gym_id):
    spec = TASKS[gym_id.split("/")[1]]
    env = gym.make(gym_id)
    env.reset(seed=3)
    layout = env.unwrapped.layout
    assert len(layout.target_ids) == spec.n_targets
    assert len(layout.blocks) - len(layout.target_ids) == spec.n_distractors
    distractors = [b for i, b in enumerate(layout.blocks) if i not in layout.target_ids]
    assert {b.colour for b in distractors} <= {"blue", "red", "yellow"}


def test_same_seed_gives_the_same_frames_and_trajectory():
    def rollout(seed):
        env = gym.make("gym_magical/MR-T2D-v0", view="both")
        obs, _ = env.reset(seed=seed)
        frames = [obs["pixels"]["allo"], obs["pixels"]["ego"]]
        actions = np.random.default_rng(0).integers(18, size=60)
        for a in actions:
            obs, *_ = env.step(int(a))
            frames.append(obs["agent_pos"].copy())
        return frames

    a, b, c = rollout(7), rollout(7), rollout(8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_nothing_overlaps_and_nothing_starts_in_the_goal_over_1000_resets():
    env = MatchRegionEnv(n_targets=3, n_distractors=1, image_size=16)
    for seed in range(1000):
        env.reset(seed=seed)
        world = env.unwrapped.world
        robot = [world.robot.body, *world.robot.fingers]
        for body in [*robot, *(b.body for b in world.blocks)]:
            for shape in body.shapes:
                shape.cache_bb()
                hits = [h.shape.body for h in world.space.shape_query(shape)]
                # The fingers touch the robot's own body by construction (they share a filter group).
                others = [b for b in hits if b is not body and not (body in robot and b in robot)]
                assert not others, f"seed {seed}: a shape of {body} overlaps {others}"
        goal = env.unwrapped.layout.goal
        for block in env.unwrapped.world.blocks:
            pos, angle = np.array(block.body.position), block.body.angle
            for part in block.parts:
                assert not polygon_overlaps_rect(rotate(part, angle) + pos, goal), f"seed {seed} in goal"
        assert env.unwrapped._info["progress"] == 0.0


GOAL = (-0.3, -0.3, 0.3, 0.3)


def _layout(*blocks: BlockSpec) -> Layout:
    return Layout(goal=GOAL, robot=(-0.7, -0.7, 0.0), blocks=blocks)


@pytest.mark.parametrize(
    ("block", "inside"),
    [
        (BlockSpec("square", "green", 0.0, 0.0, 0.3), True),
        (BlockSpec("star", "green", 0.25, 0.0, 0.0), True),  # centre in, tips past the edge still overlap
        (BlockSpec("pentagon", "green", 0.35, 0.0, 0.0), False),  # straddles the edge, centre outside
        (BlockSpec("circle", "green", 0.6, 0.6, 0.0), False),
    ],
)
def test_score_in_constructed_states(block, inside):
    env = MatchRegionEnv()
    _, info = env.reset(options={"layout": _layout(block, BlockSpec("square", "blue", 0.7, 0.0, 0.0))})
    assert info["score"] == float(inside)
    assert info["is_success"] is inside
    assert info["progress"] == (1.0 if inside else 0.0)


def test_distractor_in_goal_is_counted_and_penalised_separately():
    env = MatchRegionEnv()
    layout = _layout(BlockSpec("square", "green", 0.0, 0.1, 0.0), BlockSpec("circle", "red", 0.0, -0.15, 0.0))
    _, info = env.reset(options={"layout": layout})
    assert info["score"] == 1.0 and info["n_distractors_in"] == 1
    assert info["magical_score"] == pytest.approx(0.5)


def test_pushing_a_target_in_rewards_the_score_change_and_terminates():
    # The robot faces +y below a block that sits just below the goal.
    block = BlockSpec("square", "green", 0.0, -0.48, 0.0)
    layout = Layout(goal=GOAL, robot=(0.0, -0.85, 0.0), blocks=(block,))
    env = gym.make("gym_magical/MR-T1-v0")
    env.reset(options={"layout": layout})
    rewards, progress = [], []
    for _ in range(30):
        _, reward, terminated, truncated, info = env.step(FORWARD)
        rewards.append(reward)
        progress.append(info["progress"])
        if terminated:
            break
    assert terminated and not truncated and info["is_success"]
    assert sum(rewards) == 1.0 and rewards[-1] == 1.0
    assert all(0.0 <= p <= 1.0 for p in progress) and progress[-1] == 1.0 and progress[3] > 0.0


def test_episode_truncates_at_the_step_limit():
    env = gym.make("gym_magical/MR-T1-v0")
    env.reset(seed=0)
    for step in range(1, 121):
        _, _, terminated, truncated, _ = env.step(0)
        assert not terminated
        assert truncated == (step == 120)


@pytest.mark.parametrize("action", [4, np.int64(4), np.array(4), np.array([4.0], dtype=np.float32)])
def test_action_forms_are_equivalent(action):
    env = MatchRegionEnv()
    env.reset(seed=1)
    expected = MatchRegionEnv()
    expected.reset(seed=1)
    obs, *_ = env.step(action)
    ref, *_ = expected.step(4)
    assert np.array_equal(obs["agent_pos"], ref["agent_pos"])


def test_observations_match_the_contract():
    env = MatchRegionEnv(image_size=96, view="both")
    obs, _ = env.reset(seed=5)
    assert set(obs["pixels"]) == {"allo", "ego"}
    assert obs["pixels"]["ego"].shape == (96, 96, 3) and obs["pixels"]["ego"].dtype == np.uint8
    x, y, c, s = obs["agent_pos"]
    body = env.world.robot.body
    assert (x, y) == pytest.approx(tuple(body.position), abs=1e-6)
    assert (c, s) == pytest.approx((math.cos(body.angle), math.sin(body.angle)), abs=1e-6)
    assert env.render().shape == (256, 256, 3)


def test_camera_shows_every_block_the_goal_and_the_heading_at_64px():
    layout = sample_layout(np.random.default_rng(0), 2, 1)
    env = MatchRegionEnv()
    obs, _ = env.reset(options={"layout": layout})
    img = obs["pixels"].astype(int)

    def pixel(x, y):
        return img[int((1.02 - y) / 2.04 * 64), int((x + 1.02) / 2.04 * 64)]

    for block in layout.blocks:
        assert np.abs(pixel(block.x, block.y) - [255, 255, 255]).sum() > 60, block
    gx0, gy0, gx1, gy1 = layout.goal
    assert tuple(pixel((gx0 + gx1) / 2, (gy0 + gy1) / 2)) == (224, 231, 191)
    # Turning the robot by 180 degrees changes the frame around it: the heading is visible.
    flipped = Layout(layout.goal, (*layout.robot[:2], layout.robot[2] + math.pi), layout.blocks)
    other, _ = env.reset(options={"layout": flipped})
    assert np.abs(other["pixels"].astype(int) - img).sum() > 2000


def test_physics_stays_in_the_arena_without_nan_over_10000_random_steps():
    env = gym.make("gym_magical/MR-T3D-v0", image_size=16)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    world = env.unwrapped.world
    actions = np.repeat(rng.integers(18, size=2000), rng.integers(1, 9, size=2000))[:10_000]
    for action in actions:
        # Random actions held for a few frames, so the robot travels and shoves blocks into walls.
        _, _, terminated, truncated, _ = env.step(int(action))
        world = env.unwrapped.world
        for body in [world.robot.body, *world.robot.fingers, *(b.body for b in world.blocks)]:
            x, y = body.position
            assert math.isfinite(x) and math.isfinite(y) and math.isfinite(body.angle)
            assert -1.0 <= x <= 1.0 and -1.0 <= y <= 1.0
        if terminated or truncated:
            env.reset()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_distractors": 5}, "`n_distractors` must be an integer in \\[0, 4\\]. Got 5"),
        ({"n_distractors": -1}, "`n_distractors`"),
        ({"image_size": 0}, "`image_size` must be an integer >= 16"),
        ({"view": "top"}, "`view` must be one of"),
    ],
)
def test_bad_construction_arguments_raise_one_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("gym_magical/MR-T1-v0", **kwargs)


def test_unknown_task_raises_a_clear_error():
    with pytest.raises(gym.error.Error, match="MR-T9"):
        gym.make("gym_magical/MR-T9-v0")


def test_a_vector_of_action_scores_plays_its_argmax():
    """How LeRobot's continuous-action policies (ACT, diffusion) drive the env: one score per action."""
    played, ids = MatchRegionEnv(), MatchRegionEnv()
    played.reset(seed=3), ids.reset(seed=3)
    for action in (12, 4, 4, 9):
        scores = np.full(18, -0.3, dtype=np.float32)
        scores[action] = 0.8
        a, b = played.step(scores), ids.step(action)
        np.testing.assert_array_equal(a[0]["pixels"], b[0]["pixels"])
    with pytest.raises(ValueError, match="action scores must be finite"):
        played.step(np.full(18, np.nan))


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (18, r"action must be an integer in \[0, 17\], got 18"),
        (-1, "got -1"),
        (float("nan"), "action must be finite, got nan"),
        (np.array([2.5]), "got 2.5"),
        (np.array([1, 2]), "single integer id or a vector of"),
    ],
)
def test_bad_actions_raise_one_clear_error(action, message):
    env = MatchRegionEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)
