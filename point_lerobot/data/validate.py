"""Checks a dataset the way training will read it and lists what is wrong: a missing or unfinished file
(checked first, by name), then through LeRobot's own loader a missing or misshapen action, no observation,
images of the wrong shape, empty episodes, non-integer actions."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from point_lerobot.data.errors import DataError
from point_lerobot.data.integrity import REBUILD, check_dataset_files, read_info
from point_lerobot.data.quiet import silence_libraries, video_backend
from point_lerobot.data.schema import ACTION


@dataclass
class ValidationReport:
    root: Path
    episodes: int = 0
    frames: int = 0
    fps: int = 0
    features: dict[str, dict] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    advice: str | None = None

    def lines(self) -> list[str]:
        out = [
            f"dataset: {self.root}",
            f"episodes: {self.episodes}  frames: {self.frames}  fps: {self.fps}",
            "features:",
        ]
        out += [f"  {k:<28} {ft['dtype']:<8} {tuple(ft['shape'])}" for k, ft in self.features.items()]
        out += [f"problem: {p}" for p in self.problems] or ["problems: none"]
        return out + ([f"fix: {self.advice}"] if self.advice else [])


def load_dataset(root: Path, repo_id: str = "local/dataset"):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    silence_libraries()
    if not (root / "meta" / "info.json").is_file():
        raise DataError(f"{root} is not a LeRobot dataset (no meta/info.json)")
    try:
        return LeRobotDataset(repo_id, root=root, video_backend=video_backend())
    except Exception as e:  # a damaged parquet or metadata file: say which and why, in one line
        raise DataError(f"{root} does not load as a LeRobot dataset: {type(e).__name__}: {e}") from None


def _check_action(ds, problems: list[str]) -> None:
    """Discrete actions as ids (shape (1,), non-negative integers) or one-hot vectors (shape (n,), each
    row a single 1), as `--action-encoding` writes them."""
    ft = ds.features.get(ACTION)
    if ft is None:
        problems.append("no `action` feature: the dataset cannot train a policy")
        return
    shape = tuple(ft["shape"])
    values = np.asarray(ds.hf_dataset.with_format("numpy")[ACTION], dtype=np.float64)
    if shape != (1,):
        rows = values.reshape(len(values), -1)
        onehot = len(shape) == 1 and rows.shape[1] == shape[0] > 1
        bad = ~(np.isin(rows, (0.0, 1.0)).all(axis=1) & (rows.sum(axis=1) == 1)) if onehot else None
        if not onehot:
            problems.append(
                f"`action` has shape {shape}; discrete actions are stored as shape (1,) ids or (n,) one-hot"
            )
        elif bad.any():
            problems.append(
                f"{int(bad.sum())} frames have an `action` of shape {shape} that is not one-hot "
                f"(first at frame {int(np.argmax(bad))})"
            )
        return
    values = values.reshape(-1)
    bad = ~np.isfinite(values) | (values != np.round(values)) | (values < 0)
    if bad.any():
        problems.append(
            f"{int(bad.sum())} frames have an action that is not a non-negative integer "
            f"(first at frame {int(np.argmax(bad))}: {values[np.argmax(bad)]})"
        )


def _check_images(ds, problems: list[str]) -> None:
    """The first frame of every episode, decoded by LeRobot, against the declared (H, W, C) shape."""
    keys = [k for k, ft in ds.features.items() if ft["dtype"] in ("image", "video")]
    for key in keys:
        shape = tuple(ds.features[key]["shape"])
        if len(shape) != 3 or shape[2] not in (1, 3):
            problems.append(f"`{key}` declares shape {shape}; images are (height, width, channels)")
    if not keys:
        return
    for ep in range(ds.meta.total_episodes):
        start = int(ds.meta.episodes[ep]["dataset_from_index"])
        try:
            item = ds[start]
        except Exception as e:  # a damaged PNG or video frame: name the episode, not the decoder's stack
            problems.append(f"episode {ep} does not decode: {type(e).__name__}: {e}")
            return
        for key in keys:
            h, w, c = ds.features[key]["shape"]
            got = tuple(item[key].shape)
            if got != (c, h, w):
                problems.append(f"`{key}` in episode {ep} decodes to {got}, expected {(c, h, w)} (C, H, W)")
                return


def _check_observations(ds, problems: list[str]) -> None:
    if not any(k.startswith("observation.") for k in ds.features):
        problems.append("no `observation.*` feature: a policy would have nothing to observe")


def validate_dataset(root: str | Path) -> ValidationReport:
    """Problems go into the report (exit code 1); only a root that is not a folder raises DataError."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root} does not exist" if not root.exists() else f"{root} is not a folder")
    info = read_info(root) or {}
    features = info.get("features") if isinstance(info.get("features"), dict) else {}
    report = ValidationReport(
        root, info.get("total_episodes", 0), info.get("total_frames", 0), info.get("fps", 0), features
    )
    report.problems = check_dataset_files(root)
    if report.problems:
        report.advice = REBUILD
        return report
    try:
        ds = load_dataset(root)
    except DataError as e:
        report.problems.append(str(e))
        return report
    report.features = dict(ds.features)
    if report.episodes == 0:
        report.problems.append("the dataset has no episodes")
        return report
    lengths = [int(n) for n in ds.meta.episodes["length"]]
    empty = [i for i, n in enumerate(lengths) if n == 0]
    if empty:
        report.problems.append(f"{len(empty)} empty episodes (first: {empty[0]})")
    if sum(lengths) != len(ds.hf_dataset):
        report.problems.append(f"episodes list {sum(lengths)} frames but the data holds {len(ds.hf_dataset)}")
    _check_action(ds, report.problems)
    _check_observations(ds, report.problems)
    _check_images(ds, report.problems)
    return report
