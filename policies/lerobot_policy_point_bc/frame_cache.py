"""Decoded-frame cache: a training run decodes each PNG frame once, not once per step.

LeRobot's dataset decodes every image of every sampled frame on every step (about 280 us a 64 px frame
here, as much as a bf16 training step of IMPALA). When `point_bc` is built for training it reads the
dataset's image columns once into uint8 tensors (N, H, W, C), kept on the policy's device, and marks the
dataset's metadata so that LeRobot's reader leaves those columns out of every item; `forward` then takes
each batch's frames from the store by the dataset `index`. Items keep every other column, and a batch
that does carry images (evaluation, or a dataset with random image transforms) is used as it is.
With `n_obs_steps` > 1 the store stacks each sample's past frames itself, clamped to the episode's first
frame exactly as LeRobot's reader clamps its delta indices, so both paths give the same stacks; the
reader also skips the past rows of the keys the policy reads at the current frame only (the state),
which cost it 1.6 ms an item here.
"""

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq
import torch
from lerobot.datasets.dataset_reader import DatasetReader
from lerobot.datasets.io_utils import hf_transform_to_torch
from torch import Tensor

HELD_ATTR = "_point_bc_held_frames"
"""Attribute of a `LeRobotDatasetMetadata` naming the image keys whose frames a policy holds."""


@dataclass(frozen=True)
class HeldFrames:
    """The marker set on a dataset's metadata. Unpickling it in a DataLoader worker (LeRobot spawns them)
    imports this module, which patches the worker's reader too."""

    keys: tuple[str, ...]
    current_only: tuple[str, ...] = ()
    """Keys the policy reads at the current frame only: the reader skips their delta-index queries."""


class FrameStore:
    """uint8 frames of a dataset's image features, indexed by the dataset's absolute frame `index`, and
    each frame's episode start, which bounds how far back a stack of past frames may reach."""

    def __init__(self, frames: dict[str, Tensor], episode_starts: Tensor):
        self.frames = frames  # key -> (N, H, W, C) uint8
        self.episode_starts = episode_starts  # (N,) long: the index of each frame's episode's first frame

    @property
    def nbytes(self) -> int:
        return sum(f.numel() * f.element_size() for f in (*self.frames.values(), self.episode_starts))

    def to(self, device: torch.device | str) -> "FrameStore":
        device = torch.device(device)
        if self.episode_starts.device == device and all(f.device == device for f in self.frames.values()):
            return self
        frames = {key: f.to(device) for key, f in self.frames.items()}
        return FrameStore(frames, self.episode_starts.to(device))

    def past_indices(self, index: Tensor, n_obs_steps: int) -> Tensor:
        """(B,) -> (B, n) indices index - n + 1 .. index, each clamped to its episode's first frame: the
        frames LeRobot's `_get_query_indices` serves for `observation_delta_indices` = range(1 - n, 1)."""
        index = index.reshape(-1).long()
        offsets = torch.arange(1 - n_obs_steps, 1, device=index.device)  # (n,)
        return torch.maximum(index[:, None] + offsets, self.episode_starts[index][:, None])  # (B, n)

    def images(self, index: Tensor, n_obs_steps: int = 1) -> dict[str, Tensor]:
        """(B,) dataset indices -> key -> (B, n * C, H, W) float in [0, 1], channels-last in memory: the
        `n_obs_steps` frames up to each index, oldest first on channels."""
        past = self.past_indices(index, n_obs_steps)  # (B, n)
        out = {}
        for key, f in self.frames.items():
            stack = f[past]  # (B, n, H, W, C) uint8
            batch, n, height, width, channels = stack.shape
            stack = stack.permute(0, 2, 3, 1, 4).reshape(batch, height, width, n * channels)  # (B, H, W, n*C)
            out[key] = stack.permute(0, 3, 1, 2).float().div_(255.0)  # (B, n * C, H, W)
        return out


def frame_bytes(meta, keys: list[str]) -> int:
    """Bytes the store needs for `keys` of the dataset described by `meta`."""
    return sum(meta.total_frames * int(np.prod(meta.features[key]["shape"])) for key in keys)


def load_frames(root: Path, keys: list[str], shapes: dict[str, tuple[int, ...]]) -> FrameStore:
    """Decode every frame of `keys` from the dataset's parquet files (PNG bytes inside) once, and note each
    frame's episode start (the smallest `index` of its `episode_index`, LeRobot's `dataset_from_index`)."""
    paths = sorted((Path(root) / "data").glob("*/*.parquet"))
    if not paths:
        raise FileNotFoundError(f"{Path(root) / 'data'} holds no parquet file")
    columns = [pq.read_table(p, columns=["index", "episode_index"]) for p in paths]
    indices = [c.column("index").to_numpy() for c in columns]
    size = int(max(int(i.max()) for i in indices if len(i)) + 1)
    episodes = np.concatenate([c.column("episode_index").to_numpy() for c in columns])
    every_index = np.concatenate(indices)
    first = np.full(int(episodes.max()) + 1, size, dtype=np.int64)  # (E,) each episode's first index
    np.minimum.at(first, episodes, every_index)
    episode_starts = np.zeros(size, dtype=np.int64)  # (N,)
    episode_starts[every_index] = first[episodes]
    frames = {key: np.zeros((size, *shapes[key]), dtype=np.uint8) for key in keys}
    for path, index in zip(paths, indices, strict=True):
        table = pq.read_table(path, columns=keys)
        for key in keys:
            blobs = table.column(key).combine_chunks().field("bytes").to_pylist()
            out = frames[key]
            for row, blob in zip(index, blobs, strict=True):
                if blob is None:
                    raise ValueError(f"{path}: `{key}` of frame {row} has no embedded image bytes")
                out[row] = decode_png(blob, shapes[key], path, key)
    held = {key: torch.from_numpy(f) for key, f in frames.items()}
    return FrameStore(held, torch.from_numpy(episode_starts))


def decode_png(blob: bytes, shape: tuple[int, ...], path: Path, key: str) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(blob, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"{path}: `{key}` holds an image that does not decode")
    if image.ndim == 2:
        image = image[..., None]
    elif image.shape[2] == 3:
        image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    elif image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2RGBA)
    if image.shape != tuple(shape):
        raise ValueError(f"{path}: `{key}` holds a {image.shape} image; its feature says {tuple(shape)}")
    return image


def hold_dataset_frames(
    meta, keys: list[str], limit_gb: float, current_only: tuple[str, ...] = ()
) -> FrameStore | None:
    """Build the store for the image `keys` of the dataset `meta` describes and tell LeRobot's reader to
    stop decoding them (and to serve `current_only` keys at the current frame alone); None (and a log
    line saying why) when they cannot be held."""
    image_keys = [key for key in keys if meta.features.get(key, {}).get("dtype") == "image"]
    if len(image_keys) < len(keys):
        logging.info("point_bc frame cache: off (video features are decoded by LeRobot as usual)")
        return None
    needed = frame_bytes(meta, keys)
    if needed > limit_gb * 2**30:
        logging.warning(
            f"point_bc frame cache: off; the {meta.total_frames} frames of {list(keys)} need "
            f"{needed / 2**30:.1f} GiB, more than --policy.frame_cache_gb={limit_gb:g}. Raise the bound or "
            "set --policy.frame_cache=false; training goes on, decoding frames every step."
        )
        return None
    shapes = {key: tuple(meta.features[key]["shape"]) for key in keys}
    store = load_frames(meta.root, keys, shapes)
    setattr(meta, HELD_ATTR, HeldFrames(tuple(keys), tuple(current_only)))
    logging.info(f"point_bc frame cache: {meta.total_frames} frames held, {store.nbytes / 2**20:.0f} MiB")
    return store


def _held(reader: DatasetReader) -> HeldFrames | None:
    held = getattr(reader._meta, HELD_ATTR, None)
    if held is None or reader._image_transforms is not None:  # random transforms need every decoded image
        return None
    return held


def _held_keys(reader: DatasetReader) -> tuple[str, ...]:
    held = _held(reader)
    return () if held is None else held.keys


def _get_item(self: DatasetReader, idx: int) -> dict:
    held = _held_keys(self)
    if held and getattr(self, HELD_ATTR, ()) != held:
        columns = [c for c in self.hf_dataset.column_names if c not in held]
        self.hf_dataset.set_transform(hf_transform_to_torch, columns=columns)
        setattr(self, HELD_ATTR, held)
    return _get_item.original(self, idx)


def _query_hf_dataset(self: DatasetReader, query_indices: dict[str, list[int]]) -> dict:
    held = _held(self)
    skipped = () if held is None else (*held.keys, *held.current_only)  # the item keeps its current row
    query_indices = {key: q for key, q in query_indices.items() if key not in skipped}
    return _query_hf_dataset.original(self, query_indices)


def install_reader_patch() -> None:
    """Wrap LeRobot's `DatasetReader` item methods so that held image columns are skipped (idempotent)."""
    for name, wrapper in (("get_item", _get_item), ("_query_hf_dataset", _query_hf_dataset)):
        current = getattr(DatasetReader, name)
        if current is not wrapper:
            wrapper.original = current
            setattr(DatasetReader, name, wrapper)


install_reader_patch()
