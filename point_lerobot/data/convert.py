"""Rebuilds a LeRobot dataset from MCAP logs: every intact kept episode, in log order, through the same
recorder (so the same schema and writer) as a live collection.

Every log's header is checked before anything is written, and an episode whose seed is already in the
dataset (a log given twice, or converted before with --resume) is skipped, so converting again is safe.
"""

from dataclasses import dataclass, field
from pathlib import Path

from point_lerobot.data.errors import DataError
from point_lerobot.data.mcap_log import LogReport, read_header, read_log
from point_lerobot.data.recorder import EpisodeRecorder, check_root, recorded_seeds
from point_lerobot.data.schema import Schema


@dataclass
class ConvertSummary:
    episodes: int = 0
    frames: int = 0
    skipped: int = 0
    """Episodes left out because their seed was already in the dataset."""
    reports: list[LogReport] = field(default_factory=list)


HEADER_FIELDS = ("fps", "schema", "task", "robot_type")


def _same_recording(first: dict, other: dict, path: Path) -> None:
    for key in HEADER_FIELDS:
        if key not in other:
            raise DataError(f"{path}'s header has no {key!r}; nothing was written")
        if first.get(key) != other.get(key):
            raise DataError(
                f"{path} was recorded with another {key} than the first log; convert them separately; "
                "nothing was written"
            )


def convert_logs(
    paths: list[str | Path], root: str | Path, repo_id: str, video: bool = False, resume: bool = False
) -> ConvertSummary:
    root = Path(root)
    check_root(root, resume)
    paths = [Path(p) for p in paths]
    headers = [read_header(p) for p in paths]
    for path, header in zip(paths, headers, strict=True):
        _same_recording(headers[0], header, path)
    seen = set(recorded_seeds(root, repo_id)) if resume else set()
    first = headers[0]
    summary = ConvertSummary()
    recorder = EpisodeRecorder(
        root,
        repo_id,
        Schema.from_dict(first["schema"]),
        int(first["fps"]),
        first["task"],
        first["robot_type"],
        video=video,
        resume=resume,
    )
    with recorder:
        try:
            for path in paths:
                report = LogReport(path)
                summary.reports.append(report)
                for episode in read_log(path, report):
                    if episode.seed in seen:
                        summary.skipped += 1
                        continue
                    recorder.start(episode.seed)
                    for frame in episode.frames:
                        recorder.add(frame)
                    recorder.keep()
                    seen.add(episode.seed)
                    summary.episodes += 1
                    summary.frames += len(episode.frames)
        except DataError as e:
            raise DataError(f"{e} ({summary.episodes} episodes were written to {root} before this)") from None
    return summary
