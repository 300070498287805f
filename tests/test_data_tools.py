"""validate reports a good dataset clean and a broken one with its problems; push refuses offline or
without a token in one line and leaves the dataset untouched."""

import hashlib
import os
import subprocess
import sys

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from collect._cli import run
from collect.push import main as push_main
from collect.validate import main as validate_main


def digest(root) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        h.update(str(p).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def test_validate_good_dataset(scripted_run, capsys):
    assert run(validate_main, [str(scripted_run["root"])]) == 0
    out = capsys.readouterr().out
    assert "episodes: 4" in out and "problems: none" in out and "observation.image" in out


def test_validate_reports_a_dataset_without_actions(tmp_path, capsys):
    feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": None}}
    ds = LeRobotDataset.create("local/x", 8, feats, root=tmp_path / "x", use_videos=False)
    for _ in range(3):
        ds.add_frame({"observation.state": np.zeros(2, np.float32), "task": "t"})
    ds.save_episode()
    ds.finalize()
    assert run(validate_main, [str(tmp_path / "x")]) == 1
    assert "no `action` feature" in capsys.readouterr().out


def test_validate_reports_an_action_vector_that_is_not_one_hot(tmp_path, capsys):
    feats = {
        "observation.state": {"dtype": "float32", "shape": (2,), "names": None},
        "action": {"dtype": "float32", "shape": (3,), "names": None},
    }
    ds = LeRobotDataset.create("local/x", 8, feats, root=tmp_path / "x", use_videos=False)
    for action in ([0, 1, 0], [0.2, 0.5, 0.3], [1, 0, 0]):
        ds.add_frame(
            {"observation.state": np.zeros(2, np.float32), "action": np.float32(action), "task": "t"}
        )
    ds.save_episode()
    ds.finalize()
    assert run(validate_main, [str(tmp_path / "x")]) == 1
    assert (
        "1 frames have an `action` of shape (3,) that is not one-hot (first at frame 1)"
        in capsys.readouterr().out
    )


def test_validate_missing_root_is_an_error(tmp_path, capsys):
    assert run(validate_main, [str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err.startswith("error:")


def test_push_without_token_says_so_and_changes_nothing(scripted_run, tmp_path):
    root = scripted_run["root"]
    before = digest(root)
    env = {k: v for k, v in os.environ.items() if k != "HF_TOKEN"}
    env.update(HF_HOME=str(tmp_path / "hf"), HF_HUB_OFFLINE="1")
    cmd = [sys.executable, "-m", "collect.push", "--root", str(root), "--repo-id", "someone/demo"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "error: no Hugging Face token: set HF_TOKEN or run `hf auth login`; nothing was pushed"
    ]
    assert digest(root) == before


def test_push_offline_with_token_says_so(scripted_run, monkeypatch, capsys):
    root = scripted_run["root"]
    before = digest(root)
    monkeypatch.setenv("HF_TOKEN", "hf_not_a_real_token")
    assert run(push_main, ["--root", str(root), "--repo-id", "someone/demo"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: HF_HUB_OFFLINE") and len(err.splitlines()) == 1
    assert digest(root) == before
