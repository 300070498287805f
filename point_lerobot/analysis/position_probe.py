"""How much absolute position a checkpoint's features hold: a ridge regression from each camera's encoder
feature to the true (x, y) of the robot, every target, every distractor and the goal, scored by held-out
R^2. POINT aims to remove position from the features, so its R^2 should drop against vanilla BC while
the BC accuracy (reported on the same frames) stays. Positions are those the camera shows: arena
coordinates for the fixed camera, the robot's frame for the egocentric one (which turns with the robot;
its R^2 of arena positions is reported beside).

    python -m point_lerobot.analysis.position_probe CHECKPOINT --task MR-T1D-v0 --view ego
        [--episodes 100] [--out F]

Frames come from the scripted expert on validation layouts (`rollouts.py`); the split holds out whole
episodes; features are standardised and the ridge strength is chosen per coordinate by cross-validation
over the training episodes only.
"""

import argparse
from typing import Any

import numpy as np

from point_lerobot.analysis.rollouts import (
    Frames,
    add_frame_arguments,
    emit,
    episode_split,
    frames_from_args,
    run_command,
    standardise,
)

ALPHAS = np.logspace(-2, 5, 15)
"""Ridge strengths tried, for standardised features (the penalty is alpha * ||w||^2)."""
FOLDS = 5


def ridge_predictions(
    x_train: np.ndarray, y_train: np.ndarray, x_eval: np.ndarray, alphas: np.ndarray
) -> np.ndarray:
    """(len(alphas), n_eval, k) predictions of closed-form ridge fits, one per alpha, from one SVD of the
    standardised training features; the intercept is the training mean of y (not penalised)."""
    x_train, x_eval = standardise(x_train, x_eval)
    y_mean = y_train.mean(axis=0)
    u, s, vt = np.linalg.svd(x_train, full_matrices=False)  # x = u diag(s) vt
    uty = u.T @ (y_train - y_mean)  # (r, k)
    projected = x_eval @ vt.T  # (n_eval, r)
    shrink = s[None, :] / (s[None, :] ** 2 + alphas[:, None])  # (A, r)
    return np.einsum("er,ar,rk->aek", projected, shrink, uty) + y_mean


def r2_scores(y: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """(k,) coefficient of determination per column, against the evaluated set's own mean (as sklearn)."""
    residual = ((y - predicted) ** 2).sum(axis=0)
    total = ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    return 1.0 - residual / np.where(total > 0, total, np.nan)


def choose_alphas(
    x: np.ndarray, y: np.ndarray, groups: np.ndarray, alphas: np.ndarray = ALPHAS, folds: int = FOLDS
) -> np.ndarray:
    """(k,) the alpha with the least cross-validated squared error for each column of y, with folds made
    of whole groups (episodes)."""
    ids = np.random.default_rng(0).permutation(np.unique(groups))
    folds = min(folds, len(ids))
    if folds < 2:
        raise ValueError(f"cross-validation needs at least 2 training episodes. Got {len(ids)}.")
    errors = np.zeros((len(alphas), y.shape[1]))
    for fold_ids in np.array_split(ids, folds):
        held = np.isin(groups, fold_ids)
        predicted = ridge_predictions(x[~held], y[~held], x[held], alphas)
        errors += ((predicted - y[held]) ** 2).sum(axis=1)
    return alphas[errors.argmin(axis=0)]


def ridge_r2(
    features: np.ndarray,
    targets: np.ndarray,
    groups: np.ndarray,
    test_fraction: float = 0.2,
    seed: int = 0,
    alphas: np.ndarray = ALPHAS,
) -> dict[str, Any]:
    """Fit on (1 - test_fraction) of the groups, alpha per column by CV there; held-out R^2 per column."""
    train, test = episode_split(groups, test_fraction, seed)
    chosen = choose_alphas(features[train], targets[train], groups[train], alphas)
    predicted = np.empty((int(test.sum()), targets.shape[1]))
    for alpha in np.unique(chosen):
        columns = chosen == alpha
        fit = ridge_predictions(features[train], targets[train][:, columns], features[test], alpha[None])
        predicted[:, columns] = fit[0]
    return {
        "r2": r2_scores(targets[test], predicted),
        "alpha": chosen,
        "train_frames": int(train.sum()),
        "test_frames": int(test.sum()),
    }


def _finite_or_none(value: float) -> float | None:
    """R^2 is undefined (None in the JSON) for a coordinate that does not vary over the held-out frames,
    such as the goal's when one episode is held out."""
    return float(value) if np.isfinite(value) else None


def _object_r2(features: np.ndarray, positions: dict[str, np.ndarray], frames: Frames, test_fraction: float,
               seed: int) -> tuple[dict[str, dict], dict]:  # fmt: skip
    names = list(positions)
    targets = np.concatenate([positions[n] for n in names], axis=1)  # (N, 2 * objects)
    fit = ridge_r2(features, targets, frames.episodes, test_fraction, seed)
    r2 = [_finite_or_none(v) for v in fit["r2"]]
    objects = {
        name: {
            "x": r2[2 * i],
            "y": r2[2 * i + 1],
            "mean": _finite_or_none(np.mean(fit["r2"][2 * i : 2 * i + 2])),
            "alpha": [float(a) for a in fit["alpha"][2 * i : 2 * i + 2]],
        }
        for i, name in enumerate(names)
    }
    return objects, fit


def position_probe(frames: Frames, test_fraction: float = 0.2, seed: int = 0) -> dict[str, Any]:
    """-> {"frames", "bc_accuracy", ..., "r2": {camera: {object: {"x", "y", "mean", "alpha"}}}}: positions
    in each camera's own frame ("frame_of": arena or robot); an egocentric camera's R^2 of arena
    positions is also given, as "r2_arena"."""
    result: dict[str, Any] = frames.summary()
    result["frame_of"], result["r2"], result["r2_arena"] = {}, {}, {}
    for camera, features in frames.features.items():
        result["frame_of"][camera] = frames.frame_of(camera)
        objects, fit = _object_r2(features, frames.camera_positions(camera), frames, test_fraction, seed)
        result["r2"][camera] = objects
        result["train_frames"], result["test_frames"] = fit["train_frames"], fit["test_frames"]
        if frames.frame_of(camera) == "robot":
            arena, _ = _object_r2(features, frames.positions, frames, test_fraction, seed)
            result["r2_arena"][camera] = arena
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m point_lerobot.analysis.position_probe",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_frame_arguments(parser, episodes=100)
    parser.add_argument("--test-fraction", type=float, default=0.2, help="share of episodes held out")
    args = parser.parse_args(argv)
    if not 0 < args.test_fraction < 1:
        raise ValueError(f"`test-fraction` must be in (0, 1). Got {args.test_fraction}.")
    frames = frames_from_args(args)
    result = {"checkpoint": str(args.checkpoint), "task": args.task}
    emit({**result, **position_probe(frames, args.test_fraction)}, args.out)


if __name__ == "__main__":
    raise SystemExit(run_command(main))
