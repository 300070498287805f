"""The `point_bc` policy: a thin LeRobot wrapper (batch keys, loss dict, target syncs) over `PointBCModel`,
one IMPALA encoder per camera plus a linear head over discrete actions, and the configured regularizer."""

from collections import deque
from typing import Any

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.policies.utils import populate_queues
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from .configuration_point_bc import PointBCConfig
from .frame_cache import FrameStore, hold_dataset_frames
from .gradcam import batched_gradcam_pp
from .impala import ImpalaEncoder
from .regularizers import StepContext, make_regularizer


def module_key(image_key: str) -> str:
    """`observation.images.top` -> `observation_images_top` (module names cannot hold dots)."""
    return image_key.replace(".", "_")


def stack_frames(images: Tensor, n_obs_steps: int, channels: int, key: str) -> Tensor:
    """One camera's images -> (B, n * C, H, W), the frames oldest first on channels. They arrive as
    (B, n, C, H, W) from LeRobot's `observation_delta_indices`, or already stacked with `channels` = n * C
    (the queue of `select_action`, or any batch when n = 1)."""
    if images.ndim == 5 and images.shape[1] == n_obs_steps:
        return images.flatten(1, 2)  # (B, n * C, H, W)
    if images.ndim == 4 and images.shape[1] == channels:
        return images
    raise ValueError(
        f"`{key}` must be (B, {n_obs_steps}, C, H, W) or stacked (B, {channels}, H, W) with "
        f"n_obs_steps={n_obs_steps}. Got {tuple(images.shape)}; evaluation goes through `select_action`, "
        "which stacks the past frames itself."
    )


class PointBCModel(nn.Module):
    """Images, their frames stacked on channels (and state) -> action logits; tensors in, tensors out."""

    def __init__(self, config: PointBCConfig):
        super().__init__()
        self.image_keys = list(config.image_features)
        self.encoders = nn.ModuleDict()
        for key in self.image_keys:
            channels, height, width = config.encoder_input_shape(key)  # n_obs_steps * C channels
            self.encoders[module_key(key)] = ImpalaEncoder(channels, (height, width), config.feature_dim)
        state = config.robot_state_feature
        self.state_dim = state.shape[0] if state is not None else 0
        self.head = nn.Linear(config.feature_dim * len(self.image_keys) + self.state_dim, config.n_actions)

    def encoder(self, key: str) -> ImpalaEncoder:
        return self.encoders[module_key(key)]

    def feature_maps(self, images: dict[str, Tensor]) -> dict[str, Tensor]:
        out = {}
        for key in self.image_keys:
            x = images[key]
            if x.device.type == "cpu":
                # Channels-last inputs pick oneDNN's fast convolutions: 231 -> 136 ms per step at batch 128.
                # The weights stay contiguous: LeRobot's safetensors checkpoints refuse other layouts.
                x = x.contiguous(memory_format=torch.channels_last)
            out[key] = self.encoder(key).feature_map(x)  # (B, 32, h, w)
        return out

    def logits(self, features: dict[str, Tensor], state: Tensor | None) -> Tensor:
        parts = [features[key] for key in self.image_keys]
        if self.state_dim:
            parts.append(state.reshape(state.shape[0], -1))
        return self.head(torch.cat(parts, dim=1))  # (B, n_actions)

    def forward(
        self, images: dict[str, Tensor], state: Tensor | None, fmap_hook=None
    ) -> tuple[Tensor, dict[str, Tensor]]:
        fmaps = self.feature_maps(images)
        if fmap_hook is not None:
            fmaps = {key: fmap_hook(key, fmap) for key, fmap in fmaps.items()}
            views = fmaps[self.image_keys[0]].shape[0] // images[self.image_keys[0]].shape[0]
            if views > 1 and state is not None:  # the hook stacked V views of the batch (OREO's masks)
                state = state.reshape(state.shape[0], -1).repeat(views, 1)
        features = {key: self.encoder(key).head(fmap) for key, fmap in fmaps.items()}  # (V * B, 256) each
        return self.logits(features, state), features

    def gradcam_maps(
        self,
        images: dict[str, Tensor],
        state: Tensor | None,
        keys: list[str],
        classes: Tensor | None = None,
        after_relu: bool = True,
    ) -> dict[str, Tensor]:
        """GradCAM++ maps (B, h, w) at the last conv stage of the cameras in `keys` for `classes` (None:
        the predicted argmax). One forward, one autograd.grad through the part behind the maps only.
        """
        with torch.no_grad():
            fmaps = self.feature_maps(images)
            if after_relu:
                fmaps = {key: torch.relu(fmap) for key, fmap in fmaps.items()}
            fixed = {
                key: self.encoder(key).head(fmap, relu_applied=after_relu)
                for key, fmap in fmaps.items()
                if key not in keys
            }

        def logits_fn(leaves: list[Tensor]) -> Tensor:  # runs in fp32 (batched_gradcam_pp)
            feats = {key: f.float() for key, f in fixed.items()}
            for key, leaf in zip(keys, leaves, strict=True):
                feats[key] = self.encoder(key).head(leaf, relu_applied=after_relu)
            return self.logits(feats, None if state is None else state.float())

        maps, _ = batched_gradcam_pp([fmaps[key] for key in keys], logits_fn, classes)
        return dict(zip(keys, maps, strict=True))


class PointBCPolicy(PreTrainedPolicy):
    """Behavioural cloning over discrete actions with a pluggable regularizer (POINT by default)."""

    config_class = PointBCConfig
    name = "point_bc"

    def __init__(self, config: PointBCConfig, **kwargs: Any):
        super().__init__(config)
        # Denormal floats slowed a CPU training run fourfold after ~1,500 steps in the prototype.
        torch.set_flush_denormal(True)
        config.validate_features()
        self.config = config
        meta = kwargs.get("dataset_meta")
        stats = kwargs.get("dataset_stats")
        if stats is None and meta is not None:
            stats = meta.stats
        set_n_actions(config, stats)
        self.model = PointBCModel(config)
        self.regularizer = make_regularizer(config, self.model)
        # Not a buffer: the frames stay out of checkpoints; moved to the batch's device on first use.
        self.frames: FrameStore | None = None
        if config.frame_cache and meta is not None:
            # Only the current state is read (`_state`): its past rows need not be read either.
            current_only = (OBS_STATE,) if config.robot_state_feature is not None else ()
            self.frames = hold_dataset_frames(
                meta, self.model.image_keys, config.frame_cache_gb, current_only
            )
        # Optimizer steps done; a buffer, so warm-up and target syncs survive checkpoint resume.
        self.register_buffer("n_steps", torch.zeros((), dtype=torch.long))
        self.reset()

    def get_optim_params(self) -> Any:
        return self.model.parameters()  # the regularizer's own parts have their own optimiser

    def reset(self) -> None:
        """Empty the observation queues; LeRobot calls this at every episode start."""
        # image key -> the last n_obs_steps frames (B, C, H, W) of the B envs evaluated in lockstep
        self._queues = {key: deque(maxlen=self.config.n_obs_steps) for key in self.model.image_keys}

    def _images(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """(B, n * C, H, W) per camera: the batch's images, or the held frames of its `index` when
        LeRobot's reader left them out."""
        keys, n_obs_steps = self.model.image_keys, self.config.n_obs_steps
        if all(key in batch for key in keys):
            return {
                key: stack_frames(batch[key], n_obs_steps, self.config.encoder_input_shape(key)[0], key)
                for key in keys
            }
        if self.frames is None or "index" not in batch:
            missing = [key for key in keys if key not in batch]
            raise KeyError(f"the batch lacks the image features {missing} (and no held frames replace them)")
        self.frames = self.frames.to(batch["index"].device)
        return self.frames.images(batch["index"], n_obs_steps)

    def _state(self, batch: dict[str, Tensor]) -> Tensor | None:
        """(B, S) current state: LeRobot's delta indices stack every observation key, (B, n, S) here, but
        the policy reads the newest state only (MAGICAL's stacked variants stack images alone)."""
        state = batch.get(OBS_STATE)
        if state is not None and self.config.n_obs_steps > 1 and state.ndim == 3:
            return state[:, -1]
        return state

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        logits, _ = self.model(self._images(batch), self._state(batch))
        return logits.argmax(dim=1).to(torch.float32)[:, None, None]  # (B, 1, 1)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """(B, 1) float action ids: LeRobot's vector env hands each env a (1,) float array. With
        `n_obs_steps` > 1 each call pushes the current frames into the queues (filled with copies of the
        first after `reset`, as LeRobot's diffusion policy does) and acts on their stack."""
        if self.config.n_obs_steps > 1:
            self._queues = populate_queues(self._queues, batch)
            stacks = {key: torch.cat(list(q), dim=1) for key, q in self._queues.items()}  # (B, n * C, H, W)
            batch = {**batch, **stacks}
        return self.predict_action_chunk(batch)[:, 0]

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        images = self._images(batch)
        state = self._state(batch)
        batch_size = images[self.model.image_keys[0]].shape[0]
        actions = batch[ACTION].reshape(batch_size, -1)  # a (1,) feature may arrive (1, B)
        actions = actions.argmax(dim=1) if self.config.onehot_actions else actions[:, 0].long()  # (B,)
        hook = None
        if self.training:
            images = self.regularizer.augment(images, batch.get("index"))
            hook = self.regularizer.feature_map
        logits, features = self.model(images, state, hook)
        targets = actions.repeat(logits.shape[0] // batch_size)  # (V * B,): one copy per stacked view
        bc_loss = (
            self.regularizer.bc_loss(logits, targets) if self.training else F.cross_entropy(logits, targets)
        )
        logs = {"bc_loss": bc_loss.item(), "acc": (logits.argmax(1) == targets).float().mean().item()}
        logs["reg_loss"] = 0.0
        loss = bc_loss
        if self.training:
            index = batch.get("index")
            ctx = StepContext(images, state, actions, logits, features, index, int(self.n_steps))
            reg_term, reg_logs = self.regularizer.loss(self.model, ctx)
            loss = loss + reg_term
            logs.update(reg_logs)
        return loss, logs

    def update(self) -> None:
        """LeRobot calls this after each optimizer step: count it and let the regularizer sync its target."""
        self.n_steps += 1
        self.regularizer.on_step(self.model, int(self.n_steps))


def set_n_actions(config: PointBCConfig, stats: dict[str, dict[str, Any]] | None) -> None:
    """Sizes the head from the dataset when `n_actions` is unset, and checks that the dataset's largest
    action id fits a given one: one clear error instead of a CUDA assert."""
    if config.onehot_actions:
        config.n_actions = config.action_feature.shape[0]
        return
    if not stats or ACTION not in stats or "max" not in stats[ACTION]:
        if config.n_actions is None:
            raise ValueError(
                "`n_actions` is unknown: set --policy.n_actions, or build the policy from a dataset whose "
                "`action` statistics give the largest id"
            )
        return
    largest = int(torch.as_tensor(stats[ACTION]["max"]).max().item())
    smallest = torch.as_tensor(stats[ACTION].get("min", 0)).min().item()
    if smallest < 0:
        raise ValueError(f"`action` must hold ids >= 0. Got a smallest action of {smallest}.")
    if config.n_actions is None:
        config.n_actions = largest + 1
    elif largest >= config.n_actions:
        raise ValueError(
            f"`n_actions` must be greater than the dataset's largest action id. Got n_actions="
            f"{config.n_actions} with largest action {largest}; set --policy.n_actions={largest + 1} or more."
        )
