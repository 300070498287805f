"""The VQ-VAE that OREO pre-trains on the dataset's frames (van den Oord et al. 2017,
https://arxiv.org/abs/1711.00937): an IMPALA-stage encoder, so its code map lines up cell for cell with
the policy's last feature map, a codebook, and a small upsampling decoder."""

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from .impala import IMPALA_CHANNELS, impala_map_size, impala_stages


def upsampling_decoder(code_dim: int, out_channels: int) -> nn.Sequential:
    """(B, code_dim, h, w) -> (B, out_channels, 8h, 8w): one nearest x2 upsampling and conv per stage."""
    widths = (code_dim, *reversed(IMPALA_CHANNELS))  # 64 -> 32 -> 32 -> 16
    layers: list[nn.Module] = []
    for c_in, c_out in zip(widths[:-1], widths[1:], strict=True):
        layers += [
            nn.Upsample(scale_factor=2, mode="nearest"),
            nn.Conv2d(c_in, c_out, 3, padding=1),
            nn.ReLU(),
        ]
    return nn.Sequential(*layers, nn.Conv2d(widths[-1], out_channels, 3, padding=1))


class VQVAE(nn.Module):
    """Images (B, C, H, W) in [0, 1] -> code map (B, h, w) over `n_codes` codes; loss = reconstruction MSE
    + codebook term + commitment * commitment term, with the straight-through gradient."""

    def __init__(self, in_channels: int, n_codes: int = 512, code_dim: int = 64, commitment: float = 0.25):
        super().__init__()
        self.commitment = commitment
        self.encoder = nn.Sequential(
            impala_stages(in_channels), nn.ReLU(), nn.Conv2d(IMPALA_CHANNELS[-1], code_dim, 1)
        )
        self.codebook = nn.Embedding(n_codes, code_dim)
        nn.init.uniform_(self.codebook.weight, -1.0 / n_codes, 1.0 / n_codes)
        self.decoder = upsampling_decoder(code_dim, in_channels)

    def quantize(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """z (B, D, h, w) -> (nearest codebook vectors (B, D, h, w), their ids (B, h, w))."""
        flat = z.permute(0, 2, 3, 1).reshape(-1, z.shape[1]).float()  # (B * h * w, D)
        with torch.autocast(z.device.type, enabled=False):  # bf16 distances would pick wrong codes
            ids = torch.cdist(flat, self.codebook.weight).argmin(dim=1)
        quantized = self.codebook(ids).view(z.shape[0], z.shape[2], z.shape[3], -1).permute(0, 3, 1, 2)
        return quantized, ids.view(z.shape[0], z.shape[2], z.shape[3])

    @staticmethod
    def code_map_hw(image_hw: tuple[int, int]) -> tuple[int, int]:
        """(h, w) of the code map of images (H, W): the IMPALA stages' map, cell for cell."""
        return impala_map_size(image_hw[0]), impala_map_size(image_hw[1])

    @torch.no_grad()
    def codes(self, images: Tensor) -> Tensor:
        """(B, h, w) code ids: fixed per frame once the VQ-VAE stops training."""
        return self.quantize(self.encoder(images))[1]

    def loss(self, images: Tensor) -> tuple[Tensor, Tensor]:
        """-> (total loss, reconstruction MSE) for one batch."""
        z = self.encoder(images)
        quantized, _ = self.quantize(z)
        codebook_term = F.mse_loss(quantized, z.detach())
        commitment_term = F.mse_loss(z, quantized.detach())
        straight_through = z + (quantized - z).detach()
        recon = self.decoder(straight_through)
        if recon.shape[-2:] != images.shape[-2:]:  # sides that are not multiples of 8
            recon = F.interpolate(recon, size=images.shape[-2:], mode="bilinear", align_corners=False)
        recon_loss = F.mse_loss(recon, images)
        return recon_loss + codebook_term + self.commitment * commitment_term, recon_loss
