"""Configuration of the `point_bc` policy: visual behavioural cloning over discrete actions with an IMPALA
encoder and a pluggable regularizer (POINT by default)."""

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig

from .regularizers import REGULARIZERS

GRADCAM_CLASSES = ("predicted", "expert")
POINT_LOSSES = ("positive", "confusion", "minimax")
AT_LEAST_ONE = ("feature_dim", "point_sample_n", "point_embed_dim", "target_update_period")


@PreTrainedConfig.register_subclass("point_bc")
@dataclass
class PointBCConfig(PreTrainedConfig):
    """Configuration of the POINT behavioural-cloning policy.

    Inputs: at least one image feature (`observation.image` or `observation.images.<camera>`), each with
    its own IMPALA encoder, and optionally `observation.state`. Output: `action` of shape (1,) holding
    integer action ids in [0, n_actions), or of shape (n_actions,) holding one-hot vectors (the datasets
    `--action-encoding onehot` writes for ACT and diffusion); the policy emits ids either way. Choices
    marked *open* are this project's reconstruction of details the POINT paper does not give.

    Args:
        n_obs_steps: Frames per observation (LeRobot's base-class field): each camera's encoder takes the
            frames t - n + 1 .. t stacked oldest first on channels (n * C), as MAGICAL's `LoRes4E`
            variants stack 4; training reads the past frames through `observation_delta_indices`
            (clamped to the episode's first frame, as LeRobot pads) and `select_action` keeps its own
            queue. `observation.state` is the current one only: MAGICAL's variants stack images alone.
        n_actions: Number of discrete actions (MAGICAL 18, the arm 8). Left unset, it is taken from the
            dataset when the policy is built for training: the length of a one-hot `action`, else the
            largest action id + 1 in its statistics (then saved with the checkpoint). Given, the dataset's
            largest id must be smaller.
        feature_dim: Size of each camera's IMPALA feature.
        normalization_mapping: Normalization mode per feature type. Images arrive as float in [0, 1]
            and IMPALA expects that range (identity); states are standardised; actions are ids (identity).
        regularizer: Name in `regularizers.REGULARIZERS`: "none" (vanilla BC), "point", or one of the
            paper's baselines "dropout", "crop", "cutout", "mixreg", "oreo", "clop". Every one acts in
            training only; evaluation runs the plain model.
        point_lambda: Weight of the position penalty mean(log D(p_i, f_i)) (paper: 1.0 on MAGICAL, 0.1
            elsewhere).
        point_loss: The encoder's side of the game with D: "positive" (the paper's Eqn. 4, mean log D on
            matching pairs only), "confusion" (BCE of matching and shuffled pairs towards 1/2: only
            features D cannot tell apart reach its minimum) or "minimax" (the encoder maximises D's own
            loss through gradient reversal; the paper found -L_D unstable) (*open*).
        point_sample_n: Points drawn from each image's GradCAM++ map per step.
        point_disc_repeat: Discriminator optimiser steps per batch.
        point_embed_dim: Discriminator embedding size e.
        point_disc_lr: Learning rate of the discriminator's own Adam.
        target_update_period: Optimizer steps between hard copies of the live model into the target model
            whose GradCAM++ maps give the points (*open*).
        point_warmup_steps: Optimizer steps of plain BC before the regularizer starts (*open*); the target
            is copied when it starts.
        gradcam_class: Class whose logit GradCAM++ explains: "predicted" (the target's argmax, as
            pytorch-grad-cam does without a target) or "expert" (the dataset action) (*open*).
        point_gradcam_relu: Take the map at the last stage after its ReLU (True) or before it (*open*).
        point_temperature: Points are drawn with probability proportional to map ** (1 / temperature)
            (*open*); 1.0 uses the normalised map as it is.
        point_cameras: Image keys or camera names (`top` for `observation.images.top`) that are
            regularised, by POINT and by the per-camera baselines (all but mixreg, which mixes whole
            observations); empty means all.
        point_cache_maps: Reuse each frame's target map, keyed by the batch's dataset `index`, until the
            next target copy. Turn it off when the dataset applies random image transforms.
        dropout_p: Dropout probability on the flattened last-stage features ("dropout").
        crop_pad: Replicate padding, so the largest shift, of the random crop ("crop").
        cutout_size: Side in pixels of the square hole ("cutout").
        mixreg_alpha: Both parameters of the Beta distribution of the mixing weights ("mixreg").
        clop_alpha: Probability that a position swaps with a random neighbour ("clop").
        oreo_codes: Codebook size of OREO's VQ-VAE ("oreo").
        oreo_code_dim: Size of each VQ-VAE code.
        oreo_commitment: Weight of the VQ-VAE's commitment loss.
        oreo_pretrain_steps: Training steps of the VQ-VAE, the first ones of the run, on the trainer's
            batches with its own Adam; the policy does plain BC meanwhile, then its encoder's IMPALA
            stages are set to the VQ-VAE encoder's (as OREO's code initialises them) and the masks start.
        oreo_masks: Random code masks per sample whose BC losses are averaged.
        oreo_lr: Learning rate of the VQ-VAE's Adam.
        oreo_cache_codes: Compute each frame's code map once, keyed by the batch's dataset `index` (the
            frozen VQ-VAE gives a frame the same codes every time; OREO's code computes them once before
            BC). Turn it off when the dataset applies random image transforms.
        frame_cache: When the policy is built for training on a dataset of PNG frames, decode every frame
            once into uint8 tensors on the policy's device and take each batch's frames from there by
            the dataset `index`, so that LeRobot's reader stops decoding images every step (see
            `frame_cache.py`). Evaluation and datasets with random image transforms use their images.
        frame_cache_gb: Bound on the frames held (GiB); a larger dataset trains without the cache and
            says so in the log.
        optimizer_lr: Adam learning rate of the BC model.
        optimizer_weight_decay: Adam weight decay of the BC model.
        push_to_hub: Upload the policy when training ends; off, so local runs need no Hub repo id.
    """

    # Input / output structure.
    n_actions: int | None = None
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.IDENTITY,
        }
    )

    # Architecture.
    feature_dim: int = 256

    # Regularizer.
    regularizer: str = "point"
    point_lambda: float = 1.0
    point_loss: str = "positive"
    point_sample_n: int = 4
    point_disc_repeat: int = 4
    point_embed_dim: int = 64
    point_disc_lr: float = 3e-4
    # 500 steps at batch 128 is 64k samples, several epochs of a 100-demo MAGICAL dataset: the maps lag the
    # model by little while each frame's cached map is reused many times (the prototype's value).
    target_update_period: int = 500
    # 1000 steps at batch 128 is the prototype's 2000-step warm-up at batch 64 (128k samples): GradCAM++
    # of an untrained network is noise, so the regularizer waits until the policy attends to something.
    point_warmup_steps: int = 1000
    gradcam_class: str = "predicted"
    # After the ReLU the activations are non-negative, as in the ResNet layers GradCAM++ was designed for,
    # so sum_ab(A) >= 0 and alpha's denominator stays positive.
    point_gradcam_relu: bool = True
    point_temperature: float = 1.0
    point_cameras: list[str] = field(default_factory=list)
    point_cache_maps: bool = True

    # Baselines (the paper's Table 1), with the settings of their public code.
    dropout_p: float = 0.5
    crop_pad: int = 4
    # DeVries & Taylor's CIFAR-10 hole (16 px of 32); on 64 px frames it hides up to 1/16 of the image.
    cutout_size: int = 16
    mixreg_alpha: float = 0.2
    # CLOP's configs use 0.3-0.9; 0.5 is in the middle.
    clop_alpha: float = 0.5
    oreo_codes: int = 512
    oreo_code_dim: int = 64
    oreo_commitment: float = 0.25
    # OREO's code pre-trains for 1000 epochs before BC; here the VQ-VAE shares the run for as long as
    # POINT's warm-up (128k frames at batch 128), so both start regularising at the same step.
    oreo_pretrain_steps: int = 1000
    oreo_masks: int = 5  # OREO's --num_mask
    oreo_lr: float = 3e-4
    oreo_cache_codes: bool = True

    # Decoded-frame cache: a 200-demo MatchRegion dataset at 64 px is about 100 MiB.
    frame_cache: bool = True
    frame_cache_gb: float = 8.0

    # Training preset (the paper's Adam; the discriminator has its own, built by the policy).
    optimizer_lr: float = 3e-4
    optimizer_weight_decay: float = 1e-4

    # Local runs must not ask for a Hub repo id.
    push_to_hub: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.n_obs_steps < 1:
            raise ValueError(f"`n_obs_steps` must be at least 1. Got {self.n_obs_steps}.")
        if self.regularizer not in REGULARIZERS:
            raise ValueError(
                f"`regularizer` must be one of {sorted(REGULARIZERS)}. Got '{self.regularizer}'."
            )
        if self.point_loss not in POINT_LOSSES:
            raise ValueError(f"`point_loss` must be one of {list(POINT_LOSSES)}. Got '{self.point_loss}'.")
        if self.gradcam_class not in GRADCAM_CLASSES:
            raise ValueError(
                f"`gradcam_class` must be one of {list(GRADCAM_CLASSES)}. Got '{self.gradcam_class}'."
            )
        if self.n_actions is not None and self.n_actions < 1:
            raise ValueError(f"`n_actions` must be at least 1. Got {self.n_actions}.")
        for name in (*AT_LEAST_ONE, "cutout_size", "oreo_codes", "oreo_code_dim", "oreo_masks"):
            if getattr(self, name) < 1:
                raise ValueError(f"`{name}` must be at least 1. Got {getattr(self, name)}.")
        for name in ("point_disc_repeat", "point_warmup_steps", "crop_pad", "oreo_pretrain_steps"):
            if getattr(self, name) < 0:
                raise ValueError(f"`{name}` must be >= 0. Got {getattr(self, name)}.")
        for name in ("point_temperature", "mixreg_alpha", "oreo_lr", "frame_cache_gb"):
            if getattr(self, name) <= 0:
                raise ValueError(f"`{name}` must be > 0. Got {getattr(self, name)}.")
        if not 0 <= self.dropout_p < 1:
            raise ValueError(f"`dropout_p` must be in [0, 1). Got {self.dropout_p}.")
        if not 0 <= self.clop_alpha <= 1:
            raise ValueError(f"`clop_alpha` must be in [0, 1]. Got {self.clop_alpha}.")
        if self.oreo_commitment < 0:
            raise ValueError(f"`oreo_commitment` must be >= 0. Got {self.oreo_commitment}.")

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        if not self.image_features:
            raise ValueError(
                "`input_features` must contain at least one image feature (observation.image or "
                f"observation.images.<camera>). Got {sorted(self.input_features or {})}."
            )
        action = self.action_feature
        if action is not None and (len(action.shape) != 1 or (self.onehot_actions and action.shape[0] < 2)):
            raise ValueError(
                "`output_features['action']` must have shape (1,) holding a discrete action id or (n,) "
                f"holding one-hot vectors. Got {tuple(action.shape)}."
            )
        if self.onehot_actions and self.n_actions not in (None, action.shape[0]):
            raise ValueError(
                f"`n_actions` must equal the length of the one-hot `action`, {action.shape[0]}. "
                f"Got {self.n_actions}."
            )
        unknown = [
            c for c in self.point_cameras if c not in self.image_features and c not in self.camera_names
        ]
        if unknown:
            raise ValueError(
                f"`point_cameras` must name image keys or cameras among {sorted(self.camera_names)}. "
                f"Got {unknown}."
            )

    @property
    def onehot_actions(self) -> bool:
        action = self.action_feature
        return action is not None and tuple(action.shape) != (1,)

    @property
    def camera_names(self) -> dict[str, str]:
        """Camera name -> image key (`observation.images.top` -> `top`, `observation.image` -> `image`)."""
        return {key.rsplit(".", 1)[-1]: key for key in self.image_features}

    @property
    def point_image_keys(self) -> list[str]:
        """The image keys the regularizer acts on."""
        if not self.point_cameras:
            return list(self.image_features)
        wanted = {self.camera_names.get(camera, camera) for camera in self.point_cameras}
        return [key for key in self.image_features if key in wanted]

    def encoder_input_shape(self, key: str) -> tuple[int, int, int]:
        """(n_obs_steps * C, H, W): what the encoder of image `key` takes, its frames stacked on channels."""
        channels, height, width = self.image_features[key].shape
        return channels * self.n_obs_steps, height, width

    @property
    def observation_delta_indices(self) -> list[int] | None:
        """The past frames t - n + 1 .. t, oldest first (the order they are stacked in); None: t alone."""
        return list(range(1 - self.n_obs_steps, 1)) if self.n_obs_steps > 1 else None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None
