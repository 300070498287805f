"""The batched GradCAM++ against pytorch-grad-cam, the per-image reference implementation."""

import numpy as np
import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_IMAGE
from lerobot_policy_point_bc import PointBCConfig, PointBCPolicy
from lerobot_policy_point_bc.gradcam import gradcam_pp_from_grads
from pytorch_grad_cam import GradCAMPlusPlus
from pytorch_grad_cam.utils.model_targets import ClassifierOutputTarget
from torch import nn

pytestmark = pytest.mark.usefixtures("one_torch_thread")


class GradCAMPlusPlusAtMapSize(GradCAMPlusPlus):
    """pytorch-grad-cam resizes its maps to the input size; asking for the map's own size makes that
    resize the identity, so its raw per-image maps (min-max normalised, as ours) can be compared."""

    def __init__(self, model, target_layers, map_hw):
        super().__init__(model, target_layers)
        self.map_hw = map_hw

    def get_target_width_height(self, input_tensor):
        return self.map_hw[1], self.map_hw[0]


class ImageToLogits(nn.Module):
    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, x):
        return self.model({OBS_IMAGE: x}, None)[0]


def make_model(size: int = 64, seed: int = 0):
    torch.manual_seed(seed)
    config = PointBCConfig(
        device="cpu",
        n_actions=18,
        input_features={OBS_IMAGE: PolicyFeature(FeatureType.VISUAL, (3, size, size))},
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (1,))},
    )
    return PointBCPolicy(config).model.eval()


@pytest.mark.parametrize("after_relu", [True, False], ids=["after_relu", "before_relu"])
@pytest.mark.parametrize("expert", [False, True], ids=["predicted", "expert"])
def test_matches_pytorch_grad_cam(after_relu, expert):
    model = make_model()
    images = torch.rand(6, 3, 64, 64, generator=torch.Generator().manual_seed(1))
    classes = torch.tensor([0, 3, 17, 5, 5, 9]) if expert else None
    ours = model.gradcam_maps({OBS_IMAGE: images}, None, [OBS_IMAGE], classes, after_relu)[OBS_IMAGE]

    encoder = model.encoder(OBS_IMAGE)
    layer = encoder.out_relu if after_relu else encoder.stages
    reference = GradCAMPlusPlusAtMapSize(ImageToLogits(model), [layer], encoder.map_hw)
    targets = None if classes is None else [ClassifierOutputTarget(int(c)) for c in classes]
    theirs = reference(input_tensor=images, targets=targets)
    reference.activations_and_grads.release()

    assert ours.shape == (6, 8, 8)
    assert (ours.flatten(1).max(1).values > 0.99).all()  # non-trivial maps, normalised to [0, 1]
    np.testing.assert_allclose(ours.numpy(), theirs, atol=1e-4)


def test_batch_members_do_not_interact_and_no_weights_get_gradients():
    model = make_model(size=32)
    images = torch.rand(5, 3, 32, 32)
    together = model.gradcam_maps({OBS_IMAGE: images}, None, [OBS_IMAGE])[OBS_IMAGE]
    alone = [model.gradcam_maps({OBS_IMAGE: im[None]}, None, [OBS_IMAGE])[OBS_IMAGE] for im in images]
    alone = torch.cat(alone)
    assert torch.allclose(together, alone, atol=1e-5)
    assert all(p.grad is None for p in model.parameters())


def test_zero_gradients_give_zero_weights():
    activations = torch.rand(2, 3, 4, 4)
    grads = torch.zeros(2, 3, 4, 4)
    grads[0, 1] = 1.0  # only channel 1 of image 0 matters
    cam = gradcam_pp_from_grads(activations, grads)
    expected = activations[0, 1] - activations[0, 1].min()
    assert torch.allclose(cam[0], expected / expected.max(), atol=1e-5)
    assert torch.equal(cam[1], torch.zeros(4, 4))  # no signal: an all-zero map, never NaN
