"""GradCAM++ heatmaps of a trained `point_bc` checkpoint over evaluation frames, as a PNG grid.

The checkpoint is loaded through LeRobot's own factory (the policy is found by its registered type), and
the maps come from the policy's own batched GradCAM++, so the figure shows what the regularizer sees.

Usage: python -m point_lerobot.analysis.heatmaps CHECKPOINT/pretrained_model --task MR-T1-v0 --view allo \
    --out x.png
"""

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from point_lerobot.analysis.checkpoint import load_policy
from point_lerobot.analysis.overlays import gradcam_maps, overlay, plt, save_figure
from point_lerobot.analysis.rollouts import VIEWS, encoder_inputs, observation_spec, run_command
from point_lerobot.envs.magical.tasks import NAMESPACE
from point_lerobot.seeds import LEROBOT_EVAL_SEED


def rollout_maps(
    policy, preprocessor, task: str, seed: int, times: list[int], view: str | None = None
) -> list[tuple]:
    """Runs the policy on one layout; at the chosen steps keeps (render, map, action)."""
    from lerobot.envs.utils import preprocess_observation

    env = gym.make(f"{NAMESPACE}/{task}", **observation_spec(policy.config, view).env_kwargs)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    key = policy.model.image_keys[0]
    kept, seen = [], []
    for t in range(max(times) + 1):
        batch = preprocessor(preprocess_observation({k: v for k, v in obs.items()}))
        seen.append(batch)
        action = int(policy.select_action(batch)[0, 0])
        if t in times:
            episode = {k: torch.cat([b[k] for b in seen]) for k in policy.model.image_keys}
            images = {k: v[-1:] for k, v in encoder_inputs(policy, episode).items()}  # frames as it stacks
            cam = gradcam_maps(policy, images, batch.get("observation.state"), key)[0]
            kept.append((env.render(), cam, action, t))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return kept


def heatmap_grid(
    checkpoint: str | Path,
    task: str,
    out: str | Path,
    episodes: int = 3,
    frames: int = 4,
    view: str | None = None,
) -> Path:
    """A PNG with one row per evaluation layout and one column per time step; `view` as in
    rollouts.observation_spec (required for a one-image checkpoint)."""
    policy, preprocessor = load_policy(checkpoint)
    times = [int(t) for t in np.linspace(0, 24, frames)]
    fig, axes = plt.subplots(episodes, frames, figsize=(2.6 * frames, 2.8 * episodes), squeeze=False)
    for row in range(episodes):
        cells = rollout_maps(policy, preprocessor, task, LEROBOT_EVAL_SEED + row, times, view)
        for col, ax in enumerate(axes[row]):
            ax.axis("off")
            if col < len(cells):
                frame, cam, action, t = cells[col]
                ax.imshow(overlay(frame, cam))
                ax.set_title(f"seed {LEROBOT_EVAL_SEED + row}  t={t}  a={action}", fontsize=8)
    fig.suptitle(f"GradCAM++ at the last IMPALA stage, {task} (unseen layouts)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", help="a pretrained_model folder written by lerobot-train")
    parser.add_argument("--task", default="MR-T1-v0")
    parser.add_argument("--out", default="heatmaps.png")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--view", choices=VIEWS, default=None, help="camera of a one-image checkpoint")
    args = parser.parse_args(argv)
    print(f"wrote {heatmap_grid(args.checkpoint, args.task, args.out, args.episodes, view=args.view)}")


if __name__ == "__main__":
    raise SystemExit(run_command(main))
