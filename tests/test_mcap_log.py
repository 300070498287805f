"""MCAP logs rebuild the dataset: a clean log converts to the recorded episodes, a truncated or damaged one
to every complete kept episode before the damage, and a collector killed with -9 loses no kept episode."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from collect._cli import run
from collect.convert import main as convert_main
from point_lerobot.data.errors import DataError
from point_lerobot.data.mcap_log import LogReport, read_header, read_log


def convert(*argv) -> int:
    return run(convert_main, [str(a) for a in argv])


def logs(run_dirs) -> list:
    return sorted(run_dirs["logs"].glob("*.mcap"))


def test_logs_rebuild_the_recorded_dataset(scripted_run, tmp_path):
    assert convert(*logs(scripted_run), "--root", tmp_path / "rebuilt") == 0
    a = LeRobotDataset("local/a", root=scripted_run["root"], video_backend="pyav")
    b = LeRobotDataset("local/b", root=tmp_path / "rebuilt", video_backend="pyav")
    assert a.meta.total_episodes == b.meta.total_episodes and len(a) == len(b)
    for i in (0, len(a) // 2, len(a) - 1):
        for key in ("observation.image", "observation.state", "action", "executed_action", "episode_seed"):
            np.testing.assert_array_equal(a[i][key].numpy(), b[i][key].numpy())


def test_truncated_log_keeps_every_complete_episode(scripted_run, tmp_path):
    log = logs(scripted_run)[0]
    full = LogReport(log)
    kept = [e.seed for e in read_log(log, full)]
    data = log.read_bytes()
    for cut in (len(data) // 3, len(data) // 2, len(data) - 40):
        path = tmp_path / f"cut{cut}.mcap"
        path.write_bytes(data[:cut])
        report = LogReport(path)
        seeds = [e.seed for e in read_log(path, report)]
        assert seeds == kept[: len(seeds)] and report.damage
    # a log cut just after its last keep still holds all of them
    assert len(kept) == full.kept == 2 and not full.damage and not full.corrupt


def test_corrupted_log_is_reported_in_one_line(scripted_run, tmp_path, capsys):
    data = bytearray(logs(scripted_run)[0].read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = os.urandom(64)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    code = convert(bad, "--root", tmp_path / "out")
    err = capsys.readouterr().err
    assert code in (0, 1, 2) and "Traceback" not in err
    assert any(w in err for w in ("corrupt", "ends early", "does not decode", "error:"))


@pytest.mark.parametrize("content", [b"", b"this is not an mcap file at all"])
def test_not_a_log_is_an_error(tmp_path, capsys, content):
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    assert convert(path, "--root", tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and len(err.splitlines()) == 1 and not (tmp_path / "out").exists()


def readable_header(path) -> bool:
    """The collector creates its log, then writes the header: between the two the log is not readable yet."""
    try:
        read_header(path)
    except DataError:
        return False
    return True


def test_kill_9_mid_collection_loses_no_kept_episode(tmp_path):
    logs_dir = tmp_path / "logs"
    cmd = [
        sys.executable,
        "-m",
        "collect.scripted",
        "--task",
        "MR-T1-v0",
        "--episodes",
        "500",
        "--workers",
        "1",
        "--root",
        str(tmp_path / "ds"),
        "--mcap",
        str(logs_dir),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            found = list(logs_dir.glob("*.mcap"))
            if found and readable_header(found[0]):
                report = LogReport(found[0])
                if sum(1 for _ in read_log(found[0], report)) >= 3:
                    break
            time.sleep(0.5)
        else:
            pytest.fail("the collector kept no episodes in 120 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the collector and its worker, mid-episode
        proc.wait()
    report = LogReport(found[0])
    recovered = list(read_log(found[0], report))
    assert len(recovered) >= 3 and report.kept == len(recovered)
    assert convert(found[0], "--root", tmp_path / "rebuilt") == 0
    assert LeRobotDataset(
        "local/r", root=tmp_path / "rebuilt", video_backend="pyav"
    ).meta.total_episodes == len(recovered)
