"""`python -m point_lerobot.experiments run GRID --out DIR` and `... report DIR`: a grid file in, results,
tables and figures out. GRID is a shipped grid's name (smoke, cpu-small, table1, distractors, data-size)
or a path to a TOML file. Exit codes: 0 done, 1 a cell failed, 2 a bad grid or argument, 130 interrupted.
"""

import argparse
import sys
from fnmatch import fnmatchcase as fnmatch
from pathlib import Path

from point_lerobot.experiments.grid import GridError, shipped_grids
from point_lerobot.experiments.results import RESULTS

EXIT_USAGE = 2


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m point_lerobot.experiments",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run every cell of a grid that is not done yet")
    r.add_argument("grid", help=f"a shipped grid ({', '.join(shipped_grids())}) or a TOML file")
    r.add_argument("--out", type=Path, required=True, help="output folder (rerun the same one to resume)")
    r.add_argument("--backend", choices=["local", "ray"], default="local")
    r.add_argument("--parallel", type=int, default=1, help="cells at once; the cores are split among them")
    r.add_argument(
        "--ray-address", default=None, help="a Ray cluster (ray.init(address=...)); default: local"
    )
    r.add_argument("--ray-num-cpus", type=int, default=None, help="CPUs of a local Ray (default: all)")
    r.add_argument("--cpus-per-cell", type=int, default=None, help="default: the CPUs / --parallel")
    r.add_argument(
        "--gpus-per-cell", type=float, default=None, help="Ray num_gpus per cell (default: 1 when cuda)"
    )
    r.add_argument(
        "--first",
        action="append",
        default=[],
        metavar="GLOB",
        help="run the cells whose id matches first (repeatable, in order), e.g. '*_point_*'",
    )
    r.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="GLOB",
        help="run only the cells whose id matches (repeatable), e.g. 'MR-T1-*dropout_s0'",
    )
    c = sub.add_parser("check", help="check a grid file and list its cells; runs nothing")
    c.add_argument("grid")
    d = sub.add_parser(
        "diagnose", help="position probe and MINE on each finished point_bc cell of DIR (resumable)"
    )
    d.add_argument("out", type=Path)
    d.add_argument("--episodes", type=int, default=100, help="expert episodes on validation layouts")
    d.add_argument("--mine-steps", type=int, default=3000)
    d.add_argument("--device", default="cpu")
    rep = sub.add_parser("report", help="write DIR/table.md and the figures from DIR/results.jsonl")
    rep.add_argument("out", type=Path)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "report":
        from point_lerobot.experiments.report import ReportError, write_report

        try:
            paths = write_report(args.out)
        except ReportError as e:
            print(f"error: {e}", file=sys.stderr)
            return EXIT_USAGE
        print("\n".join(f"wrote {p}" for p in paths))
        return 0

    if args.command == "diagnose":
        from point_lerobot.experiments.diagnose import diagnose

        if not (args.out / RESULTS).is_file():
            print(f"error: {args.out / RESULTS}: no results yet (run the grid first)", file=sys.stderr)
            return EXIT_USAGE
        if args.episodes < 3 or args.mine_steps < 1:  # the splits need a test, a fit and a check episode
            print("error: --episodes must be >= 3 and --mine-steps >= 1", file=sys.stderr)
            return EXIT_USAGE
        try:
            diagnose(args.out, args.episodes, args.mine_steps, args.device)
        except (ValueError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        return 0

    from point_lerobot.experiments.grid import load

    try:
        grid = load(args.grid)
    except GridError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    if args.command == "check":
        print(f"grid '{grid.name}' ({grid.path}): {len(grid.cells)} cells, {len(grid.datasets)} datasets")
        for cell in grid.cells:
            print(f"  {cell.id}: " + ", ".join(s.name for s in cell.evals))
        return 0
    for option in ("first", "only"):
        unmatched = [g for g in getattr(args, option) if not any(fnmatch(c.id, g) for c in grid.cells)]
        if unmatched:
            print(
                f"error: --{option} {unmatched[0]!r} matches no cell of grid '{grid.name}' (see `check`)",
                file=sys.stderr,
            )
            return EXIT_USAGE
    if args.parallel < 1:
        print(f"error: --parallel must be >= 1; got {args.parallel}", file=sys.stderr)
        return EXIT_USAGE

    from point_lerobot.data.signals import GracefulSignals
    from point_lerobot.experiments.runner import EXIT_INTERRUPTED, DirectoryBusy, run

    GracefulSignals().install()  # SIGTERM (a scheduler, `kill`) stops the cells as Ctrl-C does
    try:
        return run(
            grid,
            args.out,
            backend=args.backend,
            parallel=args.parallel,
            ray_address=args.ray_address,
            ray_num_cpus=args.ray_num_cpus,
            cpus_per_cell=args.cpus_per_cell,
            gpus_per_cell=args.gpus_per_cell,
            first=args.first,
            only=args.only,
        )
    except DirectoryBusy as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished results are kept; rerun the same command to resume {args.out}")
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
