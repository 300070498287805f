"""Rebuilds a LeRobot dataset from MCAP logs: every complete kept episode, in log order, through the same
recorder (so the same schema and writer) as a live collection."""

from dataclasses import dataclass, field
from pathlib import Path

from point_lerobot.data.errors import DataError
from point_lerobot.data.mcap_log import LogReport, read_log
from point_lerobot.data.recorder import EpisodeRecorder, check_root
from point_lerobot.data.schema import Schema


@dataclass
class ConvertSummary:
    episodes: int = 0
    frames: int = 0
    reports: list[LogReport] = field(default_factory=list)


def _same_recording(first: dict, other: dict, path: Path) -> None:
    for key in ("fps", "schema", "task", "robot_type"):
        if first.get(key) != other.get(key):
            raise DataError(
                f"{path} was recorded with another {key} than the first log; convert them separately"
            )


def convert_logs(
    paths: list[str | Path], root: str | Path, repo_id: str, video: bool = False, resume: bool = False
) -> ConvertSummary:
    root = Path(root)
    check_root(root, resume)
    paths = [Path(p) for p in paths]
    summary = ConvertSummary()
    recorder: EpisodeRecorder | None = None
    first: dict | None = None
    try:
        for path in paths:
            report = LogReport(path)
            summary.reports.append(report)
            for episode in read_log(path, report):
                if recorder is None:
                    first = report.header
                    recorder = EpisodeRecorder(
                        root,
                        repo_id,
                        Schema.from_dict(first["schema"]),
                        int(first["fps"]),
                        first["task"],
                        first["robot_type"],
                        video=video,
                        resume=resume,
                    ).__enter__()
                _same_recording(first, report.header, path)
                recorder.start(episode.seed)
                for frame in episode.frames:
                    recorder.add(frame)
                recorder.keep()
                summary.episodes += 1
                summary.frames += len(episode.frames)
    finally:
        if recorder is not None:
            recorder.__exit__(None, None, None)
    return summary
