"""`python -m collect.push --root DIR --repo-id USER/NAME`: check a dataset, then upload it to the Hugging
Face Hub with LeRobot's push_to_hub (card and version tag). HF_ENDPOINT and HF_TOKEN are honoured."""

import argparse
from pathlib import Path

from collect._cli import quiet_environment, run


def main(argv: list[str] | None = None) -> int:
    quiet_environment()
    p = argparse.ArgumentParser(prog="python -m collect.push", description=__doc__)
    p.add_argument("--root", type=Path, required=True, help="dataset folder")
    p.add_argument("--repo-id", required=True, help="Hub dataset repo, USER/NAME")
    p.add_argument("--private", action="store_true", help="create the repo private")
    p.add_argument("--branch", default=None, help="push to this branch (created if needed)")
    args = p.parse_args(argv)
    from point_lerobot.data.hub import push_dataset

    print(push_dataset(args.root, args.repo_id, private=args.private, branch=args.branch))
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
