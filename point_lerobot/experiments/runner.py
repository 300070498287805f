"""`run`: every cell of a grid that is not done yet, datasets first (each collected once and shared), then
the cells, on the chosen backend; one line per cell start and end, a progress bar and the time left.

A failed cell does not stop the others: the run goes on and exits 1 at the end, naming every failed cell
and its log. A cell is done when all its results lines exist, so rerunning the same command resumes.
"""

import fcntl
import fnmatch
import os
import shutil
import sys
import time
from pathlib import Path

from tqdm import tqdm

from point_lerobot.experiments import results
from point_lerobot.experiments.backends import LocalBackend, RayBackend
from point_lerobot.experiments.cell import (
    allow_commands,
    collect,
    dataset_paths,
    run_cell,
    say,
    stop_commands,
    summary,
)
from point_lerobot.experiments.grid import Grid

EXIT_FAILED, EXIT_INTERRUPTED = 1, 130


class DirectoryBusy(RuntimeError):
    """Another `run` holds the output folder."""


def lock(out: Path) -> int:
    """An exclusive lock on DIR for this process (released by the OS however the process ends)."""
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise DirectoryBusy(f"another `run` is using {out}; wait for it or stop it first") from None
    return fd


def pending_cells(grid: Grid, out: Path) -> list:
    done: dict[str, set[str]] = {}
    for row in results.read(out):
        done.setdefault(row.get("cell"), set()).add(row.get("setting"))
    return [c for c in grid.cells if not {s.name for s in c.evals} <= done.get(c.id, set())]


def only_cells(cells: list, patterns: list[str]) -> list:
    """The cells matching any of the glob patterns, in grid order; every cell when there are none."""
    if not patterns:
        return cells
    return [c for c in cells if any(fnmatch.fnmatchcase(c.id, p) for p in patterns)]


def first_cells(cells: list, patterns: list[str]) -> list:
    """The cells matching the glob patterns first (in pattern order), then the rest in grid order."""
    chosen = []
    for pattern in patterns:
        chosen += [c for c in cells if fnmatch.fnmatchcase(c.id, pattern) and c not in chosen]
    return chosen + [c for c in cells if c not in chosen]


def run(
    grid: Grid,
    out: Path,
    backend: str = "local",
    parallel: int = 1,
    ray_address: str | None = None,
    ray_num_cpus: int | None = None,
    cpus_per_cell: int | None = None,
    gpus_per_cell: float | None = None,
    first: list[str] | None = None,
    only: list[str] | None = None,
) -> int:
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    fd = lock(out)
    try:
        pending = first_cells(only_cells(pending_cells(grid, out), only or []), first or [])
        if not pending:
            chosen = f"the {', '.join(only)} cells" if only else f"all {len(grid.cells)} cells"
            print(f"{chosen} of grid '{grid.name}' are done in {out}; nothing to run")
            return 0
        _keep_grid(grid, out)
        if backend == "ray":
            pool = RayBackend(
                parallel, ray_address, ray_num_cpus, cpus_per_cell, gpus_per_cell, _device(grid)
            )
        else:
            pool = LocalBackend(parallel, cpus_per_cell, gpus_per_cell or 0.0)
        allow_commands()  # a caller's earlier run in this process may have been interrupted
        try:
            return _run(grid, out, pool, pending)
        except KeyboardInterrupt:
            stop_commands()
            raise
        finally:
            pool.close()
    finally:
        os.close(fd)


def _device(grid: Grid) -> str:
    return grid.cells[0].train.device


def _keep_grid(grid: Grid, out: Path) -> None:
    """DIR/grid.toml: the grid as first run; later runs say when the file has changed since."""
    kept = out / "grid.toml"
    if not kept.exists():
        shutil.copyfile(grid.path, kept)
    elif kept.read_text() != grid.path.read_text():
        say(
            f"note: {grid.path} differs from the {kept} this folder was started with; cells are matched by id"
        )


def _run(grid: Grid, out: Path, pool, pending: list) -> int:
    r = pool.resources
    started = time.perf_counter()
    print(
        f"grid '{grid.name}': {len(pending)} of {len(grid.cells)} cells to run in {out} on {r.where}, "
        f"{r.cpus_per_cell} CPU threads and {r.gpus_per_cell:g} GPUs per cell",
        flush=True,
    )
    failures: list[str] = []
    datasets = list(dict.fromkeys(c.dataset for c in pending))
    missing = [d for d in datasets if not dataset_paths(out, d)[1].is_file()]
    broken = set()
    for dataset, _, error in pool.map([(d, collect, (out, d, r.cpus_per_cell)) for d in missing]):
        if error:
            failures.append(_describe(error, f"dataset {dataset.key}"))
            broken.add(dataset)
        else:
            say(f"dataset {dataset.key} ready")
    runnable = [c for c in pending if c.dataset not in broken]
    failures += [f"cell {c.id}: its dataset failed" for c in pending if c.dataset in broken]
    bar = tqdm(total=len(runnable), unit="cell", desc=f"grid {grid.name}", file=sys.stderr, disable=None)
    durations: list[float] = []
    try:
        jobs = [(c, run_cell, (out, c, r.cpus_per_cell)) for c in runnable]
        for finished, (cell, outcome, error) in enumerate(pool.map(jobs), start=1):
            bar.update(1)
            if not error:
                durations.append(outcome[1])
            # cells run `parallel` at a time: the mean cell time over that, for the cells still to finish
            mean = sum(durations) / len(durations) if durations else 0.0
            left = mean * (len(runnable) - finished) / min(pool.parallel, max(1, len(runnable) - finished))
            progress = f"({finished}/{len(runnable)} cells, about {left / 60:.1f} min left)"
            if error:
                failures.append(_describe(error, f"cell {cell.id}"))
                say(f"FAILED {failures[-1]} {progress}")
            else:
                rows, seconds = outcome
                say(f"done {cell.id} in {seconds / 60:.1f} min: {summary(rows)} {progress}")
    finally:
        bar.close()
    minutes = (time.perf_counter() - started) / 60
    if failures:
        for failure in failures:
            print(f"error: {failure}", file=sys.stderr)
        print(f"{len(failures)} of {len(pending)} cells failed in {minutes:.1f} min; rerun to retry them")
        return EXIT_FAILED
    left = len(pending_cells(grid, out))  # `--only` may have run a few of the grid's cells
    if left:
        print(f"{len(runnable)} cells done in {minutes:.1f} min; {left} of the {len(grid.cells)} cells of "
              f"grid '{grid.name}' still to run; see {out}")  # fmt: skip
    else:
        print(f"all {len(grid.cells)} cells of grid '{grid.name}' done in {minutes:.1f} min; see {out}")
    return 0


def _describe(error: BaseException, what: str) -> str:
    message = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    return message if message.startswith(what) else f"{what}: {type(error).__name__}: {message}"
