"""Decoded-frame cache: a training run decodes each PNG frame once, not once per step.

LeRobot's dataset decodes every image of every sampled frame on every step (about 280 us a 64 px frame
here, as much as a bf16 training step of IMPALA). When `point_bc` is built for training it reads the
dataset's image columns once into uint8 tensors (N, H, W, C), kept on the policy's device, and marks the
dataset's metadata so that LeRobot's reader leaves those columns out of every item; `forward` then takes
each batch's frames from the store by the dataset `index`. Items keep every other column, and a batch
that does carry images (evaluation, or a dataset with random image transforms) is used as it is.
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


class FrameStore:
    """uint8 frames of a dataset's image features, indexed by the dataset's absolute frame `index`."""

    def __init__(self, frames: dict[str, Tensor]):
        self.frames = frames  # key -> (N, H, W, C) uint8

    @property
    def nbytes(self) -> int:
        return sum(f.numel() * f.element_size() for f in self.frames.values())

    def to(self, device: torch.device | str) -> "FrameStore":
        device = torch.device(device)
        if all(f.device == device for f in self.frames.values()):
            return self
        return FrameStore({key: f.to(device) for key, f in self.frames.items()})

    def images(self, index: Tensor) -> dict[str, Tensor]:
        """(B,) dataset indices -> key -> (B, C, H, W) float in [0, 1], channels-last in memory."""
        index = index.reshape(-1).long()
        return {key: f[index].permute(0, 3, 1, 2).float().div_(255.0) for key, f in self.frames.items()}


def frame_bytes(meta, keys: list[str]) -> int:
    """Bytes the store needs for `keys` of the dataset described by `meta`."""
    return sum(meta.total_frames * int(np.prod(meta.features[key]["shape"])) for key in keys)


def load_frames(root: Path, keys: list[str], shapes: dict[str, tuple[int, ...]]) -> FrameStore:
    """Decode every frame of `keys` from the dataset's parquet files (PNG bytes inside) once."""
    paths = sorted((Path(root) / "data").glob("*/*.parquet"))
    if not paths:
        raise FileNotFoundError(f"{Path(root) / 'data'} holds no parquet file")
    indices = [pq.read_table(p, columns=["index"]).column("index").to_numpy() for p in paths]
    size = int(max(int(i.max()) for i in indices if len(i)) + 1)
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
    return FrameStore({key: torch.from_numpy(f) for key, f in frames.items()})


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


def hold_dataset_frames(meta, keys: list[str], limit_gb: float) -> FrameStore | None:
    """Build the store for the image `keys` of the dataset `meta` describes and tell LeRobot's reader to
    stop decoding them; None (and a log line saying why) when they cannot be held."""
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
    setattr(meta, HELD_ATTR, HeldFrames(tuple(keys)))
    logging.info(f"point_bc frame cache: {meta.total_frames} frames held, {store.nbytes / 2**20:.0f} MiB")
    return store


def _held_keys(reader: DatasetReader) -> tuple[str, ...]:
    held = getattr(reader._meta, HELD_ATTR, None)
    if held is None or reader._image_transforms is not None:  # random transforms need every decoded image
        return ()
    return held.keys


def _get_item(self: DatasetReader, idx: int) -> dict:
    held = _held_keys(self)
    if held and getattr(self, HELD_ATTR, ()) != held:
        columns = [c for c in self.hf_dataset.column_names if c not in held]
        self.hf_dataset.set_transform(hf_transform_to_torch, columns=columns)
        setattr(self, HELD_ATTR, held)
    return _get_item.original(self, idx)


def _query_hf_dataset(self: DatasetReader, query_indices: dict[str, list[int]]) -> dict:
    held = _held_keys(self)
    query_indices = {key: q for key, q in query_indices.items() if key not in held}
    return _query_hf_dataset.original(self, query_indices)


def install_reader_patch() -> None:
    """Wrap LeRobot's `DatasetReader` item methods so that held image columns are skipped (idempotent)."""
    for name, wrapper in (("get_item", _get_item), ("_query_hf_dataset", _query_hf_dataset)):
        current = getattr(DatasetReader, name)
        if current is not wrapper:
            wrapper.original = current
            setattr(DatasetReader, name, wrapper)


install_reader_patch()
