"""Scripted collection speed in frames/s (1 and 2 workers, PNG and video storage), merge time included;
one JSON line per figure. Usage: python benchmarks/collect_speed.py [--episodes 100] [--task MR-T1D-v0]"""

import argparse
import json
import os
import shutil
import tempfile
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

from point_lerobot.collectors.scripted import ScriptedJob, collect_scripted  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--task", default="MR-T1D-v0")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = p.parse_args()
    for video in (False, True):
        for workers in args.workers:
            tmp = Path(tempfile.mkdtemp())
            job = ScriptedJob(
                env="magical",
                task=args.task,
                episodes=args.episodes,
                root=tmp / "ds",
                repo_id="local/bench",
                workers=workers,
                video=video,
            )
            s = collect_scripted(job, progress=False)
            shutil.rmtree(tmp)
            print(
                json.dumps(
                    {
                        "figure": "collect_frames_per_s",
                        "storage": "video" if video else "png",
                        "workers": workers,
                        "frames": s.frames,
                        "seconds": round(s.seconds, 2),
                        "merge_seconds": round(s.merge_seconds, 2),
                        "frames_per_s": round(s.frames / s.seconds, 1),
                        "cpus": os.cpu_count(),
                        "load_avg_1m": round(os.getloadavg()[0], 2),
                    }
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
