"""`python -m collect.convert LOG.mcap [more.mcap] --root DIR --repo-id local/NAME`: rebuild a LeRobot
dataset from the kept episodes of collector MCAP logs (a log cut off by a crash converts up to the cut;
a damaged chunk is skipped and the episodes it cost are named, with exit code 1)."""

import argparse
import sys
from pathlib import Path

from collect._cli import quiet_environment, run


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m collect.convert", description=__doc__)
    p.add_argument("logs", nargs="+", type=Path, help="MCAP logs, converted in this order")
    p.add_argument(
        "--root", type=Path, required=True, help="dataset folder to write (must not exist unless --resume)"
    )
    p.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<root name>)")
    p.add_argument("--video", action="store_true", help="store cameras as LeRobot videos instead of PNG")
    p.add_argument("--resume", action="store_true", help="append to an existing dataset at --root")
    return p


def main(argv: list[str] | None = None) -> int:
    quiet_environment()
    args = parser().parse_args(argv)
    from point_lerobot.data.convert import convert_logs

    s = convert_logs(
        args.logs, args.root, args.repo_id or f"local/{args.root.name}", video=args.video, resume=args.resume
    )
    for r in s.reports:
        print(f"{r.path}: {r.kept} kept, {r.discarded} discarded, {r.incomplete} unfinished episodes")
        for damage in r.damage:
            print(f"warning: {damage}", file=sys.stderr)
        if r.corrupt:
            lost = (
                f"log episodes {r.lost}" if r.lost else "no known episode (the damaged bytes may hold some)"
            )
            print(
                f"warning: {r.path}: lost to damage: {lost}; every intact episode converted", file=sys.stderr
            )
    if s.skipped:
        print(f"skipped {s.skipped} episodes whose episode seed is already in the dataset")
    if s.episodes:
        print(f"wrote {s.episodes} episodes ({s.frames} frames) -> {args.root}")
    elif s.skipped:
        print(f"nothing new: every kept episode is already in {args.root}")
    else:
        print("no kept episodes in the logs; no dataset written", file=sys.stderr)
        return 1
    return 1 if any(r.corrupt for r in s.reports) else 0


if __name__ == "__main__":
    raise SystemExit(run(main))
