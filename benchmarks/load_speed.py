"""Dataset read speed in frames/s through LeRobotDataset and a torch DataLoader (0 and 2 workers), for PNG
and video storage; one JSON line per figure. Usage: python benchmarks/load_speed.py [--episodes 60]"""

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch  # noqa: E402
from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

from point_lerobot.collectors.scripted import ScriptedJob, collect_scripted  # noqa: E402
from point_lerobot.data.quiet import video_backend  # noqa: E402


def read_speed(ds: LeRobotDataset, num_workers: int, batch_size: int = 64) -> float:
    loader = torch.utils.data.DataLoader(ds, batch_size=batch_size, shuffle=True, num_workers=num_workers)
    start, n = time.perf_counter(), 0
    for batch in loader:
        n += len(batch["action"])
    return n / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=60)
    p.add_argument("--task", default="MR-T1D-v0")
    args = p.parse_args()
    for video in (False, True):
        tmp = Path(tempfile.mkdtemp())
        job = ScriptedJob(
            env="magical",
            task=args.task,
            episodes=args.episodes,
            root=tmp / "ds",
            repo_id="local/bench",
            workers=2,
            video=video,
        )
        collect_scripted(job, progress=False)
        ds = LeRobotDataset("local/bench", root=tmp / "ds", video_backend=video_backend())
        for workers in (0, 2):
            print(
                json.dumps(
                    {
                        "figure": "read_frames_per_s",
                        "storage": "video" if video else "png",
                        "backend": video_backend() if video else "parquet",
                        "dataloader_workers": workers,
                        "frames": len(ds),
                        "frames_per_s": round(read_speed(ds, workers), 1),
                        "torch_threads": torch.get_num_threads(),
                        "load_avg_1m": round(os.getloadavg()[0], 2),
                    }
                ),
                flush=True,
            )
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
