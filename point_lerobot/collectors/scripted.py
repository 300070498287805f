"""Bulk demonstrations from a scripted expert: parallel workers each fill their own dataset shard with
LeRobot's writer, and LeRobot's `aggregate_datasets` merges the shards, since one writer tops out near
600 frames/s. Optional DART noise (Laskey et al. 2017, https://arxiv.org/abs/1703.09327).

Seeds: episode slot i tries `seed + i * SEED_STRIDE + j` for j = 0, 1, ... until the expert succeeds, and
the slots are split among workers in order, so the dataset depends on --seed and --episodes only (not on
--workers), and 100 episodes are the first 100 of 200.

Faults: a worker that dies (kill -9, the OOM killer) or fails is noticed within a second; the others stop
and finalize their shards, every complete shard is merged, and the run ends in a `DataError` naming the
worker. Workers die with the parent; what they finalized is merged by the next `--resume`.
"""

import ctypes
import multiprocessing as mp
import os
import queue as queue_module
import signal
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from point_lerobot.collectors import shards as shard_dir
from point_lerobot.collectors.world import make_env, open_world, schema_of
from point_lerobot.data.errors import DataError
from point_lerobot.data.recorder import EpisodeRecorder, check_features, check_root, recorded_seeds
from point_lerobot.data.schema import Frame, Schema
from point_lerobot.data.signals import GracefulSignals
from point_lerobot.envs.expert_rollout import Expert
from point_lerobot.envs.world import WorldSpec
from point_lerobot.seeds import SCRIPTED_START, SEED_STRIDE, check_demo_seeds

NOISE_STREAM = 7
"""Mixed into the episode seed for DART's noise generator, so noise never correlates with the layout."""
MAX_WORKERS_PER_CORE = 2
"""Each worker holds a world and LeRobot's writer (a few hundred MB); past two per core they only queue."""
POLL_S = 0.5
"""How often the parent looks for a worker that died without a word."""


@dataclass(frozen=True)
class ScriptedJob:
    env: str
    task: str
    episodes: int
    root: Path
    repo_id: str
    seed: int = SCRIPTED_START
    workers: int = 2
    image_size: int = 64
    view: str = "allo"
    video: bool = False
    mcap_dir: Path | None = None
    resume: bool = False
    noise: float = 0.0
    action_encoding: str = "id"
    """`onehot` writes `action` as a float32 one-hot vector (for ACT or diffusion); see data.schema."""


@dataclass
class Summary:
    kept: int = 0
    """Episodes this run added to the dataset, counted from the merged shards."""
    attempts: int = 0
    frames: int = 0
    seconds: float = 0.0
    merge_seconds: float = 0.0
    recovered: int = 0
    """Episodes of an interrupted earlier run merged by this --resume."""
    unfinished: list[Path] = field(default_factory=list)
    """Shards a killed worker left unreadable; kept in place, never deleted here."""
    interrupted: bool = False
    failures: list[str] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        return self.kept / self.attempts if self.attempts else 0.0


def max_workers() -> int:
    return MAX_WORKERS_PER_CORE * len(os.sched_getaffinity(0))


def check_job(job: ScriptedJob) -> None:
    """Every option a user can get wrong, before a process starts or a file is written."""
    if job.episodes < 1:
        raise DataError(f"--episodes must be >= 1. Got {job.episodes}.")
    if not 1 <= job.workers <= max_workers():
        raise DataError(
            f"--workers must be in [1, {max_workers()}] (two per usable core: each holds a world and a "
            f"dataset writer, and more only wait for a core). Got {job.workers}."
        )
    if not 0.0 <= job.noise <= 1.0 or not np.isfinite(job.noise):
        raise DataError(f"--noise must be a probability in [0, 1]. Got {job.noise}.")
    try:
        check_demo_seeds(job.seed, job.seed + SEED_STRIDE * job.episodes)
    except ValueError as e:
        raise DataError(str(e)) from None
    if job.mcap_dir is not None:
        if job.mcap_dir.exists() and not job.mcap_dir.is_dir():
            raise DataError(f"--mcap {job.mcap_dir} is a file; give a folder for the MCAP logs")
        try:
            job.mcap_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise DataError(f"--mcap {job.mcap_dir}: cannot create the folder ({e.strerror})") from None


def episode_seed(base: int, slot: int, attempt: int) -> int:
    return base + slot * SEED_STRIDE + attempt


def free_slots(base: int, seeds: list[int], count: int) -> list[int]:
    """The first `count` slots holding no recorded episode, so a --resume repeats no layout and fills the
    slots an interrupted run left behind."""
    used = {(s - base) // SEED_STRIDE for s in seeds if s >= base}
    slots, slot = [], 0
    while len(slots) < count:
        if slot not in used:
            slots.append(slot)
        slot += 1
    return slots


def split_slots(slots: list[int], workers: int) -> list[list[int]]:
    """Runs of slots in order, one per worker (none empty)."""
    sizes = [len(slots) // workers + (w < len(slots) % workers) for w in range(workers)]
    starts = np.cumsum([0, *sizes])
    return [slots[a:b] for a, b in zip(starts[:-1], starts[1:], strict=True) if b > a]


def check_action(action, n_actions: int) -> int:
    value = float(np.asarray(action).reshape(()))
    if not np.isfinite(value) or value != round(value) or not 0 <= value < n_actions:
        raise DataError(
            f"the expert returned action {action!r}; actions must be integers in [0, {n_actions - 1}]"
        )
    return int(value)


def roll_episode(
    env: gym.Env, expert: Expert, schema: Schema, recorder: EpisodeRecorder, seed: int, noise: float
) -> bool:
    """One episode into the recorder's buffer; DART: with probability `noise` a random action is executed
    while the expert's stays the label. Returns whether the episode was solved."""
    obs, info = env.reset(seed=seed)
    expert.reset()
    rng = np.random.default_rng([seed, NOISE_STREAM])
    n = env.action_space.n
    recorder.start(seed)
    while True:
        label = check_action(expert.act(), n)
        random_action, flip = int(rng.integers(n)), rng.random() < noise
        executed = random_action if flip else label
        next_obs, _, terminated, truncated, info = env.step(executed)
        recorder.add(
            Frame(
                schema.split_pixels(obs["pixels"]),
                obs["agent_pos"],
                label,
                executed,
                float(info["score"]),
                bool(info["is_success"]),
            )
        )
        obs = next_obs
        if terminated or truncated:
            return bool(info["is_success"])


def _recorder(world: WorldSpec, job: ScriptedJob, env: gym.Env, root: Path, mcap: Path | None):
    header = {
        "env": job.env,
        "task_id": job.task,
        "image_size": job.image_size,
        "view": job.view,
        "noise": job.noise,
        "collector": "scripted",
    }
    return EpisodeRecorder(
        root,
        job.repo_id,
        schema_of(world, env, job.view, job.action_encoding),
        int(env.metadata["render_fps"]),
        env.unwrapped.task_description,
        world.robot_type,
        video=job.video,
        mcap_path=mcap,
        log_header=header,
    )


def _die_with_parent(parent: int) -> None:
    """Linux sends the worker SIGTERM (which finalizes its shard) when the parent dies, even by kill -9."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: the worker checks os.getppid() between episodes instead
    if os.getppid() != parent:
        raise KeyboardInterrupt


def _worker(job: ScriptedJob, index: int, slots: list[int], shard: Path, mcap: Path | None, queue, parent):
    try:
        _die_with_parent(parent)
        world = open_world(job.env)
        env = make_env(world, job.task, job.image_size, job.view)
        expert = world.make_expert(env)
        with _recorder(world, job, env, shard, mcap) as recorder:
            for slot in slots:
                for attempt in range(SEED_STRIDE):
                    if os.getppid() != parent:
                        raise KeyboardInterrupt
                    seed = episode_seed(job.seed, slot, attempt)
                    solved = roll_episode(env, expert, recorder.schema, recorder, seed, job.noise)
                    recorder.keep() if solved else recorder.discard()
                    queue.put(("attempt", index, solved))
                    if solved:
                        break
                else:
                    raise DataError(
                        f"the expert failed {SEED_STRIDE} layouts in a row on {job.task}; giving up"
                    )
    except KeyboardInterrupt:
        pass
    except DataError as e:
        queue.put(("error", index, str(e)))
    except Exception as e:  # anything else is a bug or a machine fault: the user must hear of it
        queue.put(("error", index, f"worker {index} failed: {type(e).__name__}: {e}"))
    finally:
        if os.getppid() != parent:
            queue.cancel_join_thread()  # nobody reads any more: do not block exiting on a full pipe
        queue.put(("done", index, None))


@dataclass
class _Plan:
    root: Path
    parts: Path
    runs: list[list[int]]
    shards: list[Path]
    mcaps: list[Path | None]


def _plan(job: ScriptedJob) -> tuple[_Plan, Summary]:
    """Checks everything, merges what an interrupted run left (with --resume) and lays out the work."""
    check_job(job)
    world = open_world(job.env)
    env = make_env(world, job.task, job.image_size, job.view)  # a bad task, size or view fails here
    schema = schema_of(world, env, job.view, job.action_encoding)
    root = Path(job.root)
    check_root(root, job.resume)
    parts, summary = shard_dir.parts_dir(root), Summary()
    leftover = shard_dir.shards_in(parts)
    if leftover and not job.resume:
        raise DataError(
            f"{parts} holds {len(leftover)} dataset shard(s) of an interrupted run; --resume merges the "
            f"complete ones into {root} and continues"
        )
    if job.resume and root.exists():
        check_features(root, job.repo_id, schema.features(job.video))
    if leftover:
        complete = [s for s in leftover if shard_dir.is_complete(s)]
        for shard in complete:  # recorded with other options, it would not merge with this run's shards
            check_features(shard, job.repo_id, schema.features(job.video))
        summary.recovered = sum(shard_dir.shard_size(s)[0] for s in complete)
        summary.unfinished = [s for s in leftover if s not in complete]
        shard_dir.merge_shards(complete, root, job.repo_id)
    seeds = recorded_seeds(root, job.repo_id) if job.resume else []
    runs = split_slots(free_slots(job.seed, seeds, job.episodes), job.workers)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mcaps = [
        job.mcap_dir / f"{job.task}-{stamp}-part{w}.mcap" if job.mcap_dir else None for w in range(len(runs))
    ]
    taken = [m for m in mcaps if m is not None and m.exists()]
    if taken:
        raise DataError(f"--mcap: {taken[0]} already exists (a run started in the same second?); retry")
    return _Plan(root, parts, runs, shard_dir.new_shards(parts, stamp, len(runs)), mcaps), summary


def _spawn(job: ScriptedJob, plan: _Plan, queue) -> list:
    # fork: a worker starts in milliseconds with everything imported (spawn and forkserver re-import LeRobot
    # for ~4 s). The idle thread pools that importing torch and pyarrow leave behind trigger Python's
    # multi-threaded-fork warning; nothing in the parent holds a lock across the fork.
    ctx = mp.get_context("fork")
    procs = [
        ctx.Process(target=_worker, args=(job, w, run, shard, mcap, queue, os.getpid()))
        for w, (run, shard, mcap) in enumerate(zip(plan.runs, plan.shards, plan.mcaps, strict=True))
    ]  # not daemons: video encoding may fork
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "This process .* is multi-threaded", DeprecationWarning)
        for p in procs:
            p.start()
    return procs


def _death(plan: _Plan, w: int, exitcode: int, kept: int) -> str:
    how = f"signal {signal.Signals(-exitcode).name}" if exitcode < 0 else f"exit code {exitcode}"
    if exitcode == -signal.SIGKILL:
        how += " (kill -9 or the out-of-memory killer)"
    slots = plan.runs[w]
    lost = f"the {kept} episode(s) it had kept were in its unfinished shard {plan.shards[w]}"
    mcap = plan.mcaps[w]
    where = (
        f"; they are in its MCAP log: python -m collect.convert {mcap} --root {plan.root} --resume"
        if mcap
        else " and are lost (record with --mcap to keep a copy)"
    )
    return f"worker {w} (episode slots {slots[0]}-{slots[-1]}) died by {how}: {lost}{where}"


def _follow(procs: list, queue, plan: _Plan, summary: Summary, bar) -> None:
    """Progress until every worker is done; returns early when one fails or dies."""
    done: set[int] = set()
    kept = [0] * len(procs)

    def handle(kind: str, w: int, value) -> None:
        if kind == "done":
            done.add(w)
        elif kind == "error":
            summary.failures.append(value)
        else:
            summary.attempts += 1
            kept[w] += bool(value)
            bar.update(int(bool(value)))
            bar.set_postfix(attempts=summary.attempts, success=f"{sum(kept) / summary.attempts:.0%}")

    while len(done) < len(procs) and not summary.failures:
        try:
            handle(*queue.get(timeout=POLL_S))
            continue
        except queue_module.Empty:
            pass
        exited = [w for w, p in enumerate(procs) if w not in done and p.exitcode is not None]
        if exited:
            _drain(queue, handle)  # a worker's last words arrive before its exit is seen
            for w in exited:
                if w not in done:
                    summary.failures.append(_death(plan, w, procs[w].exitcode, kept[w]))


def _drain(queue, handle) -> None:
    while True:
        try:
            handle(*queue.get_nowait())
        except queue_module.Empty:
            return


def _stop(procs: list, queue, summary: Summary) -> None:
    """SIGTERM to those still running (each finalizes its shard), then wait for all."""
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=120)
        if p.is_alive():
            p.kill()
            p.join()

    def count(kind: str, _w: int, _value) -> None:
        summary.attempts += kind == "attempt"

    _drain(queue, count)


def _merge(job: ScriptedJob, plan: _Plan, summary: Summary) -> None:
    """Counts what the shards hold (the queue misses episodes kept while stopping), then merges them."""
    sizes = [shard_dir.shard_size(s) for s in plan.shards if shard_dir.is_complete(s)]
    summary.kept, summary.frames = sum(e for e, _ in sizes), sum(f for _, f in sizes)
    start = time.perf_counter()
    shard_dir.merge_shards(plan.shards, plan.root, job.repo_id)
    summary.merge_seconds = time.perf_counter() - start
    shard_dir.remove_if_empty(plan.parts)


def collect_scripted(job: ScriptedJob, progress: bool = True) -> Summary:
    """Fills `job.root` with `job.episodes` successful expert episodes; see the module docstring."""
    from tqdm import tqdm

    plan, summary = _plan(job)
    start = time.perf_counter()
    queue = mp.get_context("fork").Queue()
    procs = _spawn(job, plan, queue)
    signals = GracefulSignals()  # SIGTERM too: stop the workers, then merge what they kept
    signals.install()
    bar = tqdm(
        total=job.episodes, unit="ep", desc=job.task, disable=None if progress else True, dynamic_ncols=True
    )
    try:
        _follow(procs, queue, plan, summary, bar)
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        bar.close()
        _stop(procs, queue, summary)
        signals.uninstall()
    _merge(job, plan, summary)
    summary.seconds = time.perf_counter() - start
    if summary.failures:
        raise DataError(f"{summary.failures[0]} (kept {summary.kept} episodes in {plan.root})")
    return summary
