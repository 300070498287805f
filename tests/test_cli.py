"""The `lerobot` short form translates key=value words into lerobot-train's draccus flags."""

import subprocess
import sys
from pathlib import Path

import pytest

from point_lerobot.cli import translate

LEROBOT = str(Path(sys.executable).with_name("lerobot"))


def test_words_become_draccus_flags():
    words = ["policy=point_bc", "dataset.root=data/mr_t1", "env=magical", "env.task=MR-T1-v0", "steps=2000"]
    assert translate(words) == [
        "--policy.type=point_bc",
        "--dataset.root=data/mr_t1",
        "--env.type=magical",
        "--env.task=MR-T1-v0",
        "--steps=2000",
        "--dataset.repo_id=local/mr_t1",
    ]


def test_flags_pass_through_and_an_explicit_repo_id_wins():
    flags = translate(["--policy.device=cpu", "dataset.root=/x/y", "dataset.repo_id=me/y"])
    assert flags == ["--policy.device=cpu", "--dataset.root=/x/y", "--dataset.repo_id=me/y"]


def test_a_word_without_equals_is_a_clear_error():
    with pytest.raises(ValueError, match="expected key=value or --flag=value, got 'steps'"):
        translate(["steps"])


def test_help_says_what_it_translates():
    out = subprocess.run([LEROBOT, "--help"], capture_output=True, text=True, check=True).stdout
    assert "--policy.type=point_bc" in out and "lerobot train policy=point_bc" in out


def test_runs_lerobot_train_with_the_translated_flags():
    result = subprocess.run([LEROBOT, "train", "policy=nonexistent_policy"], capture_output=True, text=True)
    assert result.returncode != 0
    assert result.stderr.splitlines()[0] == "lerobot-train --policy.type=nonexistent_policy"
    assert "nonexistent_policy" in result.stderr.splitlines()[-1]


def test_unknown_command_is_one_clear_error():
    result = subprocess.run([LEROBOT, "fly"], capture_output=True, text=True)
    assert result.returncode == 2 and result.stderr.strip().startswith("error: unknown command 'fly'")
