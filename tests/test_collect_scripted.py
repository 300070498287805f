"""The scripted collector: the dataset it writes loads in LeRobot with the schema's shapes, replays to
the recorded score from each episode's seed, is the same for the same seed, and is never overwritten."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import SCRIPTED_EPISODES, SCRIPTED_TASK
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from collect._cli import run
from collect.scripted import main as scripted_main
from collect.validate import main as validate_main
from point_lerobot.data.schema import ACTION, EPISODE_SEED, EXECUTED_ACTION, SCORE
from point_lerobot.seeds import LEROBOT_EVAL as EVAL_SEEDS


def main(argv: list[str]) -> int:
    return run(scripted_main, argv)


def load(root) -> LeRobotDataset:
    return LeRobotDataset("local/test", root=root, video_backend="pyav")


def episodes(ds: LeRobotDataset) -> list[dict[str, np.ndarray]]:
    cols = ds.hf_dataset.with_format("numpy")
    out = []
    for ep in range(ds.meta.total_episodes):
        a, b = int(ds.meta.episodes[ep]["dataset_from_index"]), int(ds.meta.episodes[ep]["dataset_to_index"])
        out.append({k: np.asarray(cols[k][a:b]) for k in (ACTION, EXECUTED_ACTION, SCORE, EPISODE_SEED)})
    return out


def test_dataset_loads_with_schema_shapes(scripted_run):
    ds = load(scripted_run["root"])
    assert ds.meta.total_episodes == SCRIPTED_EPISODES and ds.fps == 8
    item = ds[0]
    assert (
        item["observation.image"].shape == (3, 64, 64) and item["observation.image"].dtype.is_floating_point
    )
    assert item["observation.state"].shape == (4,)
    assert item[ACTION].dtype == item[EXECUTED_ACTION].dtype == item[EPISODE_SEED].dtype
    assert str(item[ACTION].dtype) == "torch.int64"
    assert isinstance(item["task"], str) and "green" in item["task"]
    assert ds.features[ACTION]["shape"] == (1,)


def test_replaying_executed_actions_reproduces_the_score(scripted_run):
    env = gym.make(f"gym_magical/{SCRIPTED_TASK}")
    for ep in episodes(load(scripted_run["root"])):
        seed = int(ep[EPISODE_SEED][0])
        assert (ep[EPISODE_SEED] == seed).all() and seed not in EVAL_SEEDS
        env.reset(seed=seed)
        for a in ep[EXECUTED_ACTION]:
            _, _, terminated, truncated, info = env.step(int(a))
        assert info["score"] == pytest.approx(float(ep[SCORE][-1])) == 1.0
        assert terminated


def test_same_seed_same_dataset_whatever_the_workers(scripted_run, tmp_path):
    """The session dataset used 2 workers; one worker from the same seed writes the same episodes."""
    argv = [
        "--task",
        SCRIPTED_TASK,
        "--episodes",
        str(SCRIPTED_EPISODES),
        "--root",
        str(tmp_path / "one"),
        "--workers",
        "1",
        "--noise",
        "0.1",
    ]
    assert main(argv) == 0
    for a, b in zip(episodes(load(scripted_run["root"])), episodes(load(tmp_path / "one")), strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


def test_resume_appends_new_layouts(tmp_path):
    root = tmp_path / "ds"
    base = ["--task", "MR-T1-v0", "--root", str(root), "--workers", "1"]
    assert main([*base, "--episodes", "2"]) == 0
    assert main([*base, "--episodes", "2", "--resume", "--workers", "2"]) == 0
    eps = episodes(load(root))
    seeds = [int(e[EPISODE_SEED][0]) for e in eps]
    assert len(eps) == 4 and len(set(seeds)) == 4 and seeds == sorted(seeds)


def test_existing_root_without_resume_is_refused_and_untouched(scripted_run, capsys):
    root = scripted_run["root"]
    before = {p: p.stat().st_mtime_ns for p in root.rglob("*")}
    code = main(["--task", SCRIPTED_TASK, "--episodes", "1", "--root", str(root)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error:") and "--resume" in err and len(err.splitlines()) == 1
    assert {p: p.stat().st_mtime_ns for p in root.rglob("*")} == before


@pytest.mark.parametrize(
    "args, words",
    [
        (["--task", "MR-T9-v0"], "unknown MatchRegion task"),
        (["--task", "MR-T1-v0", "--image-size", "8"], "image_size"),
        (["--task", "MR-T1-v0", "--seed", "1000"], "evaluation"),
        (["--task", "MR-T1-v0", "--noise", "nan"], "--noise"),
    ],
)
def test_bad_input_gets_one_error_line(tmp_path, capsys, args, words):
    code = main([*args, "--episodes", "1", "--root", str(tmp_path / "ds")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error:") and words in err and len(err.splitlines()) == 1
    assert not (tmp_path / "ds").exists()


def test_dart_noise_executes_other_actions_but_labels_the_experts(scripted_run):
    eps = episodes(load(scripted_run["root"]))
    differs = np.concatenate([e[ACTION] != e[EXECUTED_ACTION] for e in eps])
    assert 0 < differs.mean() < 0.3


def test_onehot_actions_are_the_labels_as_vectors_and_replay(tmp_path):
    root = tmp_path / "ds"
    argv = ["--task", "MR-T1-v0", "--episodes", "2", "--root", str(root), "--workers", "1"]
    assert main([*argv, "--action-encoding", "onehot"]) == 0
    ds = load(root)
    assert ds.features[ACTION]["dtype"] == "float32" and tuple(ds.features[ACTION]["shape"]) == (18,)
    cols = ds.hf_dataset.with_format("numpy")
    onehot, executed = np.stack(cols[ACTION]), np.asarray(cols[EXECUTED_ACTION]).reshape(-1)
    assert (onehot.sum(axis=1) == 1).all() and (onehot.argmax(axis=1) == executed).all()  # no noise
    assert ds[0][ACTION].shape == (18,)
    assert run(validate_main, [str(root)]) == 0  # and so `collect.push` takes it
