"""The env as LeRobot's factory, observation preprocessing and eval loop see it."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from lerobot.envs.configs import EnvConfig
from lerobot.envs.factory import make_env
from lerobot.envs.utils import env_to_policy_features, preprocess_observation

from point_lerobot.envs.episode_log import read_episode_log
from point_lerobot.envs.lerobot import MagicalEnv, PointArmEnv


def test_registered_as_magical():
    assert EnvConfig.get_choice_class("magical") is MagicalEnv


@pytest.mark.parametrize(
    ("view", "keys"),
    [("allo", {"observation.image"}), ("both", {"observation.images.allo", "observation.images.ego"})],
)
def test_make_env_preprocess_and_step_with_a_batch_of_actions(view, keys):
    cfg = MagicalEnv(task="MR-T1D-v0", view=view)
    envs = make_env(cfg, n_envs=2)
    vec = envs["MR-T1D-v0"][0]
    obs, _ = vec.reset(seed=[1000, 1001])
    batch = preprocess_observation(obs)
    assert set(batch) == keys | {"observation.state"}
    for key in keys:
        assert batch[key].shape == (2, 3, 64, 64) and 0.0 <= batch[key].min() and batch[key].max() <= 1.0
    assert batch["observation.state"].shape == (2, 4)
    obs, reward, terminated, truncated, info = vec.step(np.array([[3.0], [12.0]], dtype=np.float32))
    assert reward.shape == (2,) and info["score"].shape == (2,)
    assert vec.call("_max_episode_steps") == (120, 120)
    assert set(env_to_policy_features(cfg)) == keys | {"observation.state", "action"}


def test_a_task_list_gives_one_suite_per_task():
    envs = make_env(MagicalEnv(task="MR-T1-v0, MR-T3D-v0"), n_envs=1)
    assert list(envs) == ["MR-T1-v0", "MR-T3D-v0"]
    assert envs["MR-T3D-v0"][0].call("_max_episode_steps") == (200,)


def test_n_distractors_override_reaches_the_env():
    vec = make_env(MagicalEnv(task="MR-T1D-v0", n_distractors=3), n_envs=1)["MR-T1D-v0"][0]
    vec.reset(seed=0)
    layout = vec.envs[0].unwrapped.layout
    assert len(layout.blocks) == 4


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "MR-T9-v0"}, "unknown MatchRegion task 'MR-T9-v0'"),
        ({"view": "side"}, "`view` must be one of"),
        ({"n_distractors": 9}, "`n_distractors` must be in"),
    ],
)
def test_bad_config_raises_one_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MagicalEnv(**kwargs)


def test_lerobot_finds_the_env_and_policy_types_through_the_installed_distribution():
    # A fresh interpreter, as lerobot-eval starts: only LeRobot's own plugin discovery imports us.
    code = (
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "from lerobot.envs.configs import EnvConfig\n"
        "from lerobot.configs.policies import PreTrainedConfig\n"
        "register_third_party_plugins()\n"
        "env, policy = EnvConfig.get_choice_class('magical'), PreTrainedConfig.get_choice_class('point_bc')\n"
        "print(env.__name__, policy.__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["MagicalEnv", "PointBCConfig"]


def test_episode_log_keeps_each_finished_episode_with_its_seed_and_progress(tmp_path):
    log = tmp_path / "episodes.jsonl"
    vec = make_env(MagicalEnv(task="MR-T1-v0", episode_log=str(log)), n_envs=2)["MR-T1-v0"][0]
    vec.reset(seed=[1000, 1001])
    for _ in range(120):
        vec.step(np.zeros((2, 1), dtype=np.float32))
    records = read_episode_log(log)
    assert [(r["task"], r["seed"], r["steps"]) for r in records] == [
        ("MR-T1-v0", 1000, 120),
        ("MR-T1-v0", 1001, 120),
    ]
    assert all(r["score"] == 0.0 and r["progress"] == 0.0 and r["is_success"] is False for r in records)


def test_layout_seeds_replay_chosen_layouts_under_evaluation_seeds(tmp_path):
    seeds_file = tmp_path / "seeds.json"
    seeds_file.write_text(json.dumps([100_000, 101_000]))
    vec = make_env(MagicalEnv(task="MR-T1D-v0", layout_seeds=str(seeds_file)), n_envs=2)["MR-T1D-v0"][0]
    obs, _ = vec.reset(seed=[1000, 1001])
    direct = gym.make("gym_magical/MR-T1D-v0")
    for i, seed in enumerate([100_000, 101_000]):
        expected, _ = direct.reset(seed=seed)
        assert np.array_equal(obs["pixels"][i], expected["pixels"])
    with pytest.raises(ValueError, match="seed 1002 has no layout"):
        vec.reset(seed=[1001, 1002])


@pytest.mark.parametrize(
    ("cfg", "task", "description"),
    [
        (MagicalEnv, "MR-T1D-v0", "push the green block into the green region, leaving the other blocks out"),
        (PointArmEnv, "PickPlace-v0", "pick up the red cube and put it in the green area"),
    ],
)
def test_async_vector_env_answers_lerobots_attribute_checks(cfg, task, description):
    vec = make_env(cfg(task=task), n_envs=2, use_async_envs=True)[task][0]
    try:
        vec.reset(seed=[1000, 1001])
        assert vec.call("task_description") == (description, description)
        assert vec.call("task") == (task, task)
        vec.step(np.zeros((2, 1), dtype=np.float32))
    finally:
        vec.close()


def test_episode_log_skips_the_episodes_a_vector_env_autoresets_into(tmp_path):
    log = tmp_path / "episodes.jsonl"
    vec = make_env(MagicalEnv(task="MR-T1-v0", episode_log=str(log)), n_envs=1)["MR-T1-v0"][0]
    vec.reset(seed=[1000])
    for _ in range(2 * 120):  # the seeded episode, then one the vector env starts on its own
        vec.step(np.zeros((1, 1), dtype=np.float32))
    assert [r["seed"] for r in read_episode_log(log)] == [1000]
