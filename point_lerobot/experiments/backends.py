"""Where cells run: a local pool (threads that each wait on one cell's subprocesses) or Ray tasks with
`num_cpus`/`num_gpus` resources on a cluster or a local Ray. Both run the same functions and hand back
each task's result or its exception as it finishes; neither schedules anything Ray or the OS would not."""

import os
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

Job = tuple[Any, Callable[..., Any], tuple]
"""(key, function, arguments)."""


@dataclass
class Resources:
    cpus_per_cell: int
    gpus_per_cell: float
    total_cpus: int
    where: str


def usable_cores() -> int:
    """The cores this process may use, or fewer when OMP_NUM_THREADS says so (on a shared machine)."""
    cores = len(os.sched_getaffinity(0))
    limit = os.environ.get("OMP_NUM_THREADS", "")
    return min(cores, int(limit)) if limit.isdigit() and int(limit) > 0 else cores


class LocalBackend:
    """`parallel` cells at once on this machine; each cell's commands get cpus_per_cell OpenMP threads, the
    usable cores split among the cells unless given."""

    def __init__(self, parallel: int, cpus_per_cell: int | None = None, gpus_per_cell: float = 0.0):
        total = usable_cores()
        self.parallel = parallel
        self.resources = Resources(
            cpus_per_cell or max(1, total // parallel),
            gpus_per_cell,
            total,
            f"this machine ({total} core{'s' * (total != 1)})",
        )

    def map(self, jobs: list[Job]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        pool = ThreadPoolExecutor(max_workers=self.parallel)
        futures = {pool.submit(fn, *args): key for key, fn, args in jobs}
        try:
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    error = future.exception()
                    yield futures[future], None if error else future.result(), error
        finally:
            for future in futures:
                future.cancel()
            pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        pass


class RayBackend:
    """Each job a Ray task with `num_cpus=cpus_per_cell, num_gpus=gpus_per_cell`; Ray decides where and
    when. `address=None` starts a local Ray (with `num_cpus` CPUs, default all)."""

    def __init__(
        self,
        parallel: int,
        address: str | None = None,
        num_cpus: int | None = None,
        cpus_per_cell: int | None = None,
        gpus_per_cell: float | None = None,
        device: str = "auto",
    ):
        import ray

        self.ray = ray
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=True)
        cluster = ray.cluster_resources()
        total, gpus = int(cluster.get("CPU", 1)), cluster.get("GPU", 0)
        if gpus_per_cell is None:
            gpus_per_cell = 0.0 if device == "cpu" or (device == "auto" and not gpus) else 1.0
        where = f"Ray at {address}" if address else "a local Ray"
        self.parallel = parallel
        self.resources = Resources(
            cpus_per_cell or max(1, total // parallel),
            gpus_per_cell,
            total,
            f"{where} ({total} CPUs, {gpus:g} GPUs)",
        )

    def map(self, jobs: list[Job]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        ray = self.ray
        r = self.resources
        refs = {}
        for key, fn, args in jobs:
            task = ray.remote(num_cpus=r.cpus_per_cell, num_gpus=r.gpus_per_cell, max_retries=0)(fn)
            refs[task.remote(*args)] = key
        pending = list(refs)
        try:
            while pending:
                finished, pending = ray.wait(pending, num_returns=1)
                for ref in finished:
                    try:
                        yield refs[ref], ray.get(ref), None
                    except ray.exceptions.RayTaskError as e:
                        yield refs[ref], None, e.cause if isinstance(e.cause, BaseException) else e
                    except ray.exceptions.RayError as e:
                        yield refs[ref], None, e
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        self.ray.shutdown()
