"""How well a checkpoint fits its data: the share of a dataset's frames whose expert action is the
policy's argmax, in eval mode and fp32 (the batch accuracy in LeRobot's training log is one noisy batch,
taken in training mode).

    python -m point_lerobot.analysis.frame_accuracy CHECKPOINT --root DATA [--batch-size 256]
"""

import argparse
import json
from pathlib import Path

import torch
from tqdm import tqdm

from point_lerobot.analysis.checkpoint import load_policy


@torch.no_grad()
def frame_accuracy(checkpoint: str | Path, root: str | Path, batch_size: int = 256) -> dict[str, float]:
    """-> {"frame_accuracy", "frames"} over every frame of the dataset at `root`."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.constants import ACTION

    policy, preprocessor = load_policy(checkpoint)
    dataset = LeRobotDataset(f"local/{Path(root).name}", root=root)
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size)
    right = total = 0
    for batch in tqdm(loader, desc="frame accuracy", leave=False):
        batch = preprocessor(batch)
        predicted = policy.select_action(batch).reshape(-1)
        expert = batch[ACTION].reshape(predicted.shape[0], -1)[:, 0].to(predicted.dtype)
        right += int((predicted == expert).sum())
        total += predicted.shape[0]
    return {"frame_accuracy": right / total, "frames": total}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("checkpoint", type=Path, help="a pretrained_model folder")
    parser.add_argument("--root", type=Path, required=True, help="the dataset root")
    parser.add_argument("--batch-size", type=int, default=256)
    args = parser.parse_args()
    print(json.dumps(frame_accuracy(args.checkpoint, args.root, args.batch_size)))


if __name__ == "__main__":
    main()
