"""The LeRobot feature schema of an env, and the one `Frame` record the recorder, the MCAP log and the
converter all pass around, so a dataset rebuilt from a log is the dataset that was recorded."""

from dataclasses import asdict, dataclass, replace

import numpy as np
from gymnasium import spaces

IMAGE_NAMES = ["height", "width", "channels"]
ACTION = "action"
EXECUTED_ACTION = "executed_action"
"""The action the env ran: the expert's label except where DART noise replaced it."""
ACTION_ENCODINGS = ("id", "onehot")
EPISODE_SEED = "episode_seed"
"""The `env.reset(seed=...)` that drew the episode's layout, so any episode can be replayed."""
SCORE = "next.score"
"""The env's score after the frame's action was executed (success is a score of 1; each extra column
costs LeRobot's PNG writer about 0.05 ms a frame, so success is not stored twice)."""


@dataclass
class Frame:
    images: dict[str, np.ndarray]
    """Camera name -> HWC uint8 image."""
    state: np.ndarray
    action: int
    executed_action: int
    score: float
    success: bool


@dataclass(frozen=True)
class Schema:
    """Which cameras an env has and how its observation maps onto LeRobot's dataset keys."""

    cameras: tuple[str, ...]
    multi_camera: bool
    """True when `pixels` is a dict of cameras (keys `observation.images.<camera>`)."""
    image_shape: tuple[int, int, int]
    state_names: tuple[str, ...]
    n_actions: int = 0
    """The env's discrete action count (0 where it was not recorded: logs of older collectors)."""
    onehot_actions: bool = False
    """`action` as a float32 one-hot vector of n_actions instead of an int64 id: what LeRobot's
    continuous-action policies (ACT, diffusion) regress; the envs play a vector's argmax."""

    @classmethod
    def from_space(
        cls, space: spaces.Dict, camera: str, state_names: tuple[str, ...], n_actions: int = 0
    ) -> "Schema":
        """`camera` names the single camera when `pixels` is one image (it becomes the MCAP topic)."""
        pixels = space["pixels"]
        multi = isinstance(pixels, spaces.Dict)
        cameras = tuple(pixels.spaces) if multi else (camera,)
        shape = next(iter(pixels.spaces.values())).shape if multi else pixels.shape
        if len(state_names) != space["agent_pos"].shape[0]:
            raise ValueError(
                f"{len(state_names)} state names for a state of shape {space['agent_pos'].shape}"
            )
        return cls(cameras, multi, tuple(int(s) for s in shape), tuple(state_names), int(n_actions))

    @classmethod
    def from_dict(cls, d: dict) -> "Schema":
        return cls(
            tuple(d["cameras"]),
            bool(d["multi_camera"]),
            tuple(d["image_shape"]),
            tuple(d["state_names"]),
            int(d.get("n_actions", 0)),
            bool(d.get("onehot_actions", False)),
        )

    def with_action_encoding(self, encoding: str) -> "Schema":
        """`id` (int64, shape (1,)) or `onehot` (float32, shape (n_actions,))."""
        if encoding not in ACTION_ENCODINGS:
            raise ValueError(f"action encoding must be one of {list(ACTION_ENCODINGS)}. Got {encoding!r}.")
        if encoding == "onehot" and self.n_actions < 2:
            raise ValueError("one-hot actions need the env's action count, which this recording lacks")
        return replace(self, onehot_actions=encoding == "onehot")

    def to_dict(self) -> dict:
        return asdict(self)

    def image_key(self, camera: str) -> str:
        return f"observation.images.{camera}" if self.multi_camera else "observation.image"

    def features(self, video: bool) -> dict[str, dict]:
        image = {"dtype": "video" if video else "image", "shape": self.image_shape, "names": IMAGE_NAMES}
        scalar = {"shape": (1,), "names": None}
        return {
            **{self.image_key(c): dict(image) for c in self.cameras},
            "observation.state": {
                "dtype": "float32",
                "shape": (len(self.state_names),),
                "names": list(self.state_names),
            },
            ACTION: (
                {"dtype": "float32", "shape": (self.n_actions,), "names": None}
                if self.onehot_actions
                else {"dtype": "int64", **scalar}
            ),
            EXECUTED_ACTION: {"dtype": "int64", **scalar},
            SCORE: {"dtype": "float32", **scalar},
            EPISODE_SEED: {"dtype": "int64", **scalar},
        }

    def split_pixels(self, pixels: np.ndarray | dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return dict(pixels) if self.multi_camera else {self.cameras[0]: pixels}

    def dataset_frame(self, frame: Frame, seed: int, task: str) -> dict:
        out = {self.image_key(c): frame.images[c] for c in self.cameras}
        out["observation.state"] = np.asarray(frame.state, dtype=np.float32)
        if self.onehot_actions:
            out[ACTION] = np.eye(self.n_actions, dtype=np.float32)[frame.action]
        else:
            out[ACTION] = np.array([frame.action], dtype=np.int64)
        out[EXECUTED_ACTION] = np.array([frame.executed_action], dtype=np.int64)
        out[SCORE] = np.array([frame.score], dtype=np.float32)
        out[EPISODE_SEED] = np.array([seed], dtype=np.int64)
        out["task"] = task
        return out
