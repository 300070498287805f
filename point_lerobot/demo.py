"""`make demo`: the whole job on a small default, through the same commands a user runs.

1. collect 50 scripted MR-T1 demonstrations (`python -m collect.scripted`),
2. train point_bc on the CPU (`lerobot-train --policy.type=point_bc`),
3. evaluate on 50 unseen layouts (`lerobot-eval`, seeds 1000-1049; demos come from seeds >= 100000),
4. print the mean score and success rate, and write GradCAM++ heatmaps of evaluation frames as a PNG.

Usage: python -m point_lerobot.demo [--steps 2000] [--out demo_out]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from point_lerobot.envs.episode_log import read_episode_log
from point_lerobot.seeds import LEROBOT_EVAL_SEED
from point_lerobot.train_flags import fast_train_flags

TASK = "MR-T1-v0"
SECONDS_PER_STEP = 0.075
"""Measured on a 2-core CPU at batch 64 with POINT on, bf16 and the frame cache (benchmarks/RESULTS.md);
for the time estimate."""


def _bin(name: str) -> str:
    return str(Path(sys.executable).with_name(name))


def _env() -> dict[str, str]:
    env = dict(os.environ, HF_HUB_OFFLINE="1", TOKENIZERS_PARALLELISM="false")
    # OpenMP threads spin-wait by default; on a small shared CPU that made training steps 20x slower.
    env.setdefault("OMP_NUM_THREADS", str(os.cpu_count() or 1))
    return env


def _stage(n: int, text: str, estimate_s: float) -> float:
    print(f"\n[{n}/4] {text} (about {estimate_s / 60:.1f} min)", flush=True)
    return time.perf_counter()


def _run(cmd: list[str], log: Path) -> None:
    """Runs one command, its output into `log`; LeRobot's training log lines are echoed as they come."""
    print("  $ " + " ".join(cmd), flush=True)
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=_env())
        tail: list[str] = []
        for line in proc.stdout:
            f.write(line)
            tail = (tail + [line.rstrip()])[-5:]
            if " step:" in line:
                print("  " + line[line.index("step:") :].rstrip()[:150], flush=True)
        if proc.wait():
            print("\n".join("  " + t for t in tail), file=sys.stderr)
            raise SystemExit(f"error: {Path(cmd[0]).name} failed (exit {proc.returncode}); see {log}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=50, help="scripted demonstrations")
    parser.add_argument("--steps", type=int, default=2000, help="training steps (batch 64)")
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--out", type=Path, default=Path("demo_out"))
    args = parser.parse_args()
    out = args.out.resolve()
    if out.exists():
        print(f"removing the previous demo's {out}")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    data, train, evaluation = out / "data" / "mr_t1", out / "train", out / "eval"
    warmup = args.steps // 4
    total = 30 + args.steps * SECONDS_PER_STEP + 60
    print(f"POINT-LeRobot demo on {TASK}: about {total / 60:.0f} min on a 2-core CPU; outputs in {out}")
    start = time.perf_counter()

    t = _stage(1, f"collecting {args.episodes} scripted demonstrations", 20)
    _run(
        [sys.executable, "-m", "collect.scripted", "--env", "magical", "--task", TASK]
        + ["--episodes", str(args.episodes), "--root", str(data), "--noise", "0.1"],
        out / "collect.log",
    )
    print(f"  done in {time.perf_counter() - t:.0f} s")

    t = _stage(2, f"training point_bc for {args.steps} steps on the CPU", args.steps * SECONDS_PER_STEP)
    _run(
        [_bin("lerobot-train"), "--policy.type=point_bc", "--policy.device=cpu"]
        + [f"--policy.point_warmup_steps={warmup}", f"--policy.target_update_period={warmup}"]
        + [f"--dataset.repo_id=local/{data.name}", f"--dataset.root={data}", f"--output_dir={train}"]
        + [f"--steps={args.steps}", "--batch_size=64", *fast_train_flags("cpu")]
        + [f"--save_freq={args.steps}", f"--log_freq={max(args.steps // 10, 1)}", "--wandb.enable=false"],
        out / "train.log",
    )
    print(f"  done in {time.perf_counter() - t:.0f} s")

    checkpoint = train / "checkpoints" / "last" / "pretrained_model"
    t = _stage(3, f"evaluating on {args.eval_episodes} unseen layouts with lerobot-eval", 40)
    _run(
        [_bin("lerobot-eval"), f"--policy.path={checkpoint}", "--policy.device=cpu", "--policy.use_amp=false"]
        + ["--env.type=magical"]
        + [f"--env.task={TASK}", f"--env.episode_log={evaluation / 'episodes.jsonl'}"]
        + [f"--eval.n_episodes={args.eval_episodes}", "--eval.batch_size=25", "--eval.use_async_envs=false"]
        + [f"--output_dir={evaluation}"],
        out / "eval.log",
    )
    overall = json.loads((evaluation / "eval_info.json").read_text())["overall"]
    episodes = read_episode_log(evaluation / "episodes.jsonl")
    progress = sum(e["progress"] for e in episodes) / len(episodes)
    print(f"  done in {time.perf_counter() - t:.0f} s")

    t = _stage(4, "drawing GradCAM++ heatmaps over evaluation frames", 15)
    from point_lerobot.analysis.heatmaps import heatmap_grid

    png = heatmap_grid(checkpoint, TASK, out / "heatmaps.png", view="allo")  # collected in the default view
    print(f"  done in {time.perf_counter() - t:.0f} s")

    last = LEROBOT_EVAL_SEED + args.eval_episodes - 1
    print(f"\nResult on {args.eval_episodes} unseen {TASK} layouts (seeds {LEROBOT_EVAL_SEED}-{last}):")
    print(f"  mean score   {overall['avg_sum_reward']:.3f}   (targets in the goal / targets)")
    print(f"  success rate {overall['pc_success']:.1f}%")
    print(f"  progress     {progress:.3f}   (mean closed fraction of the distance to the goal)")
    print(f"  heatmaps     {png}")
    print(f"  checkpoint   {checkpoint}")
    print(f"finished in {(time.perf_counter() - start) / 60:.1f} min")


if __name__ == "__main__":
    main()
