"""End-to-end training throughput through LeRobot's own train loop (`lerobot-train` subprocesses on one
scripted dataset), for the data and precision paths side by side in one run:

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/pipeline_speed.py [--steps 200] [--batch-sizes 128]
    .venv/bin/python benchmarks/pipeline_speed.py --device cuda --batch-sizes 128 512   # on a GPU machine

Variants: `fp32_png` (fp32, every frame's PNG decoded by LeRobot's reader each step: the path before the
frame cache), `fp32_cache`, `bf16_png` and `fast` (bf16 autocast through `--policy.use_amp=true` plus
the frame cache), each for `regularizer=none` and `point` (engaged from the first step; its maps are
cached until the next target copy, as in a long run). Prints one JSON line per (variant, regularizer,
batch size): `samples_per_s` is batch size x timed steps / their wall time, read off LeRobot's own log
lines (its `updt_s` + `data_s` per step, averaged over each log window), the first window left out as
warm-up.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from point_lerobot.experiments.cell import cpu_name

BIN = Path(sys.executable).parent
VARIANTS = {
    "fp32_png": ["--policy.use_amp=false", "--policy.frame_cache=false"],
    "fp32_cache": ["--policy.use_amp=false", "--policy.frame_cache=true"],
    "bf16_png": ["--policy.use_amp=true", "--policy.frame_cache=false"],
    "fast": ["--policy.use_amp=true", "--policy.frame_cache=true"],
}
STEP_TIMES = re.compile(r"step:(\S+) .*?updt_s:([0-9.]+) data_s:([0-9.]+)")


def collect(root: Path, task: str, episodes: int) -> None:
    cmd = [sys.executable, "-m", "collect.scripted", "--task", task, "--episodes", str(episodes)]
    subprocess.run([*cmd, "--root", str(root), "--noise", "0.1"], check=True, capture_output=True)


def train(root: Path, out: Path, flags: list[str], args: argparse.Namespace, batch: int) -> list[float]:
    """-> seconds per step of each log window after the first."""
    cmd = [str(BIN / "lerobot-train"), "--policy.type=point_bc", f"--policy.device={args.device}"]
    cmd += [f"--dataset.repo_id=local/{root.name}", f"--dataset.root={root}", f"--output_dir={out}"]
    cmd += [f"--steps={args.steps}", f"--batch_size={batch}", f"--log_freq={args.log_freq}"]
    cmd += [f"--num_workers={args.num_workers}", f"--save_freq={10**9}", "--save_checkpoint=false"]
    cmd += ["--policy.point_warmup_steps=0", *flags]
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    log = done.stdout + done.stderr
    if done.returncode:
        raise SystemExit(f"error: lerobot-train failed ({' '.join(flags)}):\n{log[-3000:]}")
    windows = [float(u) + float(d) for _, u, d in STEP_TIMES.findall(log)]
    if len(windows) < 2:
        raise SystemExit(f"error: under two log windows; raise --steps to 2 x --log-freq:\n{log[-2000:]}")
    return windows[1:]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="MR-T1-v0")
    p.add_argument("--episodes", type=int, default=50, help="scripted demonstrations in the dataset")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--log-freq", type=int, default=25)
    p.add_argument("--batch-sizes", type=int, nargs="+", default=[128])
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-workers", type=int, default=0, help="DataLoader workers (0: in the train process)")
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--regularizers", nargs="+", default=["none", "point"])
    p.add_argument("--data", type=Path, help="an existing dataset root (else one is collected)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.data or Path(tmp) / "pipeline_ds"
        if args.data is None:
            collect(root, args.task, args.episodes)
        machine = {
            "device": torch.cuda.get_device_name() if args.device == "cuda" else cpu_name(),
            "threads": torch.get_num_threads(),
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
            "num_workers": args.num_workers,
        }
        for batch in args.batch_sizes:
            for reg in args.regularizers:
                for variant in args.variants:
                    out = Path(tmp) / f"run_{variant}_{reg}_{batch}"
                    flags = [*VARIANTS[variant], f"--policy.regularizer={reg}"]
                    windows = train(root, out, flags, args, batch)
                    step_s = statistics.median(windows)
                    line = {"benchmark": "pipeline_speed", "variant": variant, "regularizer": reg}
                    line |= {"batch_size": batch, "samples_per_s": round(batch / step_s, 1)}
                    line |= {"ms_per_step": round(1000 * step_s, 1), "load_1min": os.getloadavg()[0]}
                    print(json.dumps(line | machine), flush=True)


if __name__ == "__main__":
    main()
