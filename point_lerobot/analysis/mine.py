"""MINE (Belghazi et al. 2018, https://arxiv.org/abs/1801.04062): a lower bound, in bits, on the mutual
information between an object's true position and a checkpoint's encoder feature, the paper's measure
of how much position POINT removes (it reports 1.1-1.3 bits with POINT against 2.8-3.2 with dropout).
The position is the one the camera shows: arena coordinates, or the robot's frame for the egocentric view.

    python -m point_lerobot.analysis.mine CHECKPOINT --task MR-T1D-v0 --view ego --object target
        [--camera KEY]

The Donsker-Varadhan bound I(X;Z) >= E_joint[T] - log E_marginal[e^T] is maximised over an MLP T on
concat(x, z), the marginal pairs made by shuffling z within the batch, the gradient of the log term's
bias corrected with a moving average of E[e^T]. Whole episodes are split three ways: T trains on one
part, the training step is chosen on a second, and the bound is reported on the third; the third part
rotates over `--folds` folds that cover every episode once, and the bound is their mean.
"""

import argparse
import copy
import math
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn
from tqdm import tqdm

from point_lerobot.analysis.rollouts import (
    OBJECT_KINDS,
    add_frame_arguments,
    emit,
    episode_split,
    frames_from_args,
    run_command,
    select_positions,
    standardise,
)

FOLDS = 5
"""Test folds of the cross-fitted estimate (one per episode when there are fewer episodes)."""

EVAL_SHUFFLES = 8
"""Shuffles of z over the whole held-out set that make its marginal term (less noise than one)."""


class StatisticsNetwork(nn.Module):
    """T(x, z): an MLP on the concatenation."""

    def __init__(self, x_dim: int, z_dim: int, hidden: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(x_dim + z_dim, hidden),
            nn.ELU(),
            nn.Linear(hidden, hidden),
            nn.ELU(),
            nn.Linear(hidden, 1),
        )

    def forward(self, x: Tensor, z: Tensor) -> Tensor:
        return self.net(torch.cat([x, z], dim=1))[:, 0]  # (B,)


@torch.no_grad()
def dv_bound(t_net: StatisticsNetwork, x: Tensor, z: Tensor, generator: torch.Generator) -> float:
    """E_joint[T] - log E_marginal[e^T] in nats over the given pairs, the marginal from EVAL_SHUFFLES
    permutations of z."""
    joint = t_net(x, z).mean()
    marginal = torch.cat(
        [t_net(x, z[torch.randperm(len(z), generator=generator)]) for _ in range(EVAL_SHUFFLES)]
    )
    return float(joint - (torch.logsumexp(marginal, 0) - math.log(len(marginal))))


def _standardise(train: np.ndarray, *others: np.ndarray) -> list[Tensor]:
    return [torch.as_tensor(a, dtype=torch.float32) for a in standardise(train, *others)]


def episode_folds(groups: np.ndarray, folds: int, seed: int) -> list[np.ndarray]:
    """`folds` disjoint test masks over the rows that together cover every group once."""
    ids = np.unique(groups)
    if not 2 <= folds <= len(ids):
        raise ValueError(f"`folds` must be between 2 and the number of episodes ({len(ids)}). Got {folds}.")
    order = np.random.default_rng(seed).permutation(ids)
    return [np.isin(groups, order[k::folds]) for k in range(folds)]


def fit_bound(
    x: dict[str, Tensor],
    z: dict[str, Tensor],
    *,
    steps: int,
    batch_size: int,
    hidden: int,
    lr: float,
    ema_rate: float,
    eval_every: int,
    patience: int,
    seed: int,
    progress: bool,
) -> dict[str, Any]:
    """Train T on x/z["fit"], keep the T that scores best on the "val" pairs, -> its bound on "test"."""
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    t_net = StatisticsNetwork(x["fit"].shape[1], z["fit"].shape[1], hidden)
    optimizer = torch.optim.Adam(t_net.parameters(), lr=lr)
    ema: Tensor | None = None
    best = (dv_bound(t_net, x["val"], z["val"], generator), 0, copy.deepcopy(t_net.state_dict()))
    batch_size = min(batch_size, len(x["fit"]))
    for step in tqdm(range(1, steps + 1), desc="MINE", disable=not progress, leave=False):
        idx = torch.randint(len(x["fit"]), (batch_size,), generator=generator)
        x_b, z_b = x["fit"][idx], z["fit"][idx]
        t_joint = t_net(x_b, z_b)
        t_marginal = t_net(x_b, z_b[torch.randperm(batch_size, generator=generator)])
        mean_exp = torch.exp(torch.logsumexp(t_marginal, 0) - math.log(batch_size))
        ema = mean_exp.detach() if ema is None else (1 - ema_rate) * ema + ema_rate * mean_exp.detach()
        # d/dθ log E[e^T] = E[d e^T] / E[e^T]: dividing by the moving average removes the minibatch bias.
        loss = -(t_joint.mean() - mean_exp / ema)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % eval_every == 0 or step == steps:
            t_net.eval()
            score = dv_bound(t_net, x["val"], z["val"], generator)
            t_net.train()
            if score > best[0]:
                best = (score, step, copy.deepcopy(t_net.state_dict()))
            elif step - best[1] >= patience * eval_every:
                break  # T has started to fit the training pairs' noise
    t_net.load_state_dict(best[2])
    t_net.eval()
    return {
        "nats": dv_bound(t_net, x["test"], z["test"], generator),
        "best_step": best[1],
        "steps_run": step,
        "validation_nats": best[0],
        "train_pairs": len(x["fit"]),
    }


def estimate_mi(
    x: np.ndarray,
    z: np.ndarray,
    groups: np.ndarray | None = None,
    *,
    folds: int | None = None,
    steps: int = 3000,
    batch_size: int = 256,
    hidden: int = 128,
    lr: float = 1e-3,
    ema_rate: float = 0.01,
    eval_every: int = 100,
    patience: int = 10,
    val_fraction: float = 0.2,
    seed: int = 0,
    progress: bool = False,
) -> dict[str, Any]:
    """MINE estimate of I(x; z) from paired rows of x (N, dx) and z (N, dz); `groups` (N,) keeps pairs of
    one group (episode) on one side of each split (None: every pair is its own group).

    Cross-fitted: the groups are dealt into `folds` test folds (None: FOLDS, or one per group when there
    are fewer); for each, a fresh T trains on the other
    groups less `val_fraction` of them, on which the bound is measured every `eval_every` steps (the best
    T kept, training stopped after `patience` measurements without a better one), and the bound is taken
    on the fold. The estimate is the mean over folds. One 20% test split of 100 episodes moved the bound
    by 0.3 bits (s.d.) on fixed features, because a fold holds only ~20 distinct layouts; averaging
    over folds that cover every episode once removes most of that.

    -> {"nats", "bits", "bits_sem", "fold_bits", "best_steps", "steps_run", "validation_nats",
        "train_pairs", "test_pairs", "folds"}.
    """
    if steps < 1:
        raise ValueError(f"`steps` must be at least 1. Got {steps}.")
    groups = np.arange(len(x)) if groups is None else np.asarray(groups)
    folds = min(FOLDS, len(np.unique(groups))) if folds is None else folds
    settings = {"steps": steps, "batch_size": batch_size, "hidden": hidden, "lr": lr, "ema_rate": ema_rate}
    settings |= {"eval_every": eval_every, "patience": patience, "progress": progress}
    runs = []
    for k, test in enumerate(episode_folds(groups, folds, seed)):
        fit, val = episode_split(groups[~test], val_fraction, seed + 1 + k)
        x_fit, x_val, x_test = _standardise(x[~test][fit], x[~test][val], x[test])
        z_fit, z_val, z_test = _standardise(z[~test][fit], z[~test][val], z[test])
        xs, zs = {"fit": x_fit, "val": x_val, "test": x_test}, {"fit": z_fit, "val": z_val, "test": z_test}
        runs.append(fit_bound(xs, zs, **settings, seed=seed + k))
    fold_nats = np.array([r["nats"] for r in runs])
    fold_bits = fold_nats / math.log(2)
    return {
        "nats": float(fold_nats.mean()),
        "bits": float(fold_bits.mean()),
        "bits_sem": float(fold_bits.std(ddof=1) / math.sqrt(folds)),
        "fold_bits": [round(float(b), 4) for b in fold_bits],
        "best_steps": [r["best_step"] for r in runs],
        "steps_run": [r["steps_run"] for r in runs],
        "validation_nats": [r["validation_nats"] for r in runs],
        "train_pairs": int(np.mean([r["train_pairs"] for r in runs])),
        "test_pairs": len(x),
        "folds": folds,
    }


def gaussian_mi_nats(rho: float, dims: int) -> float:
    """I(X; Z) of `dims` independent coordinate pairs, each jointly Gaussian with correlation rho."""
    return -dims / 2 * math.log(1 - rho**2)


def correlated_gaussians(n: int, rho: float, dims: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(x, z), each (n, dims): z_i = rho x_i + sqrt(1 - rho^2) noise, so corr(x_i, z_i) = rho."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, dims))
    z = rho * x + math.sqrt(1 - rho**2) * rng.standard_normal((n, dims))
    return x, z


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m point_lerobot.analysis.mine",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_frame_arguments(parser, episodes=100)
    parser.add_argument(
        "--object",
        default="target",
        help=f"whose (x, y) is X: {', '.join(OBJECT_KINDS)} (every one of that kind) or e.g. target_1",
    )
    parser.add_argument("--camera", default=None, help="image key whose feature is Z (default: the first)")
    parser.add_argument(
        "--folds",
        type=int,
        default=None,
        help=f"test folds over the episodes (default: {FOLDS}, or 1 per episode)",
    )
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--hidden", type=int, default=128)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    for name in ("steps", "batch_size", "hidden"):
        if getattr(args, name) < 1:
            raise ValueError(f"`{name.replace('_', '-')}` must be at least 1. Got {getattr(args, name)}.")
    if args.folds is not None and not 2 <= args.folds <= args.episodes:
        raise ValueError(f"`folds` must be between 2 and `episodes` ({args.episodes}). Got {args.folds}.")
    frames = frames_from_args(args)
    camera = args.camera or next(iter(frames.features))
    if camera not in frames.features:
        raise ValueError(f"`camera` must be one of {list(frames.features)}. Got {camera!r}.")
    if args.object == "robot" and frames.frame_of(camera) == "robot":
        raise ValueError("`object` robot: the egocentric camera shows the robot at one spot in every frame.")
    positions = select_positions(frames.camera_positions(camera), args.object)
    estimate = estimate_mi(
        positions,
        frames.features[camera],
        frames.episodes,
        folds=args.folds,
        steps=args.steps,
        batch_size=args.batch_size,
        hidden=args.hidden,
        lr=args.lr,
        seed=args.seed,
        progress=True,
    )
    result = {"checkpoint": str(args.checkpoint), "task": args.task, "object": args.object, "camera": camera}
    result["frame_of"] = frames.frame_of(camera)
    emit({**result, **frames.summary(), **estimate}, args.out)


if __name__ == "__main__":
    raise SystemExit(run_command(main))
