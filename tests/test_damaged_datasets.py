"""Damaged datasets: validate names the missing or unfinished file and says how to rebuild it (exit 1), and
--resume refuses in one line, touching nothing, instead of LeRobot's `OfflineModeIsEnabled`."""

import hashlib
import json
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import SCRIPTED_TASK
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from collect._cli import run
from collect.convert import main as convert_main
from collect.scripted import main as scripted_main
from collect.validate import main as validate_main
from point_lerobot.data.errors import DataError
from point_lerobot.data.recorder import EpisodeRecorder
from point_lerobot.data.schema import Frame, Schema

REBUILD = "rebuild the dataset from its MCAP logs with `python -m collect.convert"
DATA_FILE = "data/chunk-000/file-000.parquet"


def digest(root) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        h.update(str(p).encode() + (p.read_bytes() if p.is_file() else b""))
    return h.hexdigest()


def cut_in_half(path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def drop_action_stats(path) -> None:
    stats = json.loads(path.read_text())
    del stats["action"]
    path.write_text(json.dumps(stats))


DAMAGES = {
    "no stats.json": ("meta/stats.json", lambda p: p.unlink(), "is missing"),
    "stats.json without action": (
        "meta/stats.json",
        drop_action_stats,
        "has no min/max/mean/std for `action`",
    ),
    "no tasks.parquet": ("meta/tasks.parquet", lambda p: p.unlink(), "is missing"),
    "no episode metadata": ("meta/episodes", shutil.rmtree, "holds no episode metadata"),
    "data file cut off": (DATA_FILE, cut_in_half, "is unfinished (no parquet footer"),
    "info.json cut off": ("meta/info.json", cut_in_half, "is not a JSON object"),
}


@pytest.fixture(params=list(DAMAGES))
def damaged(request, scripted_run, tmp_path):
    """A copy of the scripted dataset with one file damaged: (root, that file, what validate must say)."""
    root = tmp_path / "ds"
    shutil.copytree(scripted_run["root"], root)
    name, damage, says = DAMAGES[request.param]
    damage(root / name)
    return root, root / name, says


def test_validate_names_the_damaged_file_and_the_fix(damaged, capsys):
    root, path, says = damaged
    assert run(validate_main, [str(root)]) == 1
    out, err = capsys.readouterr()
    assert f"problem: {path} {says}" in out and f"fix: {REBUILD}" in out
    assert "Traceback" not in err and "OfflineModeIsEnabled" not in out + err


def test_resume_on_a_damaged_root_is_one_line_and_touches_nothing(damaged, scripted_run, capsys):
    root, path, says = damaged
    before = digest(root)
    log = sorted(scripted_run["logs"].glob("*.mcap"))[0]
    assert run(convert_main, [str(log), "--root", str(root), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [err] and err.startswith(f"error: --resume: {path} {says}") and REBUILD in err
    assert digest(root) == before


def test_scripted_resume_on_a_damaged_root_says_which_file(scripted_run, tmp_path, capsys):
    root = tmp_path / "ds"
    shutil.copytree(scripted_run["root"], root)
    (root / "meta" / "stats.json").unlink()
    argv = ["--task", SCRIPTED_TASK, "--episodes", "1", "--root", str(root), "--resume", "--workers", "1"]
    assert run(scripted_main, argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [
        f"error: --resume: {root}/meta/stats.json is missing; {REBUILD} LOGS --root NEW_DIR`"
    ]


SCHEMA = Schema(("top",), False, (64, 64, 3), ("x", "y"))


def record(root, video: bool, episodes: int = 2, resume: bool = False) -> EpisodeRecorder:
    recorder = EpisodeRecorder(root, "local/x", SCHEMA, 8, "t", "r", video=video, resume=resume)
    frame = Frame({"top": np.zeros((64, 64, 3), np.uint8)}, np.zeros(2, np.float32), 1, 1, 0.0, False)
    with recorder:
        for e in range(episodes):
            recorder.start(700 + e)
            for _ in range(4):
                recorder.add(frame)
            recorder.keep()
    return recorder


def test_a_crashed_recording_is_named_by_validate_and_resume(tmp_path, capsys):
    """The recorder killed after two kept episodes, before it could finalize (LeRobot's own writer)."""
    root = tmp_path / "crashed"
    script = f"""
        import os
        import numpy as np
        from point_lerobot.data.recorder import EpisodeRecorder
        from point_lerobot.data.schema import Frame, Schema
        recorder = EpisodeRecorder({str(root)!r}, "local/x", Schema(("top",), False, (64, 64, 3), ("x", "y")),
                                   8, "t", "r")
        frame = Frame({{"top": np.zeros((64, 64, 3), np.uint8)}}, np.zeros(2, np.float32), 1, 1, 0.0, False)
        for e in range(2):
            recorder.start(e)
            for _ in range(4):
                recorder.add(frame)
            recorder.keep()
        os._exit(9)  # as kill -9 would: no finalize
    """
    subprocess.run([sys.executable, "-c", textwrap.dedent(script)], check=False, capture_output=True)
    assert (root / DATA_FILE).is_file()
    assert run(validate_main, [str(root)]) == 1
    out = capsys.readouterr().out
    assert f"problem: {root}/meta/episodes holds no episode metadata" in out
    assert f"problem: {root}/{DATA_FILE} is unfinished" in out
    says = r"--resume: .*meta/episodes holds no episode metadata .*collect\.convert.* \(1 more: "
    with pytest.raises(DataError, match=says):
        record(root, video=False, resume=True)


@pytest.mark.parametrize("damage", ["missing", "cut off"])
def test_validate_names_a_damaged_video(tmp_path, capsys, damage):
    root = tmp_path / "video"
    record(root, video=True)
    (video,) = (root / "videos").rglob("*.mp4")
    if damage == "missing":
        video.unlink()
    else:
        cut_in_half(video)
    assert run(validate_main, [str(root)]) == 1
    out = capsys.readouterr().out
    assert f"problem: {video} is " + ("missing" if damage == "missing" else "unfinished or damaged") in out


def test_validate_passes_a_good_video_dataset(tmp_path, capsys):
    record(tmp_path / "video", video=True)
    assert run(validate_main, [str(tmp_path / "video")]) == 0
    assert "problems: none" in capsys.readouterr().out


def test_validate_reports_a_dataset_without_observations(tmp_path, capsys):
    feats = {"action": {"dtype": "int64", "shape": (1,), "names": None}}
    ds = LeRobotDataset.create("local/x", 8, feats, root=tmp_path / "x", use_videos=False)
    for _ in range(3):
        ds.add_frame({"action": np.array([1]), "task": "t"})
    ds.save_episode()
    ds.finalize()
    assert run(validate_main, [str(tmp_path / "x")]) == 1
    assert "no `observation.*` feature" in capsys.readouterr().out
