"""Shared by the experiment engine's tests: run its command line in a subprocess, as a user does."""

import os
import subprocess
import sys
from pathlib import Path

ENV = {"HF_HUB_OFFLINE": "1", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


def experiments(*args: str | Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = os.environ | ENV
    env.setdefault("OMP_NUM_THREADS", "1")
    cmd = [sys.executable, "-m", "point_lerobot.experiments", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)


def write_grid(path: Path, text: str) -> Path:
    path.write_text(text)
    return path
