"""`point_bc` through LeRobot's own machinery: its factories on a real LeRobotDataset (fast), and the
`lerobot-train` then `lerobot-eval` commands a user runs (slow)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import lerobot_policy_point_bc  # noqa: F401  (registers point_bc, as LeRobot's plugin discovery does)
import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy, make_policy_config, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_STATE
from lerobot_policy_point_bc.regularizers import REGULARIZERS

FEATURES = {
    OBS_IMAGE: {"dtype": "image", "shape": (64, 64, 3), "names": ["height", "width", "channels"]},
    OBS_STATE: {"dtype": "float32", "shape": (4,), "names": None},
    ACTION: {"dtype": "float32", "shape": (1,), "names": None},
}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory) -> Path:
    """Two 12-frame episodes of random 64 px frames; actions are ids 0..17 stored as (1,) float32."""
    root = tmp_path_factory.mktemp("point_bc_train") / "tiny"
    ds = LeRobotDataset.create("local/tiny", fps=10, features=FEATURES, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for _ in range(2):
        for t in range(12):
            ds.add_frame(
                {
                    OBS_IMAGE: rng.integers(0, 256, (64, 64, 3), dtype=np.uint8),
                    OBS_STATE: rng.standard_normal(4).astype(np.float32),
                    ACTION: np.array([17 if t == 0 else rng.integers(0, 18)], dtype=np.float32),
                    "task": "match",
                }
            )
        ds.save_episode()
    ds.finalize()
    return root


# Tiny settings under which every regularizer engages within two or three training steps.
ENGAGED = {"point": {"point_warmup_steps": 0}, "oreo": {"oreo_pretrain_steps": 1, "oreo_masks": 2}}


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_lerobot_factories_build_and_train_point_bc(dataset_root, regularizer):
    ds = LeRobotDataset("local/tiny", root=dataset_root)
    logs = train_two_steps_and_act(ds, regularizer=regularizer, **ENGAGED.get(regularizer, {}))
    assert ("disc_acc" in logs) == (regularizer == "point")


def test_point_bc_trains_on_a_dataset_from_the_scripted_collector(scripted_run):
    """The collector's schema: int64 action ids and extra per-frame columns the policy must ignore."""
    ds = LeRobotDataset("local/test", root=scripted_run["root"], video_backend="pyav")
    assert "disc_acc" in train_two_steps_and_act(ds)


def train_two_steps_and_act(ds: LeRobotDataset, **overrides) -> dict[str, float]:
    """Two training steps and one action through LeRobot's factories; -> the last step's logs."""
    config = make_policy_config("point_bc", device="cpu", **{"point_warmup_steps": 0, **overrides})
    policy = make_policy(config, ds_meta=ds.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=ds.meta.stats)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    loader = torch.utils.data.DataLoader(ds, batch_size=6, shuffle=True)
    policy.train()
    for batch in [next(iter(loader)) for _ in range(2)]:
        loss, logs = policy.forward(preprocessor(batch))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        policy.update()
    assert torch.isfinite(loss)
    frame = {k: v[None] if isinstance(v, torch.Tensor) else v for k, v in ds[0].items()}
    action = postprocessor(policy.select_action(preprocessor(frame)))
    assert action.shape == (1, 1) and 0 <= action.item() < 18
    return logs


def test_lerobot_factories_refuse_a_head_smaller_than_the_dataset(dataset_root):
    ds = LeRobotDataset("local/tiny", root=dataset_root)
    config = make_policy_config("point_bc", device="cpu", n_actions=10)
    with pytest.raises(ValueError, match="`n_actions` must be greater .* largest action 17"):
        make_policy(config, ds_meta=ds.meta)


def test_n_actions_left_unset_is_read_from_the_dataset_and_saved(dataset_root, tmp_path):
    ds = LeRobotDataset("local/tiny", root=dataset_root)
    policy = make_policy(make_policy_config("point_bc", device="cpu"), ds_meta=ds.meta)
    assert policy.config.n_actions == 18 and policy.model.head.out_features == 18  # largest id 17, + 1
    policy.save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["n_actions"] == 18


def run_cli(name: str, args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    # Unset, OpenMP's spinning workers made lerobot-train 20-40x slower per step on 2 busy cores.
    env.setdefault("OMP_NUM_THREADS", str(len(os.sched_getaffinity(0))))
    exe = Path(sys.executable).with_name(name)
    return subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, timeout=600)


def eval_one_episode(model: Path, out: Path) -> dict:
    """`lerobot-eval` of one MR-T1D episode; -> its eval_info.json."""
    evaluation = run_cli(
        "lerobot-eval",
        [
            f"--policy.path={model}",
            "--env.type=magical",
            "--env.task=MR-T1D-v0",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={out}",
        ],
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    return json.loads((out / "eval_info.json").read_text())


@pytest.mark.slow
def test_lerobot_train_then_lerobot_eval(dataset_root, tmp_path):
    out = tmp_path / "train"
    train = run_cli(
        "lerobot-train",
        [
            "--policy.type=point_bc",
            "--dataset.repo_id=local/tiny",
            f"--dataset.root={dataset_root}",
            "--steps=20",
            "--batch_size=8",
            "--policy.device=cpu",
            "--num_workers=0",
            "--log_freq=10",
            "--save_freq=20",
            "--policy.point_warmup_steps=5",
            "--policy.target_update_period=5",
            f"--output_dir={out}",
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    assert "disc_acc" in train.stdout + train.stderr  # the regularizer engaged after the warm-up
    model = out / "checkpoints" / "last" / "pretrained_model"
    assert (model / "model.safetensors").exists()
    assert (out / "checkpoints" / "last" / "training_state" / "optimizer_state.safetensors").exists()

    info = eval_one_episode(model, tmp_path / "eval")
    assert info["overall"]["n_episodes"] == 1 and 0.0 <= info["overall"]["pc_success"] <= 100.0


@pytest.mark.slow
def test_lerobot_train_then_lerobot_eval_with_stacked_frames(dataset_root, tmp_path):
    """`--policy.n_obs_steps=4`: training stacks the held frames, evaluation the policy's own queue."""
    out = tmp_path / "train"
    train = run_cli(
        "lerobot-train",
        [
            "--policy.type=point_bc",
            "--policy.n_obs_steps=4",
            "--dataset.repo_id=local/tiny",
            f"--dataset.root={dataset_root}",
            "--steps=4",
            "--batch_size=8",
            "--policy.device=cpu",
            "--num_workers=0",
            "--log_freq=2",
            "--save_freq=4",
            "--policy.point_warmup_steps=2",
            f"--output_dir={out}",
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    log = train.stdout + train.stderr
    assert "point_bc frame cache: 24 frames held" in log and "disc_acc" in log
    model = out / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((model / "config.json").read_text())["n_obs_steps"] == 4

    info = eval_one_episode(model, tmp_path / "eval")
    assert info["overall"]["n_episodes"] == 1


# The log line a regularizer's own training prints once it has engaged (none: the plain BC loss).
ENGAGED_LOG = {"point": "disc_acc", "oreo": "vq_loss"}


@pytest.mark.slow
@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_lerobot_train_runs_every_regularizer(dataset_root, tmp_path, regularizer):
    """`lerobot-train --policy.regularizer=NAME` from a fresh dataset, OREO's pre-training included."""
    out = tmp_path / "train"
    train = run_cli(
        "lerobot-train",
        [
            "--policy.type=point_bc",
            f"--policy.regularizer={regularizer}",
            "--dataset.repo_id=local/tiny",
            f"--dataset.root={dataset_root}",
            "--steps=3",
            "--batch_size=4",
            "--policy.device=cpu",
            "--num_workers=0",
            "--log_freq=1",
            "--save_freq=3",
            "--policy.point_warmup_steps=1",
            "--policy.oreo_pretrain_steps=1",
            f"--output_dir={out}",
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    assert ENGAGED_LOG.get(regularizer, "bc_loss") in train.stdout + train.stderr
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").exists()
