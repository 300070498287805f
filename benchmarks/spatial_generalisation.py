"""Vanilla BC against POINT on unseen and on training layouts, through the user's own commands
(`collect.scripted`, `lerobot-train`, `lerobot-eval`); one JSON line per result, plus D's accuracy over
training. Usage:

  python benchmarks/spatial_generalisation.py --tasks MR-T1-v0 MR-T1D-v0 --demos 50 200 \\
      --regularizers none point --steps 3000 --out outputs/spatial_generalisation
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from point_lerobot.data.recorder import recorded_seeds
from point_lerobot.envs.episode_log import read_episode_log

BIN = Path(sys.executable).parent
LOG_LINE = re.compile(r" step:\S+ .*")
DISC_ACC = re.compile(r"disc_acc:([0-9.]+)")
LOG_FREQ = 100


def _run(cmd: list[str], log: Path) -> str:
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    env.setdefault("OMP_NUM_THREADS", str(os.cpu_count() or 1))
    with open(log, "w") as f:
        done = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)
    if done.returncode:
        raise SystemExit(f"error: {' '.join(cmd[:3])} ... failed; see {log}")
    return log.read_text()


def _emit(out: Path, **fields) -> None:
    line = json.dumps({"benchmark": "spatial_generalisation", **fields})
    print(line, flush=True)
    with open(out / "results.jsonl", "a") as f:
        f.write(line + "\n")


def disc_acc_curve(train_log: str) -> list[tuple[int, float]]:
    """(step, D's accuracy) from LeRobot's training log lines, one every LOG_FREQ steps (its `step:1K`
    field is too coarse to read the step from)."""
    curve = []
    for k, line in enumerate(LOG_LINE.findall(train_log)):
        found = DISC_ACC.search(line)
        if found:
            curve.append(((k + 1) * LOG_FREQ, float(found.group(1))))
    return curve


def collect(task: str, demos: int, out: Path, noise: float) -> tuple[Path, Path]:
    root = out / "data" / f"{task}_{demos}"
    seeds_file = root.with_suffix(".seeds.json")
    if not root.exists():
        cmd = [sys.executable, "-m", "collect.scripted", "--task", task, "--episodes", str(demos)]
        _run(cmd + ["--root", str(root), "--noise", str(noise)], out / f"collect_{task}_{demos}.log")
    seeds_file.write_text(json.dumps(recorded_seeds(root, f"local/{root.name}")))
    return root, seeds_file


def evaluate(checkpoint: Path, task: str, episodes: int, out: Path, seeds_file: Path | None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    log = out / "episodes.jsonl"
    log.unlink(missing_ok=True)
    cmd = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", "--policy.device=cpu"]
    cmd += ["--env.type=magical", f"--env.task={task}", f"--env.episode_log={log}"]
    cmd += [f"--eval.n_episodes={episodes}", "--eval.batch_size=50", "--eval.use_async_envs=false"]
    cmd += [f"--output_dir={out / 'lerobot'}"] + ([f"--env.layout_seeds={seeds_file}"] if seeds_file else [])
    _run(cmd, out / "eval.log")
    records = read_episode_log(log)
    n = len(records)
    return {
        "episodes": n,
        "success": sum(r["is_success"] for r in records) / n,
        "mean_score": sum(r["score"] for r in records) / n,
        "progress": sum(r["progress"] for r in records) / n,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["MR-T1-v0", "MR-T1D-v0"])
    p.add_argument("--demos", nargs="+", type=int, default=[50, 200])
    p.add_argument("--regularizers", nargs="+", default=["none", "point"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0], help="training seeds")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--warmup", type=int, default=1000, help="--policy.point_warmup_steps")
    p.add_argument("--target-period", type=int, default=500, help="--policy.target_update_period")
    p.add_argument("--noise", type=float, default=0.1, help="DART noise of the demonstrations")
    p.add_argument("--unseen", type=int, default=100, help="unseen evaluation layouts (seeds 1000+)")
    p.add_argument("--train-layouts", type=int, default=50, help="training layouts evaluated")
    p.add_argument("--out", type=Path, default=Path("outputs/spatial_generalisation"))
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for task in args.tasks:
        for demos in args.demos:
            root, seeds_file = collect(task, demos, args.out, args.noise)
            for seed in args.seeds:
                for reg in args.regularizers:
                    name = f"{task}_{demos}_{reg}_s{seed}"
                    run_dir = args.out / "runs" / name
                    start = time.perf_counter()
                    cmd = [str(BIN / "lerobot-train"), "--policy.type=point_bc", "--policy.device=cpu"]
                    cmd += [f"--policy.regularizer={reg}", f"--policy.point_warmup_steps={args.warmup}"]
                    cmd += [f"--policy.target_update_period={args.target_period}", f"--seed={seed}"]
                    cmd += [f"--dataset.repo_id=local/{root.name}", f"--dataset.root={root}"]
                    cmd += [f"--steps={args.steps}", f"--batch_size={args.batch_size}", "--num_workers=0"]
                    cmd += [f"--save_freq={args.steps}", f"--log_freq={LOG_FREQ}", f"--output_dir={run_dir}"]
                    checkpoint = run_dir / "checkpoints" / "last" / "pretrained_model"
                    if not checkpoint.exists():  # a run that was cut off starts again
                        shutil.rmtree(run_dir, ignore_errors=True)
                        _run(cmd, args.out / f"train_{name}.log")
                    text = (args.out / f"train_{name}.log").read_text()
                    train_s = time.perf_counter() - start
                    common = {"task": task, "demos": demos, "regularizer": reg, "seed": seed}
                    common |= {"steps": args.steps, "batch_size": args.batch_size}
                    curve = disc_acc_curve(text)
                    if curve:
                        _emit(args.out, **common, figure="disc_acc", curve=curve, train_s=round(train_s))
                    unseen = evaluate(
                        checkpoint, task, args.unseen, args.out / "eval" / name / "unseen", None
                    )
                    _emit(args.out, **common, figure="unseen layouts", **unseen)
                    n_train = min(args.train_layouts, demos)
                    trained = evaluate(
                        checkpoint, task, n_train, args.out / "eval" / name / "train", seeds_file
                    )
                    _emit(args.out, **common, figure="training layouts", **trained)


if __name__ == "__main__":
    main()
