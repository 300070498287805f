"""Does the fast path learn as the fp32 path does? The same data and seed trained twice through
`lerobot-train` (fp32 with every PNG decoded per step, against bf16 autocast with the frame cache), then
each checkpoint's frame accuracy over every training frame (fp32, eval mode):

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/amp_learning_curve.py [--steps 1000] [--out DIR]

Prints one JSON line per run (final frame accuracy, wall time) and one for the gap; writes the logged
batch accuracy of both runs against the step as `DIR/amp_learning_curve.png`.
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from point_lerobot.analysis.frame_accuracy import frame_accuracy  # noqa: E402

BIN = Path(sys.executable).parent
RUNS = {
    "fp32_png": ["--policy.use_amp=false", "--policy.frame_cache=false"],
    "fast": ["--policy.use_amp=true", "--policy.frame_cache=true"],
}
LOGGED = re.compile(r"step:\S+ .*? acc:([0-9.]+)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="MR-T1-v0")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--log-freq", type=int, default=50)
    p.add_argument("--regularizer", default="point")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("outputs/amp_learning_curve"))
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    root = args.out / "data"
    if not root.exists():
        cmd = [sys.executable, "-m", "collect.scripted", "--task", args.task, "--root", str(root)]
        cmd += ["--episodes", str(args.episodes), "--noise", "0.1"]
        subprocess.run(cmd, check=True, capture_output=True, env=env)
    results, curves = {}, {}
    for name, flags in RUNS.items():
        run = args.out / name
        cmd = [str(BIN / "lerobot-train"), "--policy.type=point_bc", "--policy.device=cpu", *flags]
        cmd += [f"--policy.regularizer={args.regularizer}", f"--seed={args.seed}", "--num_workers=0"]
        cmd += [f"--dataset.repo_id=local/{root.name}", f"--dataset.root={root}", f"--output_dir={run}"]
        cmd += [f"--steps={args.steps}", f"--batch_size={args.batch_size}", f"--log_freq={args.log_freq}"]
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - start
        if done.returncode:
            raise SystemExit(f"error: lerobot-train ({name}) failed:\n{done.stderr[-3000:]}")
        curves[name] = [float(a) for a in LOGGED.findall(done.stdout + done.stderr)]
        fit = frame_accuracy(run / "checkpoints" / "last" / "pretrained_model", root)
        results[name] = fit["frame_accuracy"]
        line = {"benchmark": "amp_learning_curve", "run": name, "regularizer": args.regularizer}
        line |= {"steps": args.steps, "seed": args.seed, **fit, "train_s": round(wall, 1)}
        print(json.dumps(line), flush=True)
    gap = results["fast"] - results["fp32_png"]
    print(json.dumps({"benchmark": "amp_learning_curve", "figure": "fast - fp32_png", "gap": round(gap, 4)}))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, curve in curves.items():
        ax.plot([args.log_freq * (k + 1) for k in range(len(curve))], curve, label=name)
    ax.set(xlabel="training step", ylabel="batch accuracy (training log)", title="fp32 against bf16 + cache")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "amp_learning_curve.png", dpi=120)


if __name__ == "__main__":
    main()
