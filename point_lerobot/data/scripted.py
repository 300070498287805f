"""Bulk demonstrations from a scripted expert: parallel workers each fill their own dataset shard with
LeRobot's writer, and LeRobot's `aggregate_datasets` merges the shards, since one writer tops out near
600 frames/s. Optional DART noise (Laskey et al. 2017, https://arxiv.org/abs/1703.09327).

Seeds: episode slot i tries `seed + i * SEED_STRIDE + j` for j = 0, 1, ... until the expert succeeds, and
the slots are split among workers in order, so the dataset depends on --seed and --episodes only (not on
--workers), and 100 episodes are the first 100 of 200.
"""

import multiprocessing as mp
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from point_lerobot.data.env_table import EnvEntry, Expert, get_env
from point_lerobot.data.errors import DataError
from point_lerobot.data.quiet import silence_libraries
from point_lerobot.data.recorder import EpisodeRecorder, check_features, check_root, recorded_seeds
from point_lerobot.data.schema import Frame, Schema
from point_lerobot.data.signals import GracefulSignals

DEFAULT_SEED = 100_000
SEED_STRIDE = 1000
"""Seeds per episode slot; also the most attempts one slot may take before collection gives up."""
EVAL_SEEDS = range(1000, DEFAULT_SEED)
"""Reserved for evaluation: lerobot-eval seeds episode i with 1000 + i, so demos never start there."""
NOISE_STREAM = 7
"""Mixed into the episode seed for DART's noise generator, so noise never correlates with the layout."""


@dataclass(frozen=True)
class ScriptedJob:
    env: str
    task: str
    episodes: int
    root: Path
    repo_id: str
    seed: int = DEFAULT_SEED
    workers: int = 2
    image_size: int = 64
    view: str = "allo"
    video: bool = False
    mcap_dir: Path | None = None
    resume: bool = False
    noise: float = 0.0


@dataclass
class Summary:
    kept: int = 0
    attempts: int = 0
    frames: int = 0
    seconds: float = 0.0
    merge_seconds: float = 0.0
    interrupted: bool = False
    failures: list[str] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        return self.kept / self.attempts if self.attempts else 0.0


def check_job(job: ScriptedJob) -> None:
    if job.episodes < 1:
        raise DataError(f"--episodes must be >= 1. Got {job.episodes}.")
    if job.workers < 1:
        raise DataError(f"--workers must be >= 1. Got {job.workers}.")
    if not 0.0 <= job.noise <= 1.0 or not np.isfinite(job.noise):
        raise DataError(f"--noise must be a probability in [0, 1]. Got {job.noise}.")
    if job.seed < EVAL_SEEDS.stop:
        raise DataError(
            f"--seed must be >= {EVAL_SEEDS.stop}: seeds {EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1} are kept "
            f"for evaluation (lerobot-eval seeds episode i with 1000 + i). Got {job.seed}."
        )


def episode_seed(base: int, slot: int, attempt: int) -> int:
    return base + slot * SEED_STRIDE + attempt


def first_free_slot(base: int, seeds: list[int]) -> int:
    """The first slot above every recorded seed at or past `base`, so a --resume never repeats a layout."""
    above = [s for s in seeds if s >= base]
    return (max(above) - base) // SEED_STRIDE + 1 if above else 0


def split_slots(first: int, count: int, workers: int) -> list[range]:
    """Contiguous runs of slots in order, one per worker; concatenated they are [first, first + count)."""
    sizes = [count // workers + (w < count % workers) for w in range(workers)]
    starts = np.cumsum([first, *sizes])
    return [range(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:], strict=True) if b > a]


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


def _make(entry: EnvEntry, job: ScriptedJob) -> tuple[gym.Env, Schema]:
    env = entry.make_env(job.task, job.image_size, job.view)
    return env, entry.schema(env, job.view)


def _recorder(
    entry: EnvEntry, job: ScriptedJob, env: gym.Env, schema: Schema, root: Path, mcap: Path | None
) -> EpisodeRecorder:
    header = {
        "env": job.env,
        "task_id": job.task,
        "image_size": job.image_size,
        "view": job.view,
        "noise": job.noise,
        "collector": "scripted",
    }
    fps = int(env.metadata["render_fps"])
    return EpisodeRecorder(
        root,
        job.repo_id,
        schema,
        fps,
        env.unwrapped.task_description,
        entry.robot_type,
        video=job.video,
        mcap_path=mcap,
        log_header=header,
    )


def _worker(job: ScriptedJob, slots: range, shard: Path, mcap: Path | None, queue) -> None:
    entry = get_env(job.env)
    try:
        env, schema = _make(entry, job)
        expert = entry.make_expert(env)
        with _recorder(entry, job, env, schema, shard, mcap) as recorder:
            for slot in slots:
                for attempt in range(SEED_STRIDE):
                    solved = roll_episode(
                        env, expert, schema, recorder, episode_seed(job.seed, slot, attempt), job.noise
                    )
                    frames = recorder.frames
                    if solved:
                        recorder.keep()
                    else:
                        recorder.discard()
                    queue.put(("attempt", solved, frames))
                    if solved:
                        break
                else:
                    raise DataError(
                        f"the expert failed {SEED_STRIDE} layouts in a row on {job.task}; giving up"
                    )
    except KeyboardInterrupt:
        pass
    except DataError as e:
        queue.put(("error", str(e), 0))
    finally:
        queue.put(("done", False, 0))


def _shards(parts: Path, count: int) -> list[Path]:
    return [parts / f"part-{w:03d}" for w in range(count)]


def _finished(shard: Path) -> bool:
    return (shard / "meta" / "info.json").is_file() and any((shard / "data").rglob("*.parquet"))


def merge_shards(shards: list[Path], root: Path, repo_id: str, resume: bool) -> None:
    """Shards (and the dataset being resumed) into `root` with LeRobot's aggregate_datasets; the old root is
    replaced only once the merged one is complete."""
    from lerobot.datasets.aggregate import aggregate_datasets

    silence_libraries()
    shards = [s for s in shards if _finished(s)]
    if not shards:
        return
    sources = ([root] if resume and root.exists() else []) + shards
    if len(sources) == 1:
        shutil.move(str(sources[0]), str(root))
        return
    target = root.parent / f".{root.name}.merging"
    shutil.rmtree(target, ignore_errors=True)
    # Shards are written once each, not appended and rewritten (LeRobot re-embeds every PNG it rewrites).
    aggregate_datasets(
        [repo_id] * len(sources), repo_id, roots=sources, aggr_root=target, concatenate_data=False
    )
    if root.exists():
        old = root.parent / f".{root.name}.replaced"
        root.rename(old)
        target.rename(root)
        shutil.rmtree(old)
    else:
        target.rename(root)


def collect_scripted(job: ScriptedJob, progress: bool = True) -> Summary:
    """Fills `job.root` with `job.episodes` successful expert episodes; see the module docstring."""
    from tqdm import tqdm

    check_job(job)
    entry = get_env(job.env)
    schema = _make(entry, job)[1]  # a bad task, image size or view fails here, before any process starts
    root = Path(job.root)
    check_root(root, job.resume)
    if job.resume and root.exists():
        check_features(root, job.repo_id, schema.features(job.video))
    first = first_free_slot(job.seed, recorded_seeds(root, job.repo_id) if job.resume else [])
    runs = split_slots(first, job.episodes, job.workers)
    parts = root.parent / f".{root.name}.parts"
    if parts.exists():
        raise DataError(
            f"{parts} is left from an interrupted run; remove it (its logs are in --mcap) and retry"
        )
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mcaps = [
        job.mcap_dir / f"{job.task}-{stamp}-part{w}.mcap" if job.mcap_dir else None for w in range(len(runs))
    ]
    shards = _shards(parts, len(runs))
    summary, start = Summary(), time.perf_counter()
    # fork: a worker starts in milliseconds with everything imported (spawn and forkserver re-import LeRobot
    # for ~4 s). The idle thread pools that importing torch and pyarrow leave behind trigger Python's
    # multi-threaded-fork warning; nothing in the parent holds a lock across the fork.
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(job, r, s, m, queue))
        for r, s, m in zip(runs, shards, mcaps, strict=True)
    ]  # not daemons: video encoding may fork
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "This process .* is multi-threaded", DeprecationWarning)
        for p in procs:
            p.start()
    signals = GracefulSignals()  # SIGTERM too: stop the workers, then merge what they kept
    signals.install()
    bar = tqdm(
        total=job.episodes,
        unit="ep",
        desc=f"{job.task}",
        disable=None if progress else True,
        dynamic_ncols=True,
    )
    running = len(procs)
    try:
        while running:
            kind, value, frames = queue.get()
            if kind == "done":
                running -= 1
            elif kind == "error":
                summary.failures.append(value)
            else:
                summary.attempts += 1
                if value:
                    summary.kept += 1
                    summary.frames += frames
                    bar.update(1)
                bar.set_postfix(attempts=summary.attempts, success=f"{summary.success_rate:.0%}")
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        for p in procs:
            if p.is_alive() and (summary.interrupted or running):
                p.terminate()  # SIGTERM: the worker finalizes its shard
        bar.close()
        for p in procs:
            p.join()
        signals.uninstall()
    merge_start = time.perf_counter()
    merge_shards(shards, root, job.repo_id, job.resume)
    summary.merge_seconds = time.perf_counter() - merge_start
    shutil.rmtree(parts, ignore_errors=True)
    summary.seconds = time.perf_counter() - start
    if summary.failures:
        raise DataError(summary.failures[0] + f" (kept {summary.kept} episodes in {root})")
    return summary
