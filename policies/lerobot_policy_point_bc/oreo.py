"""OREO baseline (Park et al. 2021, https://arxiv.org/abs/2110.14118): object-aware regularization. A
VQ-VAE learns discrete codes of the frames; the policy encoder starts from the VQ-VAE's encoder, and during
BC each sample drops a random half of the codes and zeroes every feature-map position that holds a dropped
code, the BC loss averaged over several masks. Each frame's code map is computed once, as OREO's code does
for the whole dataset before BC."""

import logging
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn

from .index_cache import IndexCache
from .regularizers import Regularizer, StepContext
from .vqvae import VQVAE

if TYPE_CHECKING:
    from .configuration_point_bc import PointBCConfig
    from .modeling_point_bc import PointBCModel

KEEP_PROB = 0.5  # OREO drops a random half of the codes


def drop_codes(fmap: Tensor, codes: Tensor, n_codes: int, n_masks: int, keep: Tensor | None = None) -> Tensor:
    """fmap (B, C, h, w), codes (B, h, w) -> (n_masks * B, C, h, w): per mask and sample, positions whose
    code is dropped are zeroed and the rest scaled by 1 / KEEP_PROB. `keep` (n_masks, B, n_codes) bool
    is drawn when None."""
    batch = fmap.shape[0]
    if keep is None:
        keep = torch.rand(n_masks, batch, n_codes, device=fmap.device) < KEEP_PROB
    kept = keep.gather(2, codes.flatten(1)[None].expand(n_masks, -1, -1))  # (M, B, h * w)
    scale = kept.view(n_masks, batch, 1, *codes.shape[1:]).to(fmap.dtype) / KEEP_PROB  # (M, B, 1, h, w)
    return (fmap[None] * scale).flatten(0, 1)


class OreoRegularizer(Regularizer):
    """One VQ-VAE per regularised camera, pre-trained with its own Adam on the first `oreo_pretrain_steps`
    training batches while the policy runs plain BC alongside; then frozen, its encoder's IMPALA stages
    copied into the policy's encoder (OREO's code initialises the BC encoder from the VQ-VAE's), and its
    code maps, one per frame and cached by dataset `index`, mask the feature maps. Its weights and step
    count are in the policy's state dict, so a resumed run goes on (its Adam, like POINT's discriminator
    optimiser, starts afresh)."""

    def __init__(self, config: "PointBCConfig", model: "PointBCModel"):
        super().__init__(config, model)
        self.config = config
        self.keys = config.point_image_keys
        self.vqvaes = nn.ModuleDict(
            {
                key.replace(".", "_"): VQVAE(
                    config.encoder_input_shape(key)[0],  # the stacked frames the encoder sees
                    config.oreo_codes,
                    config.oreo_code_dim,
                    config.oreo_commitment,
                )
                for key in self.keys
            }
        )
        self.register_buffer("vq_steps", torch.zeros((), dtype=torch.long))
        self._optimizer: torch.optim.Optimizer | None = None
        self._codes: dict[str, Tensor] = {}  # this step's code maps
        # Code ids fit int16 for OREO's 512 codes: 128 bytes per 64 px frame.
        code_dtype = torch.int16 if config.oreo_codes <= torch.iinfo(torch.int16).max else torch.int32
        self._code_caches = {key: IndexCache(code_dtype) for key in self.keys}
        self._copy_pending = False  # set by the last pre-training step, done after the optimizer step
        if self.pretrained:  # nothing to pre-train: the policy starts from the (fresh) VQ-VAE encoder
            self.init_policy_encoders(model)

    def vqvae(self, key: str) -> VQVAE:
        return self.vqvaes[key.replace(".", "_")]

    @property
    def pretrained(self) -> bool:
        return int(self.vq_steps) >= self.config.oreo_pretrain_steps

    @torch.no_grad()
    def init_policy_encoders(self, model: "PointBCModel") -> None:
        """Copy each VQ-VAE encoder's IMPALA stages into the policy encoder of its camera, in place, so
        the trainer's optimizer keeps its parameters (and the Adam moments of the BC phase)."""
        for key in self.keys:
            model.encoder(key).stages.load_state_dict(self.vqvae(key).encoder[0].state_dict())

    def codes(self, key: str, images: Tensor, index: Tensor | None) -> Tensor:
        """(B, h, w) code ids of the frames, from the cache where the batch carries a dataset `index`."""
        vqvae = self.vqvae(key)
        if not self.config.oreo_cache_codes or index is None:
            return vqvae.codes(images)
        index = index.reshape(-1).long().to(images.device)  # LeRobot may leave `index` on the CPU
        cache = self._code_caches[key]
        codes, hit = cache.lookup(index, vqvae.code_map_hw(images.shape[-2:]))
        codes = codes.long()
        if not hit.all():
            miss = ~hit
            fresh = vqvae.codes(images[miss])
            cache.store(index[miss], fresh)
            codes[miss] = fresh
        return codes

    def augment(self, images: dict[str, Tensor], index: Tensor | None = None) -> dict[str, Tensor]:
        if self.pretrained:
            self._codes = {key: self.codes(key, images[key], index) for key in self.keys}
        else:
            self._codes = {}
        return images

    def feature_map(self, key: str, fmap: Tensor) -> Tensor:
        if not self.pretrained:
            return fmap
        if key not in self._codes:  # an unregularised camera: the same map under every mask
            return fmap.repeat(self.config.oreo_masks, 1, 1, 1)
        return drop_codes(fmap, self._codes[key], self.config.oreo_codes, self.config.oreo_masks)

    def loss(self, model: nn.Module, ctx: StepContext) -> tuple[Tensor, dict[str, float]]:
        zero = torch.zeros((), device=ctx.logits.device)
        if self.pretrained:
            return zero, {}
        if self._optimizer is None:
            self._optimizer = torch.optim.Adam(self.vqvaes.parameters(), lr=self.config.oreo_lr)
        with torch.enable_grad():
            losses = [self.vqvae(key).loss(ctx.images[key]) for key in self.keys]
            total = sum(loss for loss, _ in losses) / len(self.keys)
            self._optimizer.zero_grad(set_to_none=True)
            total.backward()
            self._optimizer.step()
        self._optimizer.zero_grad(set_to_none=True)  # leave nothing for LeRobot's gradient clipping to see
        self.vq_steps += 1
        self._copy_pending = self.pretrained
        recon = sum(r.item() for _, r in losses) / len(self.keys)
        return zero, {"vq_loss": total.item(), "vq_recon_loss": recon}

    def on_step(self, model: "PointBCModel", step: int) -> None:
        if self._copy_pending:
            self._copy_pending = False
            self.init_policy_encoders(model)
            logging.info(
                "OREO: VQ-VAE pre-trained for %d steps; policy encoder initialised from its encoder",
                int(self.vq_steps),
            )
