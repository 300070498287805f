"""Checks that every file LeRobot's loader and trainer read is there and finished, without LeRobot: its
loader takes a missing or cut-off local file for a Hub copy to download, and offline it fails with
`OfflineModeIsEnabled` instead of naming the file."""

import json
from pathlib import Path

import pyarrow.parquet as pq

INFO, STATS, TASKS, EPISODES = "meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes"
REBUILD = "rebuild the dataset from its MCAP logs with `python -m collect.convert LOGS --root NEW_DIR`"
INFO_FIELDS = ("codebase_version", "fps", "features", "total_episodes", "total_frames", "data_path")
STATS_FIELDS = ("min", "max", "mean", "std")


def read_info(root: Path) -> dict | None:
    """meta/info.json when it reads as a JSON object, else None."""
    try:
        info = json.loads((root / INFO).read_text())
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None


def _json(path: Path, problems: list[str]) -> dict | None:
    if not path.is_file():
        problems.append(f"{path} is missing")
        return None
    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError):
        value = None
    if not isinstance(value, dict):
        problems.append(f"{path} is not a JSON object (cut off while it was written?)")
        return None
    return value


def _rows(path: Path, problems: list[str]) -> int | None:
    """Rows of a parquet file from its footer, the part a writer killed before finalize never writes."""
    if not path.is_file():
        problems.append(f"{path} is missing")
        return None
    try:
        return pq.read_metadata(path).num_rows
    except Exception as e:  # pyarrow's ArrowInvalid or OSError: the file cannot be opened as parquet
        if "footer" in str(e):
            problems.append(f"{path} is unfinished (no parquet footer: the writer stopped before finalize)")
        else:
            problems.append(f"{path} is damaged: {type(e).__name__}: {e}")
        return None


def _check_stats(root: Path, features: dict, problems: list[str]) -> None:
    stats = _json(root / STATS, problems)
    if stats is None:
        return
    for key in features:
        if key == "action" or key.startswith("observation."):
            entry = stats.get(key)
            if not isinstance(entry, dict) or any(s not in entry for s in STATS_FIELDS):
                problems.append(f"{root / STATS} has no min/max/mean/std for `{key}` (training needs them)")


def _episode_files(root: Path, info: dict, problems: list[str]) -> set[Path]:
    """The data and video files the episode metadata points at (empty when it cannot be read)."""
    folder = root / EPISODES
    files = sorted(folder.glob("*/*.parquet"))
    if not files:
        problems.append(f"{folder} holds no episode metadata (the dataset was never finalized)")
        return set()
    counts = [_rows(f, problems) for f in files]
    if None in counts:
        return set()
    if sum(counts) != info["total_episodes"]:
        problems.append(f"{folder} lists {sum(counts)} episodes, {root / INFO} says {info['total_episodes']}")
    videos = [k for k, ft in info["features"].items() if ft.get("dtype") == "video"]
    columns = {"data": ("data/chunk_index", "data/file_index")}
    columns.update({k: (f"videos/{k}/chunk_index", f"videos/{k}/file_index") for k in videos})
    wanted: set[Path] = set()
    for f in files:
        try:
            table = pq.read_table(f, columns=[c for pair in columns.values() for c in pair]).to_pydict()
        except Exception as e:  # a column LeRobot needs is not there, or a page does not decode
            problems.append(f"{f} does not read as episode metadata: {type(e).__name__}: {e}")
            return set()
        for key, (chunk, file) in columns.items():
            for c, i in zip(table[chunk], table[file], strict=True):
                if key == "data":
                    wanted.add(root / info["data_path"].format(chunk_index=c, file_index=i))
                else:
                    wanted.add(root / info["video_path"].format(video_key=key, chunk_index=c, file_index=i))
    return wanted


def _check_video(path: Path, problems: list[str]) -> None:
    import av

    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise ValueError("no video stream")
    except Exception as e:  # PyAV raises its own errors for a cut-off or damaged file
        problems.append(f"{path} is unfinished or damaged (it does not open as a video: {e})")


def check_dataset_files(root: str | Path) -> list[str]:
    """One line per file LeRobot needs that is missing, unfinished or inconsistent; empty when all are fine.

    Only JSON, parquet footers, the episode table and video headers are read: fast on a large dataset.
    """
    root = Path(root)
    problems: list[str] = []
    info = _json(root / INFO, problems)
    if info is None:
        return problems
    missing = [k for k in INFO_FIELDS if k not in info]
    if missing:
        return [f"{root / INFO} has no {missing[0]!r} field"]
    if info.get("total_tasks", 1):
        _rows(root / TASKS, problems)
    _check_stats(root, info["features"], problems)
    if not info["total_episodes"]:
        return problems
    wanted = _episode_files(root, info, problems)
    data = sorted((root / "data").glob("*/*.parquet"))  # LeRobot's loader reads every one of them
    frames = [_rows(f, problems) for f in sorted(set(data) | {w for w in wanted if w.suffix == ".parquet"})]
    for video in sorted(w for w in wanted if w.suffix != ".parquet"):
        if video.is_file():
            _check_video(video, problems)
        else:
            problems.append(f"{video} is missing")
    if None not in frames and wanted and sum(frames) != info["total_frames"]:
        problems.append(f"{root / 'data'} has {sum(frames)} frames; {INFO} says {info['total_frames']}")
    return problems
