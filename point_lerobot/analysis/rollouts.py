"""The frames the feature analyses share: the scripted expert plays held-out layouts (validation seeds by
default), so that every checkpoint sees the same states whatever it would have done, and each frame keeps
the model's per-camera features, its argmax, the expert's action and the true positions of every object.

Object names: `robot`, `goal` (the centre of the goal region), `target_0`, `target_1`, ... (blocks of the
goal colour) and `distractor_0`, ... (the others), each an (x, y) in the arena's [-1, 1] coordinates.
An egocentric camera turns with the robot, so what its image shows is each object's position in the
robot's frame (`Frames.camera_positions`): the analyses read positions in the frame of the camera whose
feature they probe.
"""

import argparse
import json
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from point_lerobot.envs.magical.tasks import NAMESPACE
from point_lerobot.envs.worlds import MAGICAL
from point_lerobot.seeds import LEROBOT_EVAL, TEST, VALIDATION

OBJECT_KINDS = ("robot", "goal", "target", "distractor")
VIEWS = ("allo", "ego")
IMAGE_KEY = "observation.image"
CAMERA_PREFIX = "observation.images."
STATE_DIM = 4
STD_FLOOR = 0.1
"""A feature's scale is at least this share of the median live feature's (`standardise`)."""
FORBIDDEN_SEEDS = {"test": TEST, "LeRobot's default evaluation": LEROBOT_EVAL}
"""Diagnostics never look at the layouts results are reported on."""


@dataclass(frozen=True)
class ObservationSpec:
    """How the env must be built so that it gives the observations a checkpoint was trained on."""

    image_size: int
    view: str
    """The env's `view`: allo, ego, or both when the checkpoint names its cameras."""
    cameras: dict[str, str | None]
    """Image key -> env camera in `pixels` (None: `pixels` is the image itself)."""

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return {"image_size": self.image_size, "view": self.view}


def check_point_bc(config) -> None:
    """The analyses read `PointBCModel` features; anything else gets one clear line."""
    if config.type != "point_bc":
        raise ValueError(f"the checkpoint must be a point_bc policy. Got type '{config.type}'.")
    if getattr(config, "n_obs_steps", 1) < 1:
        raise ValueError(f"`n_obs_steps` must be at least 1. Got {config.n_obs_steps}.")


def observation_spec(config, view: str | None = None) -> ObservationSpec:
    """Image size and view from the checkpoint's image features; `view` names the camera of a checkpoint
    with one unnamed image (`observation.image`), which neither the checkpoint nor its dataset records:
    guessing it would probe an egocentric model on allocentric frames without a word."""
    keys = list(config.image_features)
    shapes = {tuple(config.image_features[key].shape) for key in keys}
    if len(shapes) != 1 or len(next(iter(shapes))) != 3:
        raise ValueError(f"the checkpoint's images must share one (3, S, S) shape. Got {sorted(shapes)}.")
    channels, height, width = next(iter(shapes))
    if channels != 3 or height != width:
        raise ValueError(f"MatchRegion cameras are square RGB images. Got shape {(channels, height, width)}.")
    state = config.robot_state_feature
    if state is not None and tuple(state.shape) != (STATE_DIM,):
        raise ValueError(f"MatchRegion's state has shape ({STATE_DIM},). Got {tuple(state.shape)}.")
    if view is not None and view not in VIEWS:
        raise ValueError(f"`view` must be one of {list(VIEWS)}. Got {view!r}.")
    if keys == [IMAGE_KEY]:
        if view is None:
            raise ValueError(
                f"the checkpoint reads one image ({IMAGE_KEY}) and does not record its camera: pass "
                "--view allo or --view ego, the view its dataset was collected with"
            )
        return ObservationSpec(height, view, {IMAGE_KEY: None})
    cameras = {key: key.removeprefix(CAMERA_PREFIX) for key in keys}
    if not all(key.startswith(CAMERA_PREFIX) and cam in VIEWS for key, cam in cameras.items()):
        raise ValueError(
            f"the checkpoint's image features must be {IMAGE_KEY} or {CAMERA_PREFIX}allo/ego. Got {keys}."
        )
    if view is not None and len(cameras) == 1 and view not in cameras.values():
        raise ValueError(f"the checkpoint reads camera {keys[0]}; `view` {view!r} contradicts it.")
    return ObservationSpec(height, "both", cameras)


def object_positions(env: gym.Env) -> dict[str, np.ndarray]:
    """The true (x, y) of every object now, read from the env's physics and layout."""
    env = env.unwrapped
    x0, y0, x1, y1 = env.layout.goal
    positions = {
        "robot": np.array(env.world.robot.body.position, dtype=np.float64),
        "goal": np.array([(x0 + x1) / 2, (y0 + y1) / 2]),
    }
    targets = set(env.layout.target_ids)
    kinds = {"target": 0, "distractor": 0}
    for i, block in enumerate(env.world.blocks):
        kind = "target" if i in targets else "distractor"
        positions[f"{kind}_{kinds[kind]}"] = np.array(block.body.position, dtype=np.float64)
        kinds[kind] += 1
    return positions


@dataclass
class Episode:
    """One expert episode: the observation before each action, that action and the objects' positions."""

    seed: int
    observations: list[dict[str, Any]]
    expert_actions: np.ndarray  # (T,)
    positions: dict[str, np.ndarray]  # name -> (T, 2)
    headings: np.ndarray  # (T,) the robot's angle, radians
    success: bool
    renders: list[np.ndarray] | None = None
    """env.render() of each frame, when asked for (figures)."""


def expert_episodes(
    task: str, seeds: list[int], spec: ObservationSpec, keep_renders: bool = False
) -> Iterator[Episode]:
    """The scripted expert's episode on each seed's layout (deterministic per layout)."""
    from point_lerobot.envs.magical.expert import MatchRegionExpert

    MAGICAL.check_task(task)
    env = gym.make(f"{NAMESPACE}/{task}", disable_env_checker=True, **spec.env_kwargs)
    expert = MatchRegionExpert(env)
    try:
        for seed in seeds:
            obs, info = env.reset(seed=seed)
            expert.reset()
            observations, actions, renders, positions, headings = [], [], [], [], []
            done = False
            while not done:
                observations.append(obs)
                positions.append(object_positions(env))
                headings.append(env.unwrapped.world.robot.body.angle)
                if keep_renders:
                    renders.append(env.render())
                action = expert.act()
                actions.append(action)
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
            stacked = {name: np.stack([p[name] for p in positions]) for name in positions[0]}
            yield Episode(
                seed,
                observations,
                np.array(actions),
                stacked,
                np.array(headings),
                bool(info.get("is_success", False)),
                renders if keep_renders else None,
            )
    finally:
        env.close()


def camera_image(observation: dict[str, Any], spec: ObservationSpec, key: str) -> np.ndarray:
    """The (S, S, 3) image of feature `key` in a raw env observation."""
    camera = spec.cameras[key]
    return observation["pixels"] if camera is None else observation["pixels"][camera]


def model_batch(preprocessor, observations: list[dict[str, Any]]) -> dict[str, torch.Tensor]:
    """Raw env observations -> the preprocessed batch the policy reads (as lerobot-eval builds it)."""
    from lerobot.envs.utils import preprocess_observation

    first = observations[0]["pixels"]
    if isinstance(first, dict):
        pixels: Any = {cam: np.stack([o["pixels"][cam] for o in observations]) for cam in first}
    else:
        pixels = np.stack([o["pixels"] for o in observations])
    raw = {"pixels": pixels, "agent_pos": np.stack([o["agent_pos"] for o in observations])}
    return preprocessor(preprocess_observation(raw))


def stack_history(images: torch.Tensor, n_obs_steps: int) -> torch.Tensor:
    """One episode's frames (T, C, H, W) in order -> (T, n * C, H, W): each frame with the n - 1 before it,
    oldest first on channels, the first frame repeated before the episode starts; what `point_bc`'s
    `select_action` queue stacks after `reset` (and LeRobot's reader clamps to in training)."""
    if n_obs_steps == 1:
        return images
    steps = torch.arange(len(images), device=images.device)
    idx = (steps[:, None] + torch.arange(1 - n_obs_steps, 1, device=images.device)).clamp_min(0)  # (T, n)
    return images[idx].flatten(1, 2)


def encoder_inputs(policy, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Image key -> what its encoder takes, from a batch of one episode's consecutive frames."""
    n_obs_steps = getattr(policy.config, "n_obs_steps", 1)
    return {key: stack_history(batch[key], n_obs_steps) for key in policy.model.image_keys}


@torch.no_grad()
def encode(policy, batch: dict[str, torch.Tensor]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(image key -> (T, feature_dim) encoder features, (T,) argmax actions) of one episode's consecutive
    frames, model in eval mode, fp32."""
    logits, features = policy.model(encoder_inputs(policy, batch), batch.get("observation.state"))
    feats = {key: f.float().cpu().numpy() for key, f in features.items()}
    return feats, logits.argmax(dim=1).cpu().numpy()


@dataclass
class Frames:
    """Every frame of the expert's episodes, with one checkpoint's features of it."""

    features: dict[str, np.ndarray]  # image key -> (N, feature_dim)
    positions: dict[str, np.ndarray]  # object -> (N, 2), arena coordinates
    headings: np.ndarray  # (N,) the robot's angle
    episodes: np.ndarray  # (N,) episode number, for splits by episode
    expert_actions: np.ndarray  # (N,)
    policy_actions: np.ndarray  # (N,)
    seeds: list[int]
    expert_success: float
    spec: ObservationSpec

    @property
    def num_frames(self) -> int:
        return len(self.episodes)

    def frame_of(self, key: str) -> str:
        """The frame `camera_positions` gives camera `key`'s positions in: `robot` for the egocentric
        camera, else `arena`."""
        return "robot" if (self.spec.cameras[key] or self.spec.view) == "ego" else "arena"

    def camera_positions(self, key: str) -> dict[str, np.ndarray]:
        """Where each object is in what camera `key` shows: arena coordinates for the fixed camera; for
        the egocentric one, the robot's frame (x to its right, y ahead), without the robot itself, which
        that camera always shows at one spot."""
        if self.frame_of(key) == "arena":
            return self.positions
        robot = self.positions["robot"]
        c, s = np.cos(self.headings)[:, None], np.sin(self.headings)[:, None]
        relative = {}
        for name, p in self.positions.items():
            if name != "robot":
                d = p - robot
                relative[name] = np.concatenate([c * d[:, :1] + s * d[:, 1:], c * d[:, 1:] - s * d[:, :1]], 1)
        return relative

    @property
    def bc_accuracy(self) -> float:
        """Share of frames whose expert action is the policy's argmax."""
        return float(np.mean(self.policy_actions == self.expert_actions))

    def summary(self) -> dict[str, Any]:
        return {
            "episodes": len(self.seeds),
            "seeds": [self.seeds[0], self.seeds[-1]],
            "frames": self.num_frames,
            "bc_accuracy": self.bc_accuracy,
            "expert_success": self.expert_success,
            "view": self.spec.view,
            "image_size": self.spec.image_size,
        }


def collect_frames(
    policy, preprocessor, task: str, seeds: list[int], view: str | None = None, progress: bool = True
) -> Frames:
    """Roll the expert on each seed and encode every frame with the checkpoint's model."""
    check_point_bc(policy.config)
    spec = observation_spec(policy.config, view)
    feats: dict[str, list[np.ndarray]] = {key: [] for key in policy.model.image_keys}
    positions: dict[str, list[np.ndarray]] = {}
    episodes, headings, expert, predicted, solved = [], [], [], [], []
    rollouts = expert_episodes(task, seeds, spec)
    bar = tqdm(rollouts, total=len(seeds), desc="expert rollouts", disable=not progress)
    for number, episode in enumerate(bar):
        episode_feats, actions = encode(policy, model_batch(preprocessor, episode.observations))
        for key, f in episode_feats.items():
            feats[key].append(f)
        for name, p in episode.positions.items():
            positions.setdefault(name, []).append(p)
        episodes.append(np.full(len(actions), number))
        headings.append(episode.headings)
        expert.append(episode.expert_actions)
        predicted.append(actions)
        solved.append(episode.success)
    return Frames(
        features={key: np.concatenate(f) for key, f in feats.items()},
        positions={name: np.concatenate(p) for name, p in positions.items()},
        headings=np.concatenate(headings),
        episodes=np.concatenate(episodes),
        expert_actions=np.concatenate(expert),
        policy_actions=np.concatenate(predicted),
        seeds=list(seeds),
        expert_success=float(np.mean(solved)),
        spec=spec,
    )


def standardise(train: np.ndarray, *others: np.ndarray) -> list[np.ndarray]:
    """Per-feature z-scores, each feature's scale floored at STD_FLOOR of the typical live one: a ReLU
    that fires on a handful of training frames would otherwise have a tiny scale, and its first firing on a
    held-out frame a z-score in the thousands that swamps the fit."""
    mean, std = train.mean(axis=0), train.std(axis=0)
    live = std[std > 1e-8]
    floor = STD_FLOOR * float(np.median(live)) if live.size else 1.0
    return [(a - mean) / np.maximum(std, floor) for a in (train, *others)]


def select_positions(positions: dict[str, np.ndarray], name: str) -> np.ndarray:
    """(N, 2k): one object's (x, y) (`target_1`), or every object of a kind side by side (`target`)."""
    if name in positions:
        return positions[name]
    chosen = [positions[n] for n in positions if n.rsplit("_", 1)[0] == name]
    if not chosen:
        raise ValueError(f"`object` must be one of {sorted({*OBJECT_KINDS, *positions})} here. Got {name!r}.")
    return np.concatenate(chosen, axis=1)


def episode_split(
    episodes: np.ndarray, test_fraction: float = 0.2, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(train mask, test mask) over frames, holding out whole episodes, so near-duplicate consecutive frames
    never sit on both sides."""
    ids = np.unique(episodes)
    if len(ids) < 2:
        raise ValueError(f"a split by episode needs at least 2 episodes. Got {len(ids)}.")
    n_test = min(len(ids) - 1, max(1, round(test_fraction * len(ids))))
    test_ids = np.random.default_rng(seed).permutation(ids)[:n_test]
    test = np.isin(episodes, test_ids)
    return ~test, test


def check_diagnostic_seeds(seeds: list[int]) -> None:
    for name, allowed_not in FORBIDDEN_SEEDS.items():
        inside = [s for s in seeds if s in allowed_not]
        if inside:
            raise ValueError(
                f"seeds {inside[:3]} lie in the {name} range {allowed_not.start}-{allowed_not.stop - 1}; "
                f"diagnostics use other layouts (default: validation, from {VALIDATION.start})."
            )


def add_frame_arguments(parser: argparse.ArgumentParser, episodes: int) -> None:
    """The options every frame-based analysis takes."""
    parser.add_argument("checkpoint", type=Path, help="a pretrained_model folder of a point_bc policy")
    parser.add_argument("--task", default="MR-T1D-v0", help="a MatchRegion task, e.g. MR-T1D-v0")
    parser.add_argument(
        "--view", choices=VIEWS, default=None, help="camera of a one-image checkpoint (required for one)"
    )
    parser.add_argument("--episodes", type=int, default=episodes, help="expert episodes (layouts)")
    parser.add_argument(
        "--seeds-from", type=int, default=VALIDATION.start, help="first layout seed (default: validation)"
    )
    parser.add_argument("--device", default=None, help="torch device (default: cuda when present, else cpu)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")


def seeds_from_args(args: argparse.Namespace) -> list[int]:
    if args.episodes < 2:
        raise ValueError(f"`episodes` must be at least 2 (the split is by episode). Got {args.episodes}.")
    seeds = list(range(args.seeds_from, args.seeds_from + args.episodes))
    check_diagnostic_seeds(seeds)
    return seeds


def default_device(device: str | None) -> str:
    return device or ("cuda" if torch.cuda.is_available() else "cpu")


def frames_from_args(args: argparse.Namespace) -> Frames:
    """Load the checkpoint named on the command line and collect its frames."""
    from point_lerobot.analysis.checkpoint import load_policy

    seeds = seeds_from_args(args)
    MAGICAL.check_task(args.task)
    if not (args.checkpoint / "config.json").is_file():
        raise FileNotFoundError(f"{args.checkpoint} is not a pretrained_model folder (it has no config.json)")
    policy, preprocessor = load_policy(args.checkpoint, default_device(args.device))
    return collect_frames(policy, preprocessor, args.task, seeds, args.view)


def emit(result: dict[str, Any], out: Path | None) -> None:
    """JSON on stdout, and in `out` when given."""
    text = json.dumps(result, indent=2, allow_nan=False)
    print(text)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")


def run_command(main_fn, argv: list[str] | None = None) -> int:
    """Bad input -> one line on stderr and exit status 2, never a traceback."""
    try:
        main_fn(argv)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
