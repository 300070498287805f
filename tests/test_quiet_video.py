"""LeRobot's torchcodec fallback warning stays one line (no FFmpeg 4-8 libraries here), and video datasets
still decode through the fallback; the plain commands' runs print no traceback (slow)."""

import importlib
import logging
import os
import subprocess
import sys
from pathlib import Path

import lerobot_policy_point_bc  # noqa: F401  (installs the filter, as LeRobot's plugin discovery does)
import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_STATE
from lerobot.utils.import_utils import get_safe_default_video_backend

from point_lerobot.quiet_video import (
    FALLBACK_WARNING,
    LEROBOT_LOGGER,
    ONE_LINE,
    TorchcodecFallbackFilter,
    quiet_torchcodec,
)

FRAMES = 6  # per episode; frame t is a flat grey of level LEVELS[t]
LEVELS = [20 + 40 * t for t in range(FRAMES)]


def torchcodec_loads() -> bool:
    try:
        importlib.import_module("torchcodec.decoders")
    except Exception:  # RuntimeError/OSError without FFmpeg's shared libraries
        return False
    return True


def make_dataset(root: Path, dtype: str) -> Path:
    """Two episodes of flat grey 64 px frames (levels LEVELS), MatchRegion's features, actions 0..17."""
    features = {
        OBS_IMAGE: {"dtype": dtype, "shape": (64, 64, 3), "names": ["height", "width", "channels"]},
        OBS_STATE: {"dtype": "float32", "shape": (4,), "names": None},
        ACTION: {"dtype": "float32", "shape": (1,), "names": None},
    }
    videos = dtype == "video"
    ds = LeRobotDataset.create("local/tiny", fps=10, features=features, root=root, use_videos=videos)
    for episode in range(2):
        for t, level in enumerate(LEVELS):
            ds.add_frame(
                {
                    OBS_IMAGE: np.full((64, 64, 3), level, dtype=np.uint8),
                    OBS_STATE: np.full(4, t, dtype=np.float32),
                    ACTION: np.array([(episode * FRAMES + t) % 18], dtype=np.float32),
                    "task": "match",
                }
            )
        ds.save_episode()
    ds.finalize()
    return root


def test_the_fallback_warning_becomes_one_line_once_and_other_records_pass():
    logger = logging.getLogger("test_quiet_video.fallback")
    filter_ = TorchcodecFallbackFilter()
    records = []
    logger.addFilter(filter_)
    logger.addHandler(handler := logging.Handler())
    handler.emit = records.append
    long_warning = "Could not load libtorchcodec.\nTraceback (most recent call last):\n  ...\nOSError: x\n"
    logger.warning(f"{long_warning}{FALLBACK_WARNING}. Falling back to 'pyav' as a default decoder.")
    logger.warning(f"{long_warning}{FALLBACK_WARNING}. Falling back to 'pyav' as a default decoder.")
    logger.warning("something else")
    assert [r.getMessage() for r in records] == [ONE_LINE, "something else"]


def test_importing_the_plugin_installs_the_filter_once():
    quiet_torchcodec()
    filters = logging.getLogger(LEROBOT_LOGGER).filters
    assert sum(isinstance(f, TorchcodecFallbackFilter) for f in filters) == 1


def test_lerobot_picks_a_decoder_without_logging_a_traceback(caplog):
    with caplog.at_level(logging.WARNING):
        backend = get_safe_default_video_backend()
    assert backend == ("torchcodec" if torchcodec_loads() else "pyav")
    assert not [r for r in caplog.records if "Traceback" in r.getMessage() or "OSError" in r.getMessage()]


def test_a_video_dataset_still_decodes_with_the_default_backend(tmp_path):
    root = make_dataset(tmp_path / "video", "video")
    ds = LeRobotDataset("local/tiny", root=root)  # no video_backend: LeRobot's own choice, with fallback
    assert ds._video_backend == ("torchcodec" if torchcodec_loads() else "pyav")
    assert len(ds) == 2 * FRAMES
    for i in range(len(ds)):
        frame = ds[i][OBS_IMAGE]  # (3, 64, 64) float in [0, 1]
        assert frame.shape == (3, 64, 64)
        assert abs(255 * frame.mean().item() - LEVELS[i % FRAMES]) < 4  # AV1 is lossy, but not by much


def run_command(name: str, args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
    env.setdefault("OMP_NUM_THREADS", "1")
    exe = Path(sys.executable).with_name(name)
    return subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, timeout=900)


@pytest.mark.slow
def test_plain_lerobot_train_on_video_then_lerobot_eval_print_no_traceback(tmp_path):
    """The documented commands as a user types them; the video dataset makes training decode every batch."""
    root = make_dataset(tmp_path / "video", "video")
    train = run_command(
        "lerobot-train",
        [
            "--policy.type=point_bc",
            "--dataset.repo_id=local/tiny",
            f"--dataset.root={root}",
            "--steps=2",
            "--batch_size=4",
            "--policy.device=cpu",
            "--num_workers=0",
            "--save_freq=2",
            "--policy.point_warmup_steps=0",
            f"--output_dir={tmp_path / 'train'}",
        ],
    )
    assert train.returncode == 0, train.stderr[-3000:]
    assert "Traceback" not in train.stderr and "OSError" not in train.stderr
    assert train.stderr.count("torchcodec") <= 1  # LeRobot probes twice; one line at most is left
    model = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    evaluation = run_command(
        "lerobot-eval",
        [
            f"--policy.path={model}",
            "--env.type=magical",
            "--env.task=MR-T1D-v0",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ],
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    assert "Traceback" not in evaluation.stderr and "OSError" not in evaluation.stderr
