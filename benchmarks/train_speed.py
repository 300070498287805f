"""Time one `point_bc` training step (forward, backward, optimizer step, update hook) for every
regularizer setting in the same run: none, point and the paper's six baselines, so the ratios to vanilla
are measured on the same machine and load.

    OMP_NUM_THREADS=2 .venv/bin/python benchmarks/train_speed.py [--steps 10] [--batch-size 128]

Set OMP_NUM_THREADS: unset, OpenMP's spinning workers made steps 2-4x slower (and the ratio noisy) on
2 cores shared with other processes.

Prints one JSON line per figure (medians over the timed steps). "point_cold" computes every target map;
"point_cached" finds every frame's map cached; "point_expected" mixes the two by the cache's miss rate
for a dataset of --frames frames (8,435: the 200-demo MR-T1D probe) at the default target period.
"oreo_pretrain" is a step of OREO's first `oreo_pretrain_steps` (VQ-VAE update plus plain BC);
"oreo_cold" a step after them that computes every code map, "oreo_cached" one that finds every frame's
code map cached (the frozen VQ-VAE's codes never change, so after one epoch every step is cached), both
with BC over `oreo_masks` masks.
"""

import argparse
import json
import math
import os
import statistics
import time

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_IMAGE
from lerobot_policy_point_bc import PointBCConfig, PointBCPolicy

# name -> (regularizer, config overrides); every regularizer engaged from the first timed step.
VARIANTS: dict[str, tuple[str, dict]] = {
    "none": ("none", {}),
    "point_cold": ("point", {}),
    "point_cached": ("point", {}),
    "dropout": ("dropout", {}),
    "crop": ("crop", {}),
    "cutout": ("cutout", {}),
    "mixreg": ("mixreg", {}),
    "oreo_pretrain": ("oreo", {"oreo_pretrain_steps": 10**9}),
    "oreo_cold": ("oreo", {"oreo_pretrain_steps": 0}),
    "oreo_cached": ("oreo", {"oreo_pretrain_steps": 0}),
    "clop": ("clop", {}),
}


def make_policy(regularizer: str, image_size: int, **overrides) -> PointBCPolicy:
    config = PointBCConfig(
        device="cpu",
        regularizer=regularizer,
        point_warmup_steps=0,
        n_actions=18,
        **overrides,
        input_features={OBS_IMAGE: PolicyFeature(FeatureType.VISUAL, (3, image_size, image_size))},
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (1,))},
    )
    return PointBCPolicy(config).train()


def train_step(policy: PointBCPolicy, optimizer: torch.optim.Optimizer, batch: dict) -> float:
    """Seconds for one step as lerobot-train runs it: forward, backward, optimizer step, update hook."""
    start = time.perf_counter()
    loss, _ = policy.forward(batch)
    loss.backward()
    optimizer.step()
    optimizer.zero_grad()
    policy.update()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10, help="timed steps per variant (median reported)")
    parser.add_argument("--warmup", type=int, default=2, help="untimed steps per variant first")
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--frames", type=int, default=8435, help="dataset size for the expected ratio")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's own)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    b, s = args.batch_size, args.image_size
    batch = {OBS_IMAGE: torch.rand(b, 3, s, s), ACTION: torch.randint(0, 18, (b,)).float()}
    cached = {**batch, "index": torch.arange(b)}  # without `index` (the cold runs) there is no cache
    runs = {
        name: (make_policy(regularizer, s, **overrides), cached if name.endswith("_cached") else batch)
        for name, (regularizer, overrides) in VARIANTS.items()
    }
    common = {
        "batch_size": b,
        "image_size": s,
        "threads": torch.get_num_threads(),
        "load": os.getloadavg()[0],
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }
    optimizers = {
        name: p.config.get_optimizer_preset().build(p.get_optim_params()) for name, (p, _) in runs.items()
    }
    times: dict[str, list[float]] = {name: [] for name in runs}
    # Round-robin over the variants, so a change of load on the shared cores hits all of them alike.
    for i in range(args.warmup + args.steps):
        for name, (policy, run_batch) in runs.items():
            seconds = train_step(policy, optimizers[name], run_batch)
            if i >= args.warmup:
                times[name].append(seconds)
    ms = {name: 1000 * statistics.median(t) for name, t in times.items()}
    for name in runs:
        figure = {"figure": f"ms_per_step/{name}", "value": round(ms[name], 1), "unit": "ms"}
        print(json.dumps({**figure, **common}))
        rate = {
            "figure": f"samples_per_s/{name}",
            "value": round(1000 * b / ms[name], 1),
            "unit": "samples/s",
        }
        print(json.dumps({**rate, **common}))
    for name in runs:
        if name == "none":
            continue
        ratio = {"figure": f"step_time_ratio/{name}_vs_none", "value": round(ms[name] / ms["none"], 3)}
        target = {"target": 1.35} if name.startswith("point") else {}  # issue 4's bound on POINT's cost
        print(json.dumps({**ratio, **target, **common}))
    # A frame's first draw in a target period misses the cache: with uniform draws, N (1 - e^(-KB/N))
    # misses among the K * B samples of a period (K = target_update_period, N = --frames).
    draws = PointBCConfig.target_update_period * b
    miss = args.frames * (1 - math.exp(-draws / args.frames)) / draws
    expected = (ms["point_cached"] + miss * (ms["point_cold"] - ms["point_cached"])) / ms["none"]
    ratio = {"figure": "step_time_ratio/point_expected_vs_none", "value": round(expected, 3)}
    print(json.dumps({**ratio, "frames": args.frames, "miss_rate": round(miss, 3), "target": 1.35, **common}))


if __name__ == "__main__":
    main()
