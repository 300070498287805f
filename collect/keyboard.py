"""`python -m collect.keyboard --env magical --task MR-T1-v0 --root DIR`: drive the robot in a window;
every kept episode lands in a LeRobot dataset and, as it happens, in an MCAP log."""

import argparse
import os
from pathlib import Path

from collect._cli import quiet_environment, run


def parser() -> argparse.ArgumentParser:
    from point_lerobot.collectors.teleop import DEFAULT_SEED, keys_help
    from point_lerobot.envs.worlds import WORLDS

    keys = "\n".join(f"  {name}: {keys_help(world)}" for name, world in WORLDS.items())
    p = argparse.ArgumentParser(
        prog="python -m collect.keyboard",
        description=__doc__,
        epilog=f"keys (held keys act every frame, at the env's frame rate):\n{keys}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--env", default="magical", help="env family (default: magical)")
    p.add_argument("--task", required=True, help="task id, e.g. MR-T1-v0")
    p.add_argument("--root", type=Path, required=True, help="dataset folder (must not exist unless --resume)")
    p.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<root name>)")
    p.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help=f"first layout seed (default: {DEFAULT_SEED})"
    )
    p.add_argument("--image-size", type=int, default=64, help="camera image side in pixels (default: 64)")
    p.add_argument(
        "--view", default="allo", choices=["allo", "ego", "both"], help="camera(s) (default: allo)"
    )
    p.add_argument("--video", action="store_true", help="store cameras as LeRobot videos instead of PNG")
    p.add_argument(
        "--mcap",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder for the MCAP log (default: <root>_mcap next to the dataset)",
    )
    p.add_argument("--no-mcap", action="store_true", help="do not write an MCAP log")
    p.add_argument("--resume", action="store_true", help="append to an existing dataset at --root")
    p.add_argument(
        "--action-encoding",
        choices=["id", "onehot"],
        default="id",
        help="`action` as an int64 id (point_bc) or a float32 one-hot vector (ACT, diffusion) (default: id)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    quiet_environment()
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    args = parser().parse_args(argv)
    import time

    from point_lerobot.collectors.teleop import Teleop, TeleopConfig
    from point_lerobot.collectors.world import open_world
    from point_lerobot.data.errors import DataError
    from point_lerobot.seeds import check_demo_seeds

    try:
        check_demo_seeds(args.seed, args.seed + 1)
    except ValueError as e:
        raise DataError(str(e)) from None
    folder = args.mcap or args.root.parent / f"{args.root.name}_mcap"
    mcap = None if args.no_mcap else folder / f"{args.task}-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
    cfg = TeleopConfig(
        open_world(args.env),
        args.task,
        args.root,
        args.repo_id or f"local/{args.root.name}",
        seed=args.seed,
        image_size=args.image_size,
        view=args.view,
        video=args.video,
        mcap=mcap,
        resume=args.resume,
        action_encoding=args.action_encoding,
    )
    kept = Teleop(cfg).run()
    print(f"kept {kept} episodes -> {args.root}" + (f" (log: {mcap})" if mcap else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
