"""The POINT paper's Figure 4: GradCAM++ maps of a dropout checkpoint against a POINT checkpoint on the
same MR-T1D frames, one PNG. The scripted expert plays validation layouts, so both models are shown
identical frames whatever either would have done; each map explains that model's own argmax.

    python -m point_lerobot.analysis.figure4 DROPOUT_CKPT POINT_CKPT --task MR-T1D-v0 --view ego
        --out fig4.png
"""

import argparse
from pathlib import Path

import numpy as np

from point_lerobot.analysis.checkpoint import load_policy
from point_lerobot.analysis.overlays import display_frame, gradcam_maps, overlay, plt, save_figure
from point_lerobot.analysis.rollouts import (
    VIEWS,
    camera_image,
    check_diagnostic_seeds,
    check_point_bc,
    default_device,
    encoder_inputs,
    expert_episodes,
    model_batch,
    observation_spec,
    run_command,
)
from point_lerobot.envs.worlds import MAGICAL
from point_lerobot.seeds import VALIDATION

LABELS = ("dropout", "POINT")


def frame_times(length: int, per_episode: int) -> list[int]:
    """`per_episode` steps spread from the first frame to the last of an episode of `length` frames."""
    return sorted({int(t) for t in np.linspace(0, length - 1, per_episode).round()})


def figure4(
    checkpoints: tuple[str | Path, str | Path],
    task: str,
    out: str | Path,
    seeds: list[int],
    per_episode: int = 2,
    view: str | None = None,
    device: str | None = None,
) -> Path:
    """A PNG: the frames on top, then one row of overlaid maps per checkpoint (dropout, then POINT)."""
    MAGICAL.check_task(task)
    check_diagnostic_seeds(seeds)
    models = []
    for path in checkpoints:
        if not (Path(path) / "config.json").is_file():
            raise FileNotFoundError(f"{path} is not a pretrained_model folder (it has no config.json)")
        policy, preprocessor = load_policy(path, default_device(device))
        check_point_bc(policy.config)
        models.append((policy, preprocessor, observation_spec(policy.config, view)))
    spec = models[0][2]
    if models[1][2] != spec:
        raise ValueError(
            f"the two checkpoints read different observations, so no frame suits both: {spec}, {models[1][2]}"
        )

    episodes = list(expert_episodes(task, seeds, spec, keep_renders=True))
    cells = [(e, t) for e in episodes for t in frame_times(len(e.observations), per_episode)]
    rows = []
    for policy, preprocessor, _ in models:
        key = policy.model.image_keys[0]
        camera = spec.cameras[key] or spec.view
        frames, maps = [], []
        for episode in episodes:
            times = frame_times(len(episode.observations), per_episode)
            batch = model_batch(preprocessor, episode.observations)  # the whole episode: frames stack
            images = {k: v[times] for k, v in encoder_inputs(policy, batch).items()}
            state = batch.get("observation.state")
            maps.extend(gradcam_maps(policy, images, None if state is None else state[times], key))
            for t in times:
                frames.append(
                    display_frame(
                        camera_image(episode.observations[t], spec, key), episode.renders[t], camera
                    )
                )
        rows.append((frames, maps, policy.config.regularizer, key))

    fig, axes = plt.subplots(3, len(cells), figsize=(2.4 * len(cells), 7.6), squeeze=False)
    for col, (episode, t) in enumerate(cells):
        axes[0, col].imshow(rows[0][0][col])
        axes[0, col].set_title(f"seed {episode.seed}  t={t}", fontsize=8)
        for row, (frames, maps, _, _) in enumerate(rows, start=1):
            axes[row, col].imshow(overlay(frames[col], maps[col]))
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0, 0].set_ylabel("frame", fontsize=9)
    for row, (label, (_, _, regularizer, _key)) in enumerate(zip(LABELS, rows, strict=True), start=1):
        axes[row, 0].set_ylabel(f"{label}\n(regularizer={regularizer})", fontsize=9)
    fig.suptitle(f"GradCAM++ of each model's action, {task}, the expert's frames ({rows[0][3]})", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, out)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m point_lerobot.analysis.figure4",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("dropout", type=Path, help="pretrained_model folder of the dropout checkpoint")
    parser.add_argument("point", type=Path, help="pretrained_model folder of the POINT checkpoint")
    parser.add_argument("--task", default="MR-T1D-v0")
    parser.add_argument("--out", type=Path, default=Path("fig4.png"))
    parser.add_argument("--episodes", type=int, default=3, help="layouts shown")
    parser.add_argument("--frames-per-episode", type=int, default=2)
    parser.add_argument("--seeds-from", type=int, default=VALIDATION.start, help="first layout seed")
    parser.add_argument(
        "--view", choices=VIEWS, default=None, help="camera of one-image checkpoints (required)"
    )
    parser.add_argument("--device", default=None)
    args = parser.parse_args(argv)
    for name in ("episodes", "frames_per_episode"):
        if getattr(args, name) < 1:
            raise ValueError(f"`{name.replace('_', '-')}` must be at least 1. Got {getattr(args, name)}.")
    seeds = list(range(args.seeds_from, args.seeds_from + args.episodes))
    checkpoints = (args.dropout, args.point)
    out = figure4(checkpoints, args.task, args.out, seeds, args.frames_per_episode, args.view, args.device)
    print(f"wrote {out}")


if __name__ == "__main__":
    raise SystemExit(run_command(main))
