"""Batched GradCAM++ (https://arxiv.org/abs/1710.11063): one forward and one autograd.grad give the map of
every image of a batch, with no hooks and no per-image loop, so POINT's target maps cost about one
extra encoder forward."""

from collections.abc import Callable

import torch
from torch import Tensor


def gradcam_pp_from_grads(activations: Tensor, grads: Tensor, eps: float = 1e-6) -> Tensor:
    """GradCAM++ map from a layer's activations A (B, K, h, w) and g = dS_c/dA -> (B, h, w) in [0, 1].

    alpha = g^2 / (2 g^2 + sum_ab(A) g^3 + eps), 0 where g == 0; w_k = sum_ij alpha relu(g);
    cam = relu(sum_k w_k A_k), min-max normalised per image.
    """
    g2 = grads.pow(2)
    sum_a = activations.sum(dim=(2, 3), keepdim=True)  # (B, K, 1, 1)
    alpha = g2 / (2 * g2 + sum_a * g2 * grads + eps)
    alpha = torch.where(grads != 0, alpha, torch.zeros_like(alpha))
    weights = (alpha * grads.clamp_min(0)).sum(dim=(2, 3), keepdim=True)  # (B, K, 1, 1)
    cam = (weights * activations).sum(dim=1).clamp_min(0)  # (B, h, w)
    flat = cam.flatten(1)
    lo = flat.min(dim=1).values[:, None, None]
    hi = flat.max(dim=1).values[:, None, None]
    return (cam - lo) / (hi - lo + 1e-7)


def batched_gradcam_pp(
    activations: list[Tensor],
    logits_fn: Callable[[list[Tensor]], Tensor],
    classes: Tensor | None = None,
) -> tuple[list[Tensor], Tensor]:
    """GradCAM++ maps of several target layers at once.

    Args:
        activations: one (B, K, h, w) tensor per layer, detached from whatever produced them.
        logits_fn: maps those activations to (B, n_classes) logits; the samples must not interact
            (eval mode), so the gradient of the summed chosen logits is each image's own gradient.
        classes: (B,) class per image; None picks the predicted argmax, as pytorch-grad-cam does.

    Returns:
        One (B, h, w) map per layer, and the classes used.
    """
    # fp32 behind the target layer even under autocast: the layers there are small, and alpha's cubes
    # and the min-max normalisation need more than bf16's 8 mantissa bits.
    device_type = activations[0].device.type
    with torch.enable_grad(), torch.autocast(device_type, enabled=False):
        leaves = [a.detach().float().requires_grad_(True) for a in activations]
        logits = logits_fn(leaves)
        if classes is None:
            classes = logits.argmax(dim=1)
        chosen = logits.gather(1, classes.long()[:, None]).sum()
        grads = torch.autograd.grad(chosen, leaves)
    maps = [gradcam_pp_from_grads(a.detach(), g) for a, g in zip(leaves, grads, strict=True)]
    return maps, classes
