"""GradCAM++ heatmaps of a trained `point_bc` checkpoint over evaluation frames, as a PNG grid.

The checkpoint is loaded through LeRobot's own factory (the policy is found by its registered type), and
the maps come from the policy's own batched GradCAM++, so the figure shows what the regularizer sees.

Usage: python -m point_lerobot.analysis.heatmaps CHECKPOINT/pretrained_model --task MR-T1-v0 --out x.png
"""

import argparse
from pathlib import Path

import cv2
import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from point_lerobot.analysis.checkpoint import load_policy  # noqa: E402
from point_lerobot.envs.magical.tasks import NAMESPACE  # noqa: E402

EVAL_SEED = 1000
"""LeRobot's first evaluation seed: these are the layouts `lerobot-eval` scores."""


def rollout_maps(policy, preprocessor, task: str, seed: int, times: list[int]) -> list[tuple]:
    """Runs the policy on one layout; at the chosen steps keeps (render, map, action)."""
    from lerobot.envs.utils import preprocess_observation

    env = gym.make(f"{NAMESPACE}/{task}")
    obs, _ = env.reset(seed=seed)
    key = policy.model.image_keys[0]
    kept = []
    for t in range(max(times) + 1):
        batch = preprocessor(preprocess_observation({k: v for k, v in obs.items()}))
        images = {k: batch[k] for k in policy.model.image_keys}
        action = int(policy.select_action(batch)[0, 0])
        if t in times:
            with torch.enable_grad():
                maps = policy.model.gradcam_maps(images, batch.get("observation.state"), [key])
            kept.append((env.render(), maps[key][0].detach().cpu().numpy(), action, t))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return kept


def overlay(frame: np.ndarray, cam: np.ndarray) -> np.ndarray:
    heat = cv2.resize(cam.astype(np.float32), frame.shape[:2][::-1], interpolation=cv2.INTER_LINEAR)
    colour = (plt.get_cmap("jet")(heat)[..., :3] * 255).astype(np.uint8)
    return (0.55 * frame + 0.45 * colour).astype(np.uint8)


def heatmap_grid(
    checkpoint: str | Path, task: str, out: str | Path, episodes: int = 3, frames: int = 4
) -> Path:
    """A PNG with one row per evaluation layout and one column per time step."""
    policy, preprocessor = load_policy(checkpoint)
    times = [int(t) for t in np.linspace(0, 24, frames)]
    fig, axes = plt.subplots(episodes, frames, figsize=(2.6 * frames, 2.8 * episodes), squeeze=False)
    for row in range(episodes):
        cells = rollout_maps(policy, preprocessor, task, EVAL_SEED + row, times)
        for col, ax in enumerate(axes[row]):
            ax.axis("off")
            if col < len(cells):
                frame, cam, action, t = cells[col]
                ax.imshow(overlay(frame, cam))
                ax.set_title(f"seed {EVAL_SEED + row}  t={t}  a={action}", fontsize=8)
    fig.suptitle(f"GradCAM++ at the last IMPALA stage, {task} (unseen layouts)", fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", help="a pretrained_model folder written by lerobot-train")
    parser.add_argument("--task", default="MR-T1-v0")
    parser.add_argument("--out", default="heatmaps.png")
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    print(f"wrote {heatmap_grid(args.checkpoint, args.task, args.out, args.episodes)}")


if __name__ == "__main__":
    main()
