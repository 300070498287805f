"""`python -m collect.validate DIR`: check that every file LeRobot reads is there and finished, load the
dataset with LeRobot and list episodes, frames, fps, features and problems; exits 1 when there are
problems (a damaged file is named, with how to rebuild it), 2 when DIR does not exist."""

import argparse
from pathlib import Path

from collect._cli import quiet_environment, run


def main(argv: list[str] | None = None) -> int:
    quiet_environment()
    p = argparse.ArgumentParser(prog="python -m collect.validate", description=__doc__)
    p.add_argument("root", type=Path, help="dataset folder")
    args = p.parse_args(argv)
    from point_lerobot.data.validate import validate_dataset

    report = validate_dataset(args.root)
    print("\n".join(report.lines()))
    return 1 if report.problems else 0


if __name__ == "__main__":
    raise SystemExit(run(main))
