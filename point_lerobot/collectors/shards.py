"""The hidden folder where a scripted run's workers write their dataset shards, and how the shards become
the dataset. A shard is merged only when LeRobot finalized it; one a killed worker left unfinished stays in
the folder (never deleted here), and the next `--resume` merges whatever the folder holds that is complete."""

import json
import shutil
from pathlib import Path

from point_lerobot.data.integrity import check_dataset_files, read_info
from point_lerobot.data.quiet import silence_libraries


def parts_dir(root: Path) -> Path:
    return root.parent / f".{root.name}.parts"


def new_shards(parts: Path, stamp: str, count: int) -> list[Path]:
    """Named by run, so an unfinished shard of an earlier run never collides with this run's."""
    return [parts / f"{stamp}-w{w:03d}" for w in range(count)]


def shards_in(parts: Path) -> list[Path]:
    return sorted(p for p in parts.iterdir() if p.is_dir()) if parts.is_dir() else []


def shard_size(shard: Path) -> tuple[int, int]:
    """(episodes, frames) LeRobot recorded in a finalized shard's info.json."""
    info = json.loads((shard / "meta" / "info.json").read_text())
    return int(info["total_episodes"]), int(info["total_frames"])


def is_complete(shard: Path) -> bool:
    """LeRobot finalized it: it holds episodes and storage's file check finds nothing missing or
    unfinished (a worker killed with kill -9 leaves parquet files without their footer)."""
    info = read_info(shard)
    return bool(info) and int(info.get("total_episodes", 0)) >= 1 and not check_dataset_files(shard)


def merge_shards(shards: list[Path], root: Path, repo_id: str) -> list[Path]:
    """Complete shards (after the dataset at `root`, when there is one) into `root` with LeRobot's
    aggregate_datasets; returns the shards merged, which are then removed. The old root is replaced only
    once the merged one is whole."""
    from lerobot.datasets.aggregate import aggregate_datasets

    silence_libraries()
    shards = [s for s in shards if is_complete(s)]
    if not shards:
        return []
    sources = ([root] if root.exists() else []) + shards
    if len(sources) == 1:
        shutil.move(str(sources[0]), str(root))
        return shards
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
    for shard in shards:
        shutil.rmtree(shard)
    return shards


def remove_if_empty(parts: Path) -> None:
    if parts.is_dir() and not any(parts.iterdir()):
        parts.rmdir()
