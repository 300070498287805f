"""The scripted collector under the faults a long collection meets: a worker killed or failing, the
collector itself killed or stopped, and options that would exhaust the machine. Each run is the real
`python -m collect.scripted` with its real worker processes."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from collect._cli import run
from collect.scripted import main as scripted_main
from point_lerobot.data.schema import EPISODE_SEED
from point_lerobot.envs.magical.expert import MatchRegionExpert

TASK = "MR-T1-v0"
WAIT_S = 240
"""The longest any step here may take on a loaded 2-core machine; none is meant to come close."""


def start(root: Path, episodes: int = 60, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "collect.scripted", "--task", TASK, "--episodes", str(episodes)]
    cmd += ["--root", str(root), "--workers", "2", *extra]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


def shards(root: Path) -> list[Path]:
    return sorted((root.parent / f".{root.name}.parts").glob("*/meta/info.json"))


def workers_of(proc: subprocess.Popen) -> list[int]:
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    return sorted(int(c) for c in children)


def both_workers_kept_an_episode(root: Path, proc: subprocess.Popen) -> None:
    wait_for(lambda: len(shards(root)) == 2 or proc.poll() is not None, "both workers' first episodes")
    assert proc.poll() is None, proc.communicate()


def alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "State:\tZ" not in status


def load(root: Path) -> LeRobotDataset:
    return LeRobotDataset("local/" + root.name, root=root, video_backend="pyav")


def kept_in_message(text: str) -> int:
    return int(re.search(r"kept (\d+) episodes", text).group(1))


def test_a_killed_worker_stops_the_run_and_the_finished_shards_are_merged(tmp_path):
    root, logs = tmp_path / "ds", tmp_path / "logs"
    proc = start(root, 60, "--mcap", str(logs))
    both_workers_kept_an_episode(root, proc)
    os.kill(workers_of(proc)[1], signal.SIGKILL)
    out, err = proc.communicate(timeout=WAIT_S)
    lines = err.strip().splitlines()
    assert proc.returncode == 2 and lines[-1].startswith("error: worker 1"), err
    assert "SIGKILL" in lines[-1] and "collect.convert" in lines[-1] and "Traceback" not in err
    kept = kept_in_message(lines[-1])
    assert kept >= 1 and load(root).meta.total_episodes == kept  # worker 0's shard, finalized and merged


def test_a_killed_collector_takes_its_workers_and_resume_merges_what_they_finished(tmp_path, capsys):
    root = tmp_path / "ds"
    proc = start(root, 60)
    both_workers_kept_an_episode(root, proc)
    workers = workers_of(proc)
    proc.kill()
    proc.communicate()
    wait_for(lambda: not any(alive(w) for w in workers), "the orphaned workers to stop")
    assert not root.exists() and len(shards(root)) == 2

    assert run(scripted_main, ["--task", TASK, "--episodes", "2", "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "remove" not in err and len(shards(root)) == 2

    assert run(scripted_main, ["--task", TASK, "--episodes", "2", "--root", str(root), "--resume"]) == 0
    recovered = int(re.search(r"merged (\d+) episodes", capsys.readouterr().out).group(1))
    ds = load(root)
    seeds = [int(s) for s in ds.hf_dataset.unique(EPISODE_SEED)]
    assert recovered >= 2 and ds.meta.total_episodes == recovered + 2 == len(seeds)
    assert not (tmp_path / ".ds.parts").exists()


def test_sigterm_reports_exactly_what_the_dataset_holds(tmp_path):
    root = tmp_path / "ds"
    proc = start(root, 60)
    both_workers_kept_an_episode(root, proc)
    proc.terminate()
    out, err = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == 130 and "Traceback" not in err, err
    episodes, frames = map(int, re.search(r"kept (\d+) episodes \((\d+) frames\)", out).groups())
    ds = load(root)
    assert (ds.meta.total_episodes, ds.meta.total_frames) == (episodes, frames)


def test_a_worker_that_fails_unexpectedly_ends_the_run_with_its_error(tmp_path, capsys, monkeypatch):
    """A bug in an expert (here, injected: the workers are forked, so they inherit it) must not end in
    `kept 0 episodes` and exit 0."""
    calls = {"n": 0}
    act = MatchRegionExpert.act

    def failing_act(self):
        calls["n"] += 1
        if calls["n"] > 150:
            raise ZeroDivisionError("the expert divided by zero")
        return act(self)

    monkeypatch.setattr(MatchRegionExpert, "act", failing_act)
    root = tmp_path / "ds"
    code = run(scripted_main, ["--task", TASK, "--episodes", "20", "--root", str(root), "--workers", "1"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "worker 0 failed: ZeroDivisionError: the expert divided by zero" in err
    assert load(root).meta.total_episodes == kept_in_message(err) >= 1


@pytest.mark.parametrize(
    "args, words",
    [
        (["--image-size", "10000"], "--image-size must be at most 512"),
        (["--workers", "1000"], "--workers must be in [1,"),
        (["--seed", "1000000000"], "test layouts"),
        (["--push-to-hub", "user/ds"], "nothing was pushed"),
    ],
)
def test_options_that_would_exhaust_the_machine_or_waste_a_run_are_refused_first(
    tmp_path, capsys, args, words
):
    code = run(scripted_main, ["--task", TASK, "--episodes", "1", "--root", str(tmp_path / "ds"), *args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error:") and words in err and len(err.splitlines()) == 1
    assert not (tmp_path / "ds").exists()


def test_an_mcap_path_that_is_a_file_is_refused_before_any_worker_starts(tmp_path, capsys):
    log = tmp_path / "log.mcap"
    log.write_bytes(b"kept")
    code = run(
        scripted_main, ["--task", TASK, "--episodes", "1", "--root", str(tmp_path / "ds"), "--mcap", str(log)]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "is a file" in err and not (tmp_path / "ds").exists() and log.read_bytes() == b"kept"
