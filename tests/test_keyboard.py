"""The keyboard collector, headless: posted key events drive the env, Enter keeps the episode with exactly
the actions the held keys meant, Backspace discards one, Esc quits keeping what was kept."""

import subprocess
import sys

import numpy as np
import pygame
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from point_lerobot.collectors.teleop import Teleop, TeleopConfig
from point_lerobot.data.mcap_log import LogReport, read_log
from point_lerobot.envs.magical.physics import encode_action
from point_lerobot.envs.worlds import get_world

FORWARD, LEFT_GRIP = encode_action(1, 0, False), encode_action(0, 1, True)


def post(kind: int, key: int) -> None:
    pygame.event.post(pygame.event.Event(kind, key=key, mod=0, unicode="", scancode=0))


SCRIPT = {
    0: [(pygame.KEYDOWN, pygame.K_UP)],
    3: [(pygame.KEYUP, pygame.K_UP), (pygame.KEYDOWN, pygame.K_LEFT), (pygame.KEYDOWN, pygame.K_SPACE)],
    5: [(pygame.KEYUP, pygame.K_LEFT), (pygame.KEYUP, pygame.K_SPACE), (pygame.KEYDOWN, pygame.K_RETURN)],
    6: [(pygame.KEYDOWN, pygame.K_DOWN)],
    8: [(pygame.KEYUP, pygame.K_DOWN), (pygame.KEYDOWN, pygame.K_BACKSPACE)],
    9: [(pygame.KEYDOWN, pygame.K_ESCAPE)],
}


def test_posted_keys_land_in_the_dataset(tmp_path):
    root, log = tmp_path / "ds", tmp_path / "logs" / "k.mcap"
    teleop = Teleop(TeleopConfig(get_world("magical"), "MR-T1-v0", root, "local/k", mcap=log))
    kept = teleop.run(lambda tick: [post(kind, key) for kind, key in SCRIPT.get(tick, [])])
    assert kept == 1
    ds = LeRobotDataset("local/k", root=root, video_backend="pyav")
    assert ds.meta.total_episodes == 1
    actions = np.asarray(ds.hf_dataset.with_format("numpy")["action"]).reshape(-1)
    assert actions.tolist() == [FORWARD] * 3 + [LEFT_GRIP] * 2
    report = LogReport(log)
    # discarded: the Backspace one and the empty episode open when Esc quit
    assert [len(e.frames) for e in read_log(log, report)] == [5] and report.discarded == 2


def test_help_lists_the_keys():
    out = subprocess.run([sys.executable, "-m", "collect.keyboard", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for word in ("up", "space", "enter", "backspace", "escape"):
        assert word in out.stdout


def test_the_window_shows_the_task_the_steps_left_and_the_gripper(tmp_path):
    teleop = Teleop(TeleopConfig(get_world("magical"), "MR-T1-v0", tmp_path / "ds", "local/k", mcap=None))
    shown: list[list[str]] = []

    def drive(tick: int) -> None:
        script = {0: [(pygame.KEYDOWN, pygame.K_SPACE)], 3: [(pygame.KEYDOWN, pygame.K_ESCAPE)]}
        [post(kind, key) for kind, key in script.get(tick, [])]
        if tick == 2:
            shown.append(teleop.status_lines())

    teleop.run(drive)
    task, status, keys = shown[0]
    assert task == "push the green block into the green region"
    assert "step 2/120 (118 left)" in status and "gripper closed" in status
    assert "esc quit" in keys
