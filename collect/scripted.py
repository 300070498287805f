"""`python -m collect.scripted`: fill a LeRobot dataset with successful scripted-expert demonstrations."""

import argparse
import sys
from pathlib import Path

from collect._cli import quiet_environment, run


def epilog() -> str:
    from point_lerobot.seeds import LEROBOT_EVAL_SEED, SCRIPTED_START, SEED_STRIDE

    return f"""Seeds: episode i tries seed + {SEED_STRIDE}*i, +1, ... until the expert succeeds, so the same
--seed and --episodes give the same dataset whatever --workers; each episode's seed is stored (feature
`episode_seed`). Seeds below {SCRIPTED_START} are refused: lerobot-eval draws its layouts from
{LEROBOT_EVAL_SEED}, {LEROBOT_EVAL_SEED + 1}, ...

Faults: Ctrl-C or SIGTERM stops the workers and keeps every finished episode. If a worker dies (kill -9, the
out-of-memory killer) the others stop, every finished shard is merged, and the run exits non-zero naming
the worker; if the collector itself is killed, its workers stop too and --resume merges what they
finished before continuing."""


def parser() -> argparse.ArgumentParser:
    from point_lerobot.collectors.scripted import max_workers
    from point_lerobot.seeds import SCRIPTED_START

    p = argparse.ArgumentParser(
        prog="python -m collect.scripted",
        description=__doc__,
        epilog=epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--env", default="magical", help="env family (default: magical)")
    p.add_argument("--task", required=True, help="task id, e.g. MR-T1D-v0")
    p.add_argument("--episodes", type=int, required=True, help="successful episodes to keep")
    p.add_argument("--root", type=Path, required=True, help="dataset folder (must not exist unless --resume)")
    p.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<root name>)")
    p.add_argument(
        "--seed", type=int, default=SCRIPTED_START, help=f"first layout seed (default: {SCRIPTED_START})"
    )
    p.add_argument(
        "--workers", type=int, default=2, help=f"worker processes, at most {max_workers()} (default: 2)"
    )
    p.add_argument("--image-size", type=int, default=64, help="camera image side in pixels (default: 64)")
    p.add_argument(
        "--view", default="allo", choices=["allo", "ego", "both"], help="camera(s) (default: allo)"
    )
    p.add_argument("--video", action="store_true", help="store cameras as LeRobot videos instead of PNG")
    p.add_argument(
        "--mcap", type=Path, default=None, metavar="DIR", help="also log every frame to MCAP files here"
    )
    p.add_argument("--resume", action="store_true", help="append to an existing dataset at --root")
    p.add_argument(
        "--action-encoding",
        choices=["id", "onehot"],
        default="id",
        help="`action` as an int64 id (point_bc) or a float32 one-hot vector (ACT, diffusion) (default: id)",
    )
    p.add_argument(
        "--noise",
        type=float,
        default=0.0,
        metavar="EPS",
        help="DART: execute a random action with probability EPS, label the expert's (default: 0)",
    )
    p.add_argument(
        "--push-to-hub", default=None, metavar="REPO", help="push the dataset to this Hub repo after"
    )
    return p


def main(argv: list[str] | None = None) -> int:
    quiet_environment()
    args = parser().parse_args(argv)
    from point_lerobot.collectors.scripted import ScriptedJob, collect_scripted
    from point_lerobot.data.hub import check_hub, push_dataset

    repo_id = args.repo_id or f"local/{args.root.name}"
    job = ScriptedJob(
        env=args.env,
        task=args.task,
        episodes=args.episodes,
        root=args.root,
        repo_id=repo_id,
        seed=args.seed,
        workers=args.workers,
        image_size=args.image_size,
        view=args.view,
        video=args.video,
        mcap_dir=args.mcap,
        resume=args.resume,
        noise=args.noise,
        action_encoding=args.action_encoding,
    )
    if args.push_to_hub:
        check_hub()  # a missing token or an unreachable Hub says so before an hour of collecting
    s = collect_scripted(job, progress=True)
    rate = s.frames / s.seconds if s.seconds else 0.0
    if s.recovered:
        print(f"merged {s.recovered} episodes an interrupted run had finished into {args.root}")
    if s.unfinished:
        print(
            f"warning: {len(s.unfinished)} shard(s) in {s.unfinished[0].parent} were never finalized (a "
            "worker was killed); their episodes are in that run's MCAP logs if it had --mcap",
            file=sys.stderr,
        )
    print(
        f"kept {s.kept} episodes ({s.frames} frames) from {s.attempts} attempts "
        f"({s.success_rate:.1%} success) in {s.seconds:.1f} s, {rate:.0f} frames/s -> {args.root}"
    )
    if s.interrupted:
        print("interrupted: the episodes kept so far are saved; --resume continues", file=sys.stderr)
        return 130
    if args.push_to_hub:
        print(push_dataset(args.root, args.push_to_hub))
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
