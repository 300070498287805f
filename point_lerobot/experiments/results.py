"""`DIR/results.jsonl`: one JSON line per (cell, evaluation setting), appended and fsynced the moment it is
known, so an interrupted run loses nothing and a rerun knows what is done. Also the figures read from
LeRobot's training log."""

import fcntl
import json
import os
import re
from pathlib import Path

RESULTS = "results.jsonl"
LAST_LOG_LINES = 3
"""Training accuracies are averaged over this many of the last training log lines that carry them."""
LOG_LINE = re.compile(r"\bstep:\S+ .*")
ACC = re.compile(r"(?<![\w])acc:([-+0-9.eE]+)")
DISC_ACC = re.compile(r"\bdisc_acc:([-+0-9.eE]+)")
START = "Start offline training"
"""LeRobot's line at the start of each training run: the first, and each resume."""
PROGRESS_TOTAL = re.compile(r"Training: *\d+%\|[^|]*\| *\d+/(\d+) \[")
"""LeRobot's progress bar counts the steps of this run: `cfg.steps - the step it resumed from`."""


def append(out: Path, row: dict, name: str = RESULTS) -> None:
    """Appends one line under an exclusive lock (cells of several processes share the file) and fsyncs."""
    line = (json.dumps(row, sort_keys=False) + "\n").encode()
    fd = os.open(out / name, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def read(out: Path, name: str = RESULTS) -> list[dict]:
    """Every complete line; a line cut off by a crash (no newline, bad JSON) is ignored."""
    path = out / name
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def training_accuracies(train_log: str) -> tuple[float | None, float | None]:
    """(frame accuracy, discriminator accuracy) at the end of training: the mean over the last
    LAST_LOG_LINES log lines that carry each (`acc:` and `disc_acc:` from the policy's loss dict; D's
    accuracy exists only for POINT after its warm-up). None where no line carries it."""
    lines = LOG_LINE.findall(train_log)
    return _tail_mean(lines, ACC), _tail_mean(lines, DISC_ACC)


def disc_acc_curve(train_log: str, steps: int, log_freq: int) -> list[list[float]] | None:
    """[[step, D's accuracy], ...] from every log line that carries it, in step order. LeRobot logs every
    `log_freq` steps but prints the step rounded (`step:1K`), so each run's lines are counted from the step
    it started at: 0, or for a resumed run `steps` less its progress bar's total. A step logged twice (a
    run cut off after its last checkpoint, then resumed) keeps its later value. None where no line has it."""
    curve: dict[int, float] = {}
    for number, run in enumerate(train_log.split(START)[1:]):
        total = PROGRESS_TOTAL.search(run)
        if number and total is None:
            return None  # a resumed run without a progress bar: where it started is unknown
        start = steps - int(total.group(1)) if number else 0
        for k, line in enumerate(LOG_LINE.findall(run), 1):
            if m := DISC_ACC.search(line):
                curve[start + k * log_freq] = float(m.group(1))
    return [[step, curve[step]] for step in sorted(curve)] or None


def _tail_mean(lines: list[str], pattern: re.Pattern) -> float | None:
    values = [float(m.group(1)) for line in lines if (m := pattern.search(line))]
    tail = values[-LAST_LOG_LINES:]
    return round(sum(tail) / len(tail), 4) if tail else None
