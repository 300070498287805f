"""Keeps LeRobot's and datasets' noise (torchcodec load tracebacks, per-episode `Map` bars) off the
terminal."""

import importlib
import logging
from functools import cache

import datasets


@cache
def video_backend() -> str:
    """torchcodec when it loads (twice as fast), else PyAV, chosen without LeRobot's warning tracebacks."""
    try:
        importlib.import_module("torchcodec.decoders")
    except Exception:  # torchcodec raises RuntimeError/OSError without system FFmpeg libraries
        return "pyav"
    return "torchcodec"


def silence_libraries() -> None:
    datasets.disable_progress_bars()
    for name in ("lerobot.utils.import_utils", "lerobot.datasets.video_utils"):
        logging.getLogger(name).setLevel(logging.ERROR)
