"""What the GradCAM++ figures share: a checkpoint's map for a batch of frames, the map laid over the frame
the people look at, and saving the figure; so `heatmaps` and `figure4` draw maps the same way."""

from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402


def gradcam_maps(policy, images: dict[str, torch.Tensor], state: torch.Tensor | None, key: str) -> np.ndarray:
    """(B, h, w) GradCAM++ maps in [0, 1] of camera `key` for the policy's argmax, from its own batched
    GradCAM++ (the maps POINT samples from); `images` as the encoders take them (frames stacked)."""
    with torch.enable_grad():
        maps = policy.model.gradcam_maps(images, state, [key])
    return maps[key].detach().float().cpu().numpy()


def overlay(frame: np.ndarray, cam: np.ndarray) -> np.ndarray:
    """The map (h, w) in [0, 1], resized to the frame (H, W, 3) uint8 and blended in with the jet colours."""
    heat = cv2.resize(cam.astype(np.float32), frame.shape[:2][::-1], interpolation=cv2.INTER_LINEAR)
    colour = (plt.get_cmap("jet")(heat)[..., :3] * 255).astype(np.uint8)
    return (0.55 * frame + 0.45 * colour).astype(np.uint8)


def display_frame(camera_image: np.ndarray, render: np.ndarray | None, camera: str | None) -> np.ndarray:
    """The frame a map is drawn on: the env's large render when the camera is the allocentric one (the
    same view, sharper), else the camera image the model saw, enlarged without smoothing."""
    if render is not None and camera == "allo":
        return render
    size = render.shape[0] if render is not None else 4 * camera_image.shape[0]
    return cv2.resize(camera_image, (size, size), interpolation=cv2.INTER_NEAREST)


def save_figure(fig, out: str | Path, dpi: int = 100) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
