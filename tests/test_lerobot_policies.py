"""LeRobot's own continuous-action policies on this project's data, as a user runs them: a one-hot
dataset from `collect.scripted --action-encoding onehot`, `lerobot-train --policy.type=act|diffusion`,
then `lerobot-eval` in our envs (which play a vector's argmax); and `lerobot-dataset-viz` on our datasets.
All slow: each trains a real model through LeRobot's scripts."""

import json
from pathlib import Path

import pytest
from test_policy_train import run_cli

from collect._cli import run
from collect.scripted import main as scripted_main

pytestmark = pytest.mark.slow

SMALL_ACT = ["--policy.chunk_size=8", "--policy.n_action_steps=8", "--policy.dim_model=64"]
SMALL_ACT += ["--policy.dim_feedforward=128", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1"]
SMALL_DIFFUSION = ["--policy.crop_shape=[56,56]", "--policy.horizon=8", "--policy.n_action_steps=4"]
SMALL_DIFFUSION += ["--policy.num_inference_steps=4", "--policy.down_dims=[32,64]"]


@pytest.fixture(scope="module")
def onehot_datasets(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("onehot")
    roots = {"magical": base / "mr_t1", "point_arm": base / "arm"}
    tasks = {"magical": "MR-T1-v0", "point_arm": "PickPlace-v0"}
    for env, root in roots.items():
        argv = ["--env", env, "--task", tasks[env], "--episodes", "3", "--root", str(root)]
        assert run(scripted_main, [*argv, "--workers", "1", "--action-encoding", "onehot"]) == 0
    return roots


def train_and_eval(policy: str, root: Path, env: str, task: str, extra: list[str], out: Path) -> dict:
    train = run_cli(
        "lerobot-train",
        [
            f"--policy.type={policy}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.pretrained_backbone_weights=null",  # LeRobot's default downloads ImageNet weights
            f"--dataset.repo_id=local/{root.name}",
            f"--dataset.root={root}",
            "--steps=2",
            "--batch_size=4",
            "--num_workers=0",
            "--save_freq=2",
            "--wandb.enable=false",
            f"--output_dir={out / 'train'}",
            *extra,
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    model = out / "train" / "checkpoints" / "last" / "pretrained_model"
    evaluation = run_cli(
        "lerobot-eval",
        [
            f"--policy.path={model}",
            f"--env.type={env}",
            f"--env.task={task}",
            "--env.action_encoding=onehot",  # LeRobot's eval sizes the policy's action output from the env
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            "--policy.device=cpu",
            f"--output_dir={out / 'eval'}",
        ],
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    assert "Traceback" not in train.stderr + evaluation.stderr
    return json.loads((out / "eval" / "eval_info.json").read_text())["overall"]


@pytest.mark.parametrize(("env", "task"), [("magical", "MR-T1-v0"), ("point_arm", "PickPlace-v0")])
def test_act_trains_on_a_onehot_dataset_and_is_evaluated_in_our_env(onehot_datasets, tmp_path, env, task):
    overall = train_and_eval("act", onehot_datasets[env], env, task, SMALL_ACT, tmp_path)
    assert overall["n_episodes"] == 2 and 0.0 <= overall["avg_sum_reward"] <= 1.0


def test_diffusion_trains_on_a_onehot_dataset_and_is_evaluated_in_our_env(onehot_datasets, tmp_path):
    pytest.importorskip("diffusers", reason="LeRobot's diffusion policy needs the `diffusion` extra")
    overall = train_and_eval(
        "diffusion", onehot_datasets["magical"], "magical", "MR-T1-v0", SMALL_DIFFUSION, tmp_path
    )
    assert overall["n_episodes"] == 2


def test_lerobot_dataset_viz_writes_an_rrd_of_our_episode(scripted_run, tmp_path):
    pytest.importorskip("rerun", reason="lerobot-dataset-viz needs the `viz` extra")
    viz = run_cli(
        "lerobot-dataset-viz",
        ["--repo-id", "local/test", "--root", str(scripted_run["root"]), "--episode-index", "0"]
        + ["--save", "1", "--output-dir", str(tmp_path), "--num-workers", "0"],
    )
    assert viz.returncode == 0, viz.stderr[-3000:]
    rrd = tmp_path / "local_test_episode_0.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000
