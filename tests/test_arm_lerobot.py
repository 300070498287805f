"""The arm through the project's collectors and LeRobot's factory, observation preprocessing, train and
eval loops, as a user runs it (the train/eval round trip is slow)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pygame
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.envs.configs import EnvConfig
from lerobot.envs.factory import make_env
from lerobot.envs.utils import env_to_policy_features, preprocess_observation

from collect._cli import run
from collect.scripted import main as scripted_main
from point_lerobot.collectors import world as collector_world
from point_lerobot.collectors.teleop import Teleop, TeleopConfig
from point_lerobot.data.convert import convert_logs
from point_lerobot.data.errors import DataError
from point_lerobot.data.schema import EXECUTED_ACTION
from point_lerobot.envs.arm.physics import CLOSE, OPEN, X_PLUS, Y_MINUS, Z_MINUS
from point_lerobot.envs.lerobot import PointArmEnv
from point_lerobot.envs.worlds import get_world

TASK = "PickPlace-v0"
IMAGE_KEYS = {"observation.images.workspace", "observation.images.gripper"}


def run_cli(name: str, args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    env.setdefault("OMP_NUM_THREADS", "2")  # unset, OpenMP's spinning workers crawl on busy cores
    exe = Path(sys.executable).with_name(name)
    return subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def arm_run(tmp_path_factory):
    """3 successful expert episodes of the arm, 2 workers, PNG storage, MCAP logs."""
    base = tmp_path_factory.mktemp("arm")
    root, logs = base / "ds", base / "logs"
    argv = ["--env", "point_arm", "--task", TASK, "--episodes", "3", "--root", str(root), "--mcap", str(logs)]
    assert run(scripted_main, argv) == 0
    return {"root": root, "logs": logs}


def test_registered_as_point_arm():
    assert EnvConfig.get_choice_class("point_arm") is PointArmEnv


def test_make_env_preprocess_and_step_with_a_batch_of_actions():
    cfg = PointArmEnv(task=TASK)
    vec = make_env(cfg, n_envs=2)[TASK][0]
    obs, _ = vec.reset(seed=[1000, 1001])
    batch = preprocess_observation(obs)
    assert set(batch) == IMAGE_KEYS | {"observation.state"}
    for key in IMAGE_KEYS:
        assert batch[key].shape == (2, 3, 64, 64) and 0.0 <= batch[key].min() and batch[key].max() <= 1.0
    assert batch["observation.state"].shape == (2, 2)
    obs, reward, terminated, truncated, info = vec.step(np.array([[3.0], [7.0]], dtype=np.float32))
    assert reward.shape == (2,) and info["score"].shape == (2,) and info["n_distractors"].tolist() == [1, 1]
    assert vec.call("_max_episode_steps") == (150, 150)
    assert set(env_to_policy_features(cfg)) == IMAGE_KEYS | {"observation.state", "action"}


@pytest.mark.parametrize("n", [0, 3])
def test_n_distractors_override_reaches_the_env(n):
    vec = make_env(PointArmEnv(task=TASK, n_distractors=n), n_envs=1)[TASK][0]
    vec.reset(seed=0)
    assert len(vec.envs[0].unwrapped.layout.items) == 1 + n


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "Stack-v0"}, "unknown arm task 'Stack-v0'"),
        ({"n_distractors": 4}, "`n_distractors` must be in"),
    ],
)
def test_bad_config_raises_one_clear_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PointArmEnv(**kwargs)


def test_scripted_collector_writes_both_cameras_and_the_gripper_state(arm_run, tmp_path):
    ds = LeRobotDataset("local/ds", root=arm_run["root"], video_backend="pyav")
    assert ds.meta.total_episodes == 3 and ds.fps == 10 and ds.meta.robot_type == "point_arm"
    item = ds[0]
    assert all(item[k].shape == (3, 64, 64) for k in IMAGE_KEYS) and item["observation.state"].shape == (2,)
    assert ds.features["observation.state"]["names"] == ["z", "opening"] and "red cube" in item["task"]
    rebuilt = convert_logs(sorted(arm_run["logs"].glob("*.mcap")), tmp_path / "rebuilt", "local/rebuilt")
    assert rebuilt.episodes == 3 and rebuilt.frames == ds.meta.total_frames


def test_the_collectors_refuse_a_view_for_the_arm():
    with pytest.raises(DataError, match="--env point_arm: `view` does not apply"):
        collector_world.make_env(get_world("point_arm"), TASK, 64, "ego")


def post(kind: int, key: int) -> None:
    pygame.event.post(pygame.event.Event(kind, key=key, mod=0, unicode="", scancode=0))


def test_keyboard_moves_while_held_and_space_toggles_the_gripper(tmp_path):
    script = {
        0: [(pygame.KEYDOWN, pygame.K_d)],
        2: [(pygame.KEYUP, pygame.K_d), (pygame.KEYDOWN, pygame.K_q), (pygame.KEYDOWN, pygame.K_s)],
        3: [(pygame.KEYUP, pygame.K_q), (pygame.KEYUP, pygame.K_s), (pygame.KEYDOWN, pygame.K_SPACE)],
        4: [(pygame.KEYUP, pygame.K_SPACE)],
        6: [(pygame.KEYDOWN, pygame.K_SPACE)],
        7: [(pygame.KEYUP, pygame.K_SPACE), (pygame.KEYDOWN, pygame.K_RETURN)],
        8: [(pygame.KEYDOWN, pygame.K_ESCAPE)],
    }
    root = tmp_path / "ds"
    teleop = Teleop(TeleopConfig(get_world("point_arm"), TASK, root, "local/k", mcap=None))
    assert teleop.run(lambda tick: [post(kind, key) for kind, key in script.get(tick, [])]) == 1
    ds = LeRobotDataset("local/k", root=root, video_backend="pyav")
    actions = np.asarray(ds.hf_dataset.with_format("numpy")[EXECUTED_ACTION]).reshape(-1).tolist()
    # d twice; q and s held together: s wins (key order d a w s e q); space closes until pressed again
    assert actions == [X_PLUS, X_PLUS, Y_MINUS, CLOSE, CLOSE, CLOSE, OPEN]
    assert Z_MINUS not in actions


@pytest.mark.slow
def test_two_camera_point_bc_trains_with_lerobot_train_and_evaluates_with_lerobot_eval(arm_run, tmp_path):
    out = tmp_path / "train"
    train = run_cli(
        "lerobot-train",
        [
            "--policy.type=point_bc",
            "--policy.n_actions=8",
            "--policy.point_cameras=[workspace]",
            "--dataset.repo_id=local/ds",
            f"--dataset.root={arm_run['root']}",
            "--steps=10",
            "--batch_size=8",
            "--policy.device=cpu",
            "--num_workers=0",
            "--log_freq=5",
            "--save_freq=10",
            "--policy.point_warmup_steps=4",
            "--policy.target_update_period=4",
            f"--output_dir={out}",
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    assert "disc_acc" in train.stdout + train.stderr
    model = out / "checkpoints" / "last" / "pretrained_model"
    config = json.loads((model / "config.json").read_text())
    assert set(config["input_features"]) == IMAGE_KEYS | {"observation.state"}
    evaluation = run_cli(
        "lerobot-eval",
        [
            f"--policy.path={model}",
            "--env.type=point_arm",
            f"--env.task={TASK}",
            "--env.n_distractors=2",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1 and 0.0 <= info["overall"]["pc_success"] <= 100.0
