"""`run` end to end through the real commands: a tiny grid in the fast suite (a failed cell is named with
its log, a finished cell is never rerun, a finished folder does nothing, a cell whose folder was lost
is retrained to the same model or refused, SIGTERM stops the cells' commands); the shipped smoke grid
on the local backend and on a local Ray with 2 CPUs, a run killed during training that resumes, and
LeRobot's ACT beside point_bc on one one-hot dataset (slow)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from experiments_helpers import ENV, experiments, write_grid

from point_lerobot import seeds
from point_lerobot.envs.episode_log import read_episode_log

TINY = """
name = "tiny"
tasks = ["MR-T1-v0"]
regularizers = ["none", { name = "dropout", overrides = { dropout_p = 1.5 } }]
seeds = [0]
[data]
demos = 3
[train]
steps = 4
batch_size = 8
log_freq = 2
amp = false
[eval]
episodes = 3
batch_size = 3
training_layouts = 2
"""
ONE_CELL = TINY.replace(', { name = "dropout", overrides = { dropout_p = 1.5 } }', "")
CELL = "MR-T1-v0_n3_dart0.1_allo64_none_s0"
"""ONE_CELL's one cell."""
FIELDS = {
    "grid", "cell", "task", "regularizer", "overrides", "seed", "demos", "noise", "view", "image_size",
    "setting", "n_episodes", "success", "mean_score", "mean_progress", "train_acc", "disc_acc",
    "checkpoint_step", "validation", "train_s", "train_resumed", "eval_s", "device", "device_name",
}  # fmt: skip


def rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]


def test_a_tiny_grid_runs_names_its_failed_cell_and_never_reruns_a_finished_one(tmp_path):
    out = tmp_path / "out"
    grid = write_grid(tmp_path / "tiny.toml", TINY)
    first = experiments("run", grid, "--out", out, "--parallel", "2")
    assert first.returncode == 1, first.stdout + first.stderr
    bad = "MR-T1-v0_n3_dart0.1_allo64_dropout-dropout_p=1.5_s0"
    assert f"error: cell {bad}: lerobot-train failed" in first.stderr
    assert str(out / "cells" / bad / "train.log") in first.stderr

    good = CELL
    lines = rows(out)
    assert [(r["cell"], r["setting"]) for r in lines] == [(good, "test"), (good, "training")]
    assert FIELDS <= set(lines[0]) and lines[0]["n_episodes"] == 3 and lines[1]["n_episodes"] == 2
    assert lines[0]["checkpoint_step"] == 4 and lines[0]["train_acc"] is not None
    assert lines[0]["validation"] is None  # checkpoint "last": nothing was chosen on validation layouts
    assert lines[0]["train_resumed"] is False
    played = [e["seed"] for e in read_episode_log(out / "cells" / good / "eval" / "test" / "episodes.jsonl")]
    assert sorted(played) == list(range(seeds.TEST.start, seeds.TEST.start + 3))
    script = out / "cells" / good / "commands.sh"
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0
    assert "collect.scripted" in script.read_text() and script.read_text().count("lerobot-eval") == 2

    write_grid(grid, ONE_CELL)
    again = experiments("run", grid, "--out", out)
    assert again.returncode == 0, again.stderr
    assert f"all 1 cells of grid 'tiny' are done in {out}; nothing to run" in again.stdout
    assert len(rows(out)) == 2

    measured = experiments("diagnose", out, "--episodes", "3", "--mine-steps", "5")
    assert measured.returncode == 0, measured.stderr[-3000:]
    (diag,) = [json.loads(line) for line in (out / "diagnostics.jsonl").read_text().splitlines()]
    assert (diag["cell"], diag["step"], diag["frame_of"]) == (good, 4, "arena")
    assert diag["checkpoints"] == ["chosen", "last"]  # checkpoint "last": one step, measured once
    assert set(diag["r2"]) == {"robot", "goal", "target_0"}  # MR-T1 has no distractor
    assert diag["mine_object"] == "target" and diag["r2_arena"] is None
    assert diag["mine_folds"] == 3  # one test fold per episode when there are fewer than five
    again = experiments("diagnose", out, "--episodes", "3")
    assert "every finished point_bc cell is measured" in again.stdout and again.returncode == 0


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["local", "ray"])
def test_the_smoke_grid_end_to_end(tmp_path, backend):
    out = tmp_path / backend
    extra = ["--backend", "ray", "--ray-num-cpus", "2"] if backend == "ray" else []
    done = experiments("run", "smoke", "--out", out, "--parallel", "2", *extra)
    assert done.returncode == 0, done.stdout + done.stderr[-3000:]
    lines = rows(out)
    assert {(r["regularizer"], r["setting"]) for r in lines} == {
        (reg, s) for reg in ("none", "point") for s in ("test", "training")
    }
    point = next(r for r in lines if r["regularizer"] == "point")
    assert point["disc_acc"] is not None and point["checkpoint_step"] == 20  # 10 ends the warm-up
    assert [step for step, _ in point["disc_acc_curve"]] == [15, 20]  # after the warm-up, every log line
    chosen = json.loads((out / "cells" / point["cell"] / "checkpoint.json").read_text())
    assert set(chosen["validation"]) == {"10", "20"}
    assert point["validation"]["10"]["n_episodes"] == 10  # every line says what chose its checkpoint
    assert "start MR-T1-v0_n4_dart0.1_allo64_point_s0" in done.stdout + done.stderr
    again = experiments("run", "smoke", "--out", out, *extra)
    assert "all 2 cells of grid 'smoke' are done" in again.stdout and again.returncode == 0
    report = experiments("report", out)
    assert report.returncode == 0, report.stderr
    assert "*paper 0.63*" in (out / "table.md").read_text() and (out / "table.png").is_file()


def running_commands(folder: Path) -> list[str]:
    """Command lines of the processes that name `folder` (a cell's lerobot-train names its output dir)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            line = cmdline.read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue  # the process ended while we looked
        if str(folder) in line:
            found.append(line)
    return found


def start_run(tmp_path: Path, train: str, **output) -> tuple[subprocess.Popen, Path, Path, Path]:
    """`run` on ONE_CELL with `train` for its `steps = 4`, in the background as a user starts it;
    -> (process, grid file, out, the cell's folder)."""
    out = tmp_path / "out"
    grid = write_grid(tmp_path / "long.toml", ONE_CELL.replace("steps = 4", train))
    env = os.environ | ENV | {"OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "point_lerobot.experiments", "run", str(grid), "--out", str(out)]
    return subprocess.Popen(cmd, env=env, **output), grid, out, out / "cells" / CELL


def wait_until(condition, proc: subprocess.Popen, seconds: float) -> None:
    """A hang guard for a loaded machine, not a speed test: fails if the run ends or `seconds` pass first."""
    deadline = time.time() + seconds
    while not condition():
        if time.time() >= deadline or proc.poll() is not None:
            proc.kill()
            pytest.fail(f"the run ended or hung before it got there: {proc.communicate()}")
        time.sleep(0.2)


def test_sigterm_stops_the_cells_says_how_to_resume_and_exits_130(tmp_path):
    proc, _, out, cell = start_run(
        tmp_path, "steps = 100000", stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    log = cell / "train.log"
    wait_until(lambda: log.is_file() and "Training:" in log.read_text(), proc, 600)
    proc.send_signal(signal.SIGTERM)  # what a scheduler or `kill PID` sends
    stdout, stderr = proc.communicate(timeout=120)  # without the stop, training would run on for hours
    assert proc.returncode == 130, stdout + stderr[-3000:]
    assert f"interrupted: finished results are kept; rerun the same command to resume {out}" in stdout
    assert "Traceback" not in stderr
    assert running_commands(cell) == []
    assert not (out / "results.jsonl").exists()


@pytest.mark.slow
def test_a_run_killed_during_training_resumes_from_its_last_checkpoint(tmp_path):
    proc, grid, out, cell = start_run(
        tmp_path, "steps = 400\nsave_freq = 20", stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    # what the engine resumes from: LeRobot points `last` at a checkpoint once it is whole
    whole = cell / "train" / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
    wait_until(whole.is_file, proc, 1200)
    proc.send_signal(signal.SIGKILL)  # the driver dies at once; its lerobot-train gets SIGTERM
    proc.wait()
    assert not (out / "results.jsonl").exists()
    resumed = experiments("run", grid, "--out", out)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    log = (cell / "train.log").read_text()
    assert "--resume=true" in log and "Resuming data order" in log
    assert "cut off before; resumed" in (cell / "commands.sh").read_text()
    assert {r["setting"] for r in rows(out)} == {"test", "training"}
    assert rows(out)[0]["checkpoint_step"] == 400
    assert rows(out)[0]["train_resumed"] is True  # its train_s is the resumed segment's only


@pytest.mark.slow
def test_act_beside_point_bc_end_to_end(tmp_path):
    out = tmp_path / "out"
    act = (
        '{ name = "act", label = "act", overrides = { chunk_size = 8, n_action_steps = 8, dim_model = 64 } }'
    )
    tiny = TINY.replace(', { name = "dropout", overrides = { dropout_p = 1.5 } }]', f"]\npolicies = [{act}]")
    grid = write_grid(
        tmp_path / "act.toml", tiny.replace("demos = 3", "demos = 4").replace("steps = 4", "steps = 2")
    )
    done = experiments("run", grid, "--out", out, "--parallel", "2")
    assert done.returncode == 0, done.stdout + done.stderr[-3000:]
    lines = rows(out)
    assert {(r["policy"], r["regularizer"], r["setting"]) for r in lines} == {
        (policy, reg, s)
        for policy, reg in (("point_bc", "none"), ("act", None))
        for s in ("test", "training")
    }
    act_line = next(r for r in lines if r["policy"] == "act")
    assert act_line["train_acc"] is None and act_line["disc_acc"] is None and act_line["checkpoint_step"] == 2
    assert [p.name for p in (out / "data").iterdir() if p.is_dir()] == [
        "MR-T1-v0_n4_dart0.1_allo64_seed100000_onehot"
    ]
    act_script = (out / "cells" / act_line["cell"] / "commands.sh").read_text()
    assert "--policy.type=act" in act_script and "--env.action_encoding=onehot" in act_script
    assert "--action-encoding onehot" in act_script
    none_script = (out / "cells" / "MR-T1-v0_n4_dart0.1_allo64_none_s0" / "commands.sh").read_text()
    assert "--env.action_encoding" not in none_script and "--policy.type=point_bc" in none_script
    again = experiments("run", grid, "--out", out)
    assert "all 2 cells of grid 'tiny' are done" in again.stdout and again.returncode == 0
    report = experiments("report", out)
    assert report.returncode == 0, report.stderr
    assert "| task | demos | Vanilla | ACT |" in (out / "table.md").read_text()


def test_a_cell_whose_folder_was_lost_is_retrained_to_the_same_model_or_refused(tmp_path):
    out = tmp_path / "out"
    grid = write_grid(tmp_path / "tiny.toml", ONE_CELL)
    assert experiments("run", grid, "--out", out).returncode == 0

    # a new session: the cell's checkpoints are gone, its rows are kept, and it gets one more evaluation
    shutil.rmtree(out / "cells")
    write_grid(grid, ONE_CELL + "distractors = [0, 1]\n")
    again = experiments("run", grid, "--out", out)
    assert again.returncode == 0, again.stderr[-3000:]
    assert [r["setting"] for r in rows(out)] == ["test", "training", "test_d1"]
    assert len({(r["train_acc"], r["checkpoint_step"]) for r in rows(out)}) == 1

    # rows of another model (here: another training accuracy) are never extended by this one's
    lines = rows(out)
    for line in lines:
        line["train_acc"] = 0.5
    (out / "results.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))
    write_grid(grid, ONE_CELL + "distractors = [0, 1, 2]\n")
    refused = experiments("run", grid, "--out", out)
    assert refused.returncode == 1
    assert f"error: cell {CELL}: its model is not the one its recorded rows" in refused.stderr
    assert "train_acc 0.5 ->" in refused.stderr and len(rows(out)) == 3
