"""An episode recorder on LeRobot's own writer: episodes are buffered, then kept (LeRobot's
`add_frame`/`save_episode`) or discarded, each event also appended to an optional MCAP log; the
dataset is finalized on normal exit, Ctrl-C and SIGTERM."""

from pathlib import Path

from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from point_lerobot.data.errors import DataError
from point_lerobot.data.integrity import REBUILD, check_dataset_files
from point_lerobot.data.mcap_log import DISCARD, KEEP, START, McapLogWriter
from point_lerobot.data.quiet import silence_libraries, video_backend
from point_lerobot.data.schema import EPISODE_SEED, Frame, Schema
from point_lerobot.data.signals import GracefulSignals

IMAGE_WRITER_THREADS = 2
"""PNG encoding overlaps the next frames' bookkeeping (measured in benchmarks/collect_speed.py)."""


def check_root(root: Path, resume: bool) -> None:
    """A root that exists is only ever appended to, only when asked (--resume), and only when intact."""
    if root.exists() and not resume:
        raise DataError(
            f"dataset root {root} already exists; pass --resume to append to it or pick a new --root"
        )
    if resume and root.exists() and not (root / "meta" / "info.json").is_file():
        raise DataError(f"--resume: {root} exists but is not a LeRobot dataset (no meta/info.json)")
    if resume and root.exists():
        check_dataset(root, "--resume")


def check_dataset(root: Path, action: str) -> None:
    """A damaged dataset is named with its first bad file before LeRobot, which would look for a Hub copy."""
    problems = check_dataset_files(root)
    if problems:
        more = f" ({len(problems) - 1} more: `python -m collect.validate {root}`)" if problems[1:] else ""
        raise DataError(f"{action}: {problems[0]}; {REBUILD}{more}")


def check_features(root: Path, repo_id: str, features: dict) -> None:
    """Resuming must not mix schemas: same keys, dtypes and shapes as the new episodes."""
    check_dataset(root, "--resume")
    existing = LeRobotDatasetMetadata(repo_id, root=root).features
    for key, ft in features.items():
        if key not in existing:
            raise DataError(f"--resume: {root} has no feature {key!r}; it was recorded with other options")
        have = existing[key]
        if have["dtype"] != ft["dtype"] or tuple(have["shape"]) != tuple(ft["shape"]):
            raise DataError(
                f"--resume: feature {key!r} in {root} is {have['dtype']} {tuple(have['shape'])}, "
                f"the new episodes would be {ft['dtype']} {tuple(ft['shape'])} "
                "(check --image-size, --view and --video)"
            )


def recorded_seeds(root: Path, repo_id: str) -> list[int]:
    """Every episode's seed in an existing dataset (empty when there is none)."""
    if not (root / "meta" / "info.json").is_file():
        return []
    check_dataset(root, "reading episode seeds")
    ds = LeRobotDataset(repo_id, root=root, video_backend=video_backend())
    if EPISODE_SEED not in ds.features:
        return []
    return sorted({int(s) for s in ds.hf_dataset.select_columns([EPISODE_SEED])[EPISODE_SEED]})


class EpisodeRecorder:
    """Records episodes into `root` (created on the first keep, or resumed) and into an MCAP log.

    Use as a context manager: leaving it, however, finalizes the dataset and closes the log.
    """

    def __init__(
        self,
        root: str | Path,
        repo_id: str,
        schema: Schema,
        fps: int,
        task: str,
        robot_type: str,
        video: bool = False,
        resume: bool = False,
        mcap_path: str | Path | None = None,
        log_header: dict | None = None,
    ):
        self.root, self.repo_id, self.schema = Path(root), repo_id, schema
        self.fps, self.task, self.robot_type, self.video, self.resume = fps, task, robot_type, video, resume
        self.features = schema.features(video)
        check_root(self.root, resume)
        if resume and self.root.exists():
            check_features(self.root, repo_id, self.features)
        silence_libraries()
        self._dataset: LeRobotDataset | None = None
        header = {
            **(log_header or {}),
            "fps": fps,
            "task": task,
            "robot_type": robot_type,
            "schema": schema.to_dict(),
        }
        self._log = McapLogWriter(mcap_path, header) if mcap_path else None
        self._signals = GracefulSignals()
        self._frames: list[Frame] = []
        self._seed: int | None = None
        self._log_episode = -1
        self.kept = 0

    def __enter__(self) -> "EpisodeRecorder":
        self._signals.install()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.close()
        finally:
            self._signals.uninstall()

    @property
    def num_episodes(self) -> int:
        """Episodes in the dataset, those there before a --resume included."""
        if self._dataset is not None:
            return self._dataset.meta.total_episodes
        if self.root.exists():
            return LeRobotDatasetMetadata(self.repo_id, root=self.root).total_episodes
        return 0

    @property
    def frames(self) -> int:
        return len(self._frames)

    def start(self, seed: int) -> None:
        """Begin an episode drawn with `env.reset(seed=seed)`; an unfinished one is discarded."""
        if self._seed is not None:
            self.discard()
        self._seed, self._frames = int(seed), []
        self._log_episode += 1
        if self._log is not None:
            self._log.event(START, self._log_episode, seed=self._seed)

    def add(self, frame: Frame) -> None:
        if self._seed is None:
            raise RuntimeError("call start() before add()")
        if self._log is not None:
            self._log.frame(self._log_episode, len(self._frames), frame)
        self._frames.append(frame)

    def keep(self) -> int:
        """Saves the episode into the dataset, then marks it kept in the log; returns its index."""
        if self._seed is None or not self._frames:
            raise DataError("nothing to keep: the episode has no frames")
        with self._signals.critical():
            dataset = self._open()
            for frame in self._frames:
                dataset.add_frame(self.schema.dataset_frame(frame, self._seed, self.task))
            dataset.save_episode()
            if self._log is not None:
                self._log.event(KEEP, self._log_episode, frames=len(self._frames))
            self.kept += 1
            self._seed, self._frames = None, []
        return dataset.meta.total_episodes - 1

    def discard(self) -> None:
        if self._seed is not None and self._log is not None:
            self._log.event(DISCARD, self._log_episode)
        self._seed, self._frames = None, []

    def _open(self) -> LeRobotDataset:
        if self._dataset is None:
            backend = video_backend()
            if self.root.exists():
                self._dataset = LeRobotDataset.resume(
                    self.repo_id,
                    root=self.root,
                    video_backend=backend,
                    image_writer_threads=IMAGE_WRITER_THREADS,
                )
            else:
                self._dataset = LeRobotDataset.create(
                    self.repo_id,
                    self.fps,
                    self.features,
                    root=self.root,
                    robot_type=self.robot_type,
                    use_videos=self.video,
                    video_backend=backend,
                    image_writer_threads=IMAGE_WRITER_THREADS,
                )
        return self._dataset

    def close(self) -> None:
        with self._signals.critical():
            if self._seed is not None:
                self.discard()
            if self._dataset is not None:
                self._dataset.finalize()
                self._dataset = None
            if self._log is not None:
                self._log.close()
