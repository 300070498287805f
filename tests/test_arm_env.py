"""Behaviour of the simulated arm that datasets, policies and evaluation rely on."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import point_lerobot  # noqa: F401
from point_lerobot.envs.arm import TASKS, PickPlaceEnv
from point_lerobot.envs.arm.layout import CLEARANCE, ItemSpec, Layout, rect_distance, sample_layout
from point_lerobot.envs.arm.physics import (
    CLOSE,
    CUBE_SIDE,
    OPEN,
    OPEN_MAX,
    REACH,
    TABLE_HALF,
    X_MINUS,
    X_PLUS,
    Y_PLUS,
    Z_MINUS,
    Z_PLUS,
)
from point_lerobot.envs.arm.style import AREA

GYM_ID = "gym_point_arm/PickPlace-v0"
AREA_RECT = (0.06, -0.04, 0.14, 0.04)
CUBE = ItemSpec("cube", "red", 0.0, 0.0, 0.0, CUBE_SIDE / 2, CUBE_SIDE)


def _layout(*items: ItemSpec, gripper=(0.0, 0.0, 0.10, OPEN_MAX), area=AREA_RECT) -> Layout:
    return Layout(area=area, gripper=gripper, items=(CUBE, *items))


def _run(env, actions):
    info = {}
    for a in actions:
        _, _, terminated, _, info = env.step(a)
        if terminated:
            break
    return info


def test_the_id_passes_the_gymnasium_checker():
    env = gym.make(GYM_ID)
    check_env(env.unwrapped, skip_render_check=False)
    assert env.spec.max_episode_steps == TASKS["PickPlace-v0"].max_episode_steps == 150
    assert env.action_space.n == 8


@pytest.mark.parametrize("n_distractors", [0, 1, 2, 3])
def test_layouts_have_the_cube_and_n_round_distractors(n_distractors):
    env = gym.make(GYM_ID, n_distractors=n_distractors)
    _, info = env.reset(seed=3)
    items = env.unwrapped.layout.items
    assert [i.kind for i in items] == ["cube"] + ["cylinder"] * n_distractors
    assert info["n_distractors"] == n_distractors and {i.colour for i in items[1:]} <= {
        "blue",
        "yellow",
        "purple",
    }


def test_same_seed_gives_the_same_frames_and_trajectory():
    def rollout(seed):
        env = gym.make(GYM_ID, n_distractors=3)
        obs, _ = env.reset(seed=seed)
        frames = [obs["pixels"]["workspace"], obs["pixels"]["gripper"]]
        for a in np.random.default_rng(0).integers(8, size=60):
            obs, *_ = env.step(int(a))
            frames += [obs["agent_pos"].copy(), obs["pixels"]["gripper"]]
        return frames

    a, b, c = rollout(7), rollout(7), rollout(8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_nothing_overlaps_and_the_cube_starts_outside_the_area_over_500_resets():
    env = PickPlaceEnv(n_distractors=3, image_size=16)
    for seed in range(500):
        env.reset(seed=seed)
        world, layout = env.world, env.layout
        for item in world.items:
            item.shape.cache_bb()
            others = {i.shape for i in world.items if i is not item}  # the gripper starts above them all
            hits = [h.shape for h in world.space.shape_query(item.shape) if h.shape in others]
            assert not hits, f"seed {seed}: {item.kind} overlaps {hits}"
            assert rect_distance(item.body.position.x, item.body.position.y, layout.area) > CLEARANCE
            assert max(abs(item.body.position.x), abs(item.body.position.y)) < REACH
        x, y, z, opening = layout.gripper
        assert max(abs(x), abs(y)) <= REACH and z > max(i.top for i in world.items) and opening >= CUBE_SIDE
        assert env._info["progress"] == 0.0 and not env._info["is_success"]


def test_fingers_closed_around_the_cube_near_the_table_grasp_carry_and_release_it():
    env = gym.make(GYM_ID)
    env.reset(options={"layout": _layout()})
    world = env.unwrapped.world
    info = _run(env, [Z_MINUS] * 5 + [CLOSE] * 4)
    assert info["cube_held"] and world.gripper.opening == pytest.approx(CUBE_SIDE)
    _run(env, [Z_PLUS] * 4 + [X_PLUS] * 2)
    cube, gripper = world.cube, world.gripper
    assert cube.z == pytest.approx(gripper.z) and tuple(cube.body.position) == pytest.approx((0.04, 0.0))
    _, reward, terminated, _, info = env.step(OPEN)  # released 8 cm up, outside the area: it falls there
    assert not info["cube_held"] and reward == 0.0 and not terminated
    _run(env, [OPEN] * 2)
    assert cube.state == "table" and cube.z == 0.0 and tuple(cube.body.position) == pytest.approx((0.04, 0.0))


def test_releasing_the_cube_over_the_area_succeeds_and_terminates():
    env = gym.make(GYM_ID)
    env.reset(options={"layout": _layout()})
    rewards = []
    for a in [Z_MINUS] * 5 + [CLOSE] * 4 + [Z_PLUS] * 5 + [X_PLUS] * 5 + [Z_MINUS] * 3 + [OPEN] * 3:
        _, reward, terminated, truncated, info = env.step(a)
        rewards.append(reward)
        if terminated:
            break
    assert terminated and not truncated and info["is_success"] and info["score"] == 1.0
    assert sum(rewards) == 1.0 and info["progress"] == 1.0


def test_holding_the_cube_on_the_table_inside_the_area_is_not_a_success():
    env = gym.make(GYM_ID)
    env.reset(options={"layout": _layout()})
    info = _run(env, [Z_MINUS] * 5 + [CLOSE] * 4 + [Z_PLUS] * 5 + [X_PLUS] * 5 + [Z_MINUS] * 6)
    cube = env.unwrapped.world.cube
    assert info["cube_held"] and cube.z == 0.0 and info["score"] == 0.0 and not info["is_success"]
    assert info["progress"] == 1.0  # the distance is closed; only the release is missing


def test_fingers_above_the_cube_middle_do_not_grasp_it():
    env = gym.make(GYM_ID)
    env.reset(options={"layout": _layout(gripper=(0.0, 0.0, 0.03, OPEN_MAX))})
    info = _run(env, [CLOSE] * 5)
    assert not info["cube_held"] and env.unwrapped.world.gripper.opening == pytest.approx(CUBE_SIDE)


def test_a_lowered_gripper_pushes_objects_and_a_raised_one_passes_over():
    cylinder = ItemSpec("cylinder", "blue", 0.12, 0.1, 0.0, 0.025, 0.05)
    env = gym.make(GYM_ID)
    low = _layout(cylinder, gripper=(0.0, 0.1, 0.0, OPEN_MAX))
    env.reset(options={"layout": low})
    _run(env, [X_PLUS] * 5)
    pushed = env.unwrapped.world.items[1].body.position
    assert pushed.x > 0.16 and abs(pushed.y - 0.1) < 0.02
    env.reset(options={"layout": _layout(cylinder, gripper=(0.0, 0.1, 0.06, OPEN_MAX))})
    _run(env, [X_PLUS] * 5)
    assert tuple(env.unwrapped.world.items[1].body.position) == pytest.approx((0.12, 0.1))


def test_a_finger_stops_on_top_of_an_object_below_it():
    cylinder = ItemSpec("cylinder", "blue", 0.1 + OPEN_MAX / 2, 0.1, 0.0, 0.025, 0.05)
    env = gym.make(GYM_ID)
    obs, _ = env.reset(options={"layout": _layout(cylinder, gripper=(0.1, 0.1, 0.12, OPEN_MAX))})
    _run(env, [Z_MINUS] * 6)
    assert env.unwrapped.world.gripper.z == pytest.approx(0.05)


def test_the_gripper_view_narrows_as_it_descends_and_the_state_is_z_and_opening():
    env = gym.make(GYM_ID, n_distractors=0)
    layout = _layout(gripper=(0.1, 0.0, 0.20, 0.06), area=(0.06, -0.04, 0.14, 0.04))
    obs, _ = env.reset(options={"layout": layout})
    assert obs["agent_pos"] == pytest.approx((0.20, 0.06)) and obs["agent_pos"].dtype == np.float32

    def area_pixels(o):
        return int((np.abs(o["pixels"]["gripper"].astype(int) - AREA).sum(axis=2) < 30).sum())

    high = area_pixels(obs)
    obs = None
    for _ in range(5):
        obs, *_ = env.step(Z_MINUS)
    assert obs["agent_pos"] == pytest.approx((0.10, 0.06))
    assert area_pixels(obs) > 2 * high > 0
    assert obs["pixels"]["workspace"].shape == obs["pixels"]["gripper"].shape == (64, 64, 3)
    assert env.render().shape == (256, 256, 3)


def test_lifting_the_held_cube_shows_in_the_workspace_camera():
    env = gym.make(GYM_ID)
    env.reset(options={"layout": _layout()})
    obs = None
    for a in [Z_MINUS] * 5 + [CLOSE] * 4:
        obs, *_ = env.step(a)
    before = obs["pixels"]["workspace"].astype(int)
    for _ in range(4):
        obs, *_ = env.step(Z_PLUS)
    assert np.abs(obs["pixels"]["workspace"].astype(int) - before).sum() > 1000


def test_episode_truncates_at_the_step_limit():
    env = gym.make(GYM_ID)
    env.reset(seed=0)
    limit = env.spec.max_episode_steps
    for step in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(X_MINUS if step % 2 else Y_PLUS)
        assert not terminated
        assert truncated == (step == limit)


def test_physics_stays_on_the_table_without_nan_over_10000_random_steps():
    env = gym.make(GYM_ID, n_distractors=3, image_size=16)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    actions = np.repeat(rng.integers(8, size=3000), rng.integers(1, 9, size=3000))[:10_000]
    for step, action in enumerate(actions):
        # Random actions held for a few frames, so the gripper travels low and shoves things into the rim;
        # the world is stepped directly (the cameras are tested above), with a new layout every 150 steps.
        world = env.unwrapped.world
        world.step(int(action))
        g = world.gripper
        assert max(abs(g.x), abs(g.y)) <= REACH + 1e-9 and 0.0 <= g.z and 0.0 <= g.opening <= OPEN_MAX
        for item in world.items:
            x, y = item.body.position
            assert math.isfinite(x) and math.isfinite(y) and math.isfinite(item.body.angle) and item.z >= 0.0
            assert max(abs(x), abs(y)) < TABLE_HALF
        if step % 150 == 149:
            env.reset()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_distractors": 4}, "`n_distractors` must be an integer in \\[0, 3\\]. Got 4"),
        ({"n_distractors": -1}, "`n_distractors`"),
        ({"image_size": 8}, "`image_size` must be an integer >= 16"),
        ({"render_mode": "human"}, "`render_mode` must be"),
    ],
)
def test_bad_construction_arguments_raise_one_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PickPlaceEnv(**kwargs)


@pytest.mark.parametrize(
    "action", [X_MINUS, np.int64(X_MINUS), np.array(X_MINUS), np.array([1.0], np.float32)]
)
def test_action_forms_are_equivalent(action):
    env, expected = PickPlaceEnv(), PickPlaceEnv()
    env.reset(seed=1)
    expected.reset(seed=1)
    env.step(action)
    expected.step(X_MINUS)
    assert env.world.gripper.x == expected.world.gripper.x


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (8, r"action must be an integer in \[0, 7\], got 8"),
        (-1, "got -1"),
        (float("nan"), "action must be finite, got nan"),
        (np.array([2.5]), "got 2.5"),
        (np.array([1, 2]), "single integer id or a vector of"),
    ],
)
def test_bad_actions_raise_one_clear_error(action, message):
    env = PickPlaceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_layout_sampling_covers_the_reach():
    rng = np.random.default_rng(0)
    cubes = np.array([(c.x, c.y) for c in (sample_layout(rng, 1).items[0] for _ in range(300))])
    assert cubes.min(axis=0) == pytest.approx((-0.15, -0.15), abs=0.03)
    assert cubes.max(axis=0) == pytest.approx((0.15, 0.15), abs=0.03)
