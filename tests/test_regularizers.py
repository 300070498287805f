"""The defining property of each baseline regularizer, tested on its importable functions and through the
policy's hooks (the registry-wide checks live in test_policy.py)."""

import pytest
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_STATE
from lerobot_policy_point_bc import PointBCPolicy
from lerobot_policy_point_bc.clop import clop, local_permutation
from lerobot_policy_point_bc.crop import random_shift
from lerobot_policy_point_bc.cutout import cutout
from lerobot_policy_point_bc.mixreg import draw_mixing, mix_images, mixed_cross_entropy
from lerobot_policy_point_bc.oreo import drop_codes
from lerobot_policy_point_bc.vqvae import VQVAE
from test_policy import TOP, WRIST, make_batch, make_config, train_step

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_dropout_is_the_identity_in_eval_and_scales_by_one_over_keep_in_train():
    policy = PointBCPolicy(make_config(regularizer="dropout", dropout_p=0.25))
    reg, fmap = policy.regularizer, torch.rand(8, 32, 4, 4) + 0.1
    assert torch.equal(reg.eval().feature_map(OBS_IMAGE, fmap), fmap)
    out = reg.train().feature_map(OBS_IMAGE, fmap)
    kept = out != 0
    assert torch.allclose(out[kept], fmap[kept] / 0.75)
    assert 0.15 < 1 - kept.float().mean().item() < 0.35


def test_crop_keeps_the_shape_and_shifts_the_content_by_at_most_the_padding():
    images = torch.zeros(16, 3, 64, 64)
    images[:, :, 30, 20] = 1.0  # one bright pixel, far from the borders
    out = random_shift(images, pad=4)
    assert out.shape == images.shape
    for sample in out:
        rows, cols = torch.nonzero(sample[0], as_tuple=True)
        assert len(rows) == 1 and abs(rows.item() - 30) <= 4 and abs(cols.item() - 20) <= 4
        assert torch.equal(sample[0], sample[1])  # one shift for all channels
    assert len({tuple(torch.nonzero(s[0])[0].tolist()) for s in out}) > 1  # drawn per sample


def test_crop_at_given_offsets_is_a_replicate_padded_translation():
    images = torch.rand(2, 3, 10, 12)
    out = random_shift(images, pad=4, offsets=torch.tensor([[4, 4], [0, 8]]))
    assert torch.equal(out[0], images[0])  # the centre offset: no shift
    # Offset (0, 8): content moves 4 px down and 4 px left; the top rows replicate the first row.
    assert torch.equal(out[1, :, 4:, :8], images[1, :, :6, 4:])
    assert torch.equal(out[1, :, :4, :8], images[1, :, :1, 4:].expand(-1, 4, -1))


@pytest.mark.parametrize("centre", [(10, 20), (1, 62), (63, 0)], ids=["inside", "top-right", "bottom-left"])
def test_cutout_zeroes_exactly_one_clipped_square(centre):
    images = torch.ones(1, 3, 64, 64)
    out = cutout(images, 16, centres=torch.tensor([centre]))
    expected = torch.ones(64, 64)
    expected[max(centre[0] - 8, 0) : centre[0] + 8, max(centre[1] - 8, 0) : centre[1] + 8] = 0
    for channel in out[0]:
        assert torch.equal(channel, expected)


def test_cutout_draws_one_hole_per_sample():
    out = cutout(torch.ones(32, 1, 64, 64), 16)
    zeros = (out == 0).sum(dim=(1, 2, 3))
    assert zeros.min() >= 8 * 8 and zeros.max() <= 16 * 16  # a centre in a corner keeps a quarter


def test_mixreg_weights_lie_in_the_unit_interval_and_the_loss_is_the_weighted_sum():
    torch.manual_seed(0)
    weights, partners = draw_mixing(4000, 0.2, torch.device("cpu"))
    assert 0 <= weights.min() and weights.max() <= 1
    # Beta(0.2, 0.2) is U-shaped: about a third of the mass below 0.1, a third above 0.9.
    assert 0.28 < (weights < 0.1).float().mean() < 0.39 and 0.28 < (weights > 0.9).float().mean() < 0.39
    assert torch.equal(partners.sort().values, torch.arange(4000))
    images = torch.rand(4, 3, 8, 8)
    weights, partners = torch.tensor([0.0, 0.25, 1.0, 0.5]), torch.tensor([1, 0, 3, 2])
    mixed = mix_images(images, weights, partners)
    assert torch.allclose(mixed[1], 0.25 * images[1] + 0.75 * images[0])
    assert torch.equal(mixed[0], images[1]) and torch.equal(mixed[2], images[2])
    logits, actions = torch.randn(4, 18), torch.tensor([3, 5, 7, 9])
    per_sample = [
        w * F.cross_entropy(logits[i], actions[i])
        + (1 - w) * F.cross_entropy(logits[i], actions[partners[i]])
        for i, w in enumerate(weights)
    ]
    assert torch.allclose(
        mixed_cross_entropy(logits, actions, weights, partners), torch.stack(per_sample).mean()
    )


def test_mixreg_policy_trains_on_mixed_images_with_the_mixed_loss():
    policy = PointBCPolicy(make_config(regularizer="mixreg")).train()
    batch = make_batch(policy.config, batch_size=6)
    torch.manual_seed(3)
    loss, _ = policy.forward(batch)
    torch.manual_seed(3)
    weights, partners = draw_mixing(6, 0.2, torch.device("cpu"))
    logits, _ = policy.model({OBS_IMAGE: mix_images(batch[OBS_IMAGE], weights, partners)}, batch[OBS_STATE])
    expected = mixed_cross_entropy(logits, batch[ACTION].long(), weights, partners)
    assert torch.allclose(loss, expected)


def test_mixreg_mixes_every_camera_with_the_same_weight_and_partner():
    policy = PointBCPolicy(make_config((TOP, WRIST), regularizer="mixreg")).train()
    images = torch.rand(6, 3, 32, 32)
    mixed = policy.regularizer.augment({TOP: images, WRIST: images.clone()})
    assert torch.equal(mixed[TOP], mixed[WRIST]) and not torch.equal(mixed[TOP], images)


def test_clop_permutes_positions_never_values_and_alike_in_every_channel():
    batch, channels, side = 8, 5, 6
    positions = torch.arange(side * side, dtype=torch.float32)
    fmap = (
        (positions + 1000 * torch.arange(channels)[:, None])
        .view(1, channels, side, side)
        .repeat(batch, 1, 1, 1)
    )
    out = clop(fmap, alpha=0.9)
    read = out.flatten(2) - 1000 * torch.arange(channels)[:, None]  # (B, C, h * w): source position ids
    assert torch.equal(read, read[:, :1].expand_as(read))  # the same permutation in every channel
    assert torch.equal(read.sort(dim=2).values, positions.expand_as(read))  # a permutation: no value lost
    assert (read != positions).any(dim=2).all()  # alpha 0.9 moves something in every sample
    assert torch.equal(clop(fmap, alpha=0.0), fmap)


def test_clop_swaps_with_4_neighbours():
    """With a small alpha the swaps rarely chain: nearly every moved value comes from a 4-neighbour."""
    torch.manual_seed(0)
    perm = local_permutation(256, 8, 8, alpha=0.05, device=torch.device("cpu"))
    here = torch.arange(64)
    moved = perm != here
    distance = (perm // 8 - here // 8).abs() + (perm % 8 - here % 8).abs()
    assert 0.02 < moved.float().mean() < 0.15
    assert (distance[moved] == 1).float().mean() > 0.9


def test_vqvae_reconstruction_loss_falls_on_a_small_dataset():
    torch.manual_seed(0)
    frames = torch.rand(16, 3, 1, 1).expand(-1, -1, 32, 32).clone()  # a random colour per frame
    for i, frame in enumerate(frames):  # and a square of another colour at a different place in each
        frame[:, 4 * (i // 4) : 4 * (i // 4) + 12, 4 * (i % 4) : 4 * (i % 4) + 12] = torch.rand(3, 1, 1)
    vqvae = VQVAE(3, n_codes=32, code_dim=16)
    optimizer = torch.optim.Adam(vqvae.parameters(), lr=1e-3)
    recon = []
    for _ in range(40):
        loss, recon_loss = vqvae.loss(frames)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        recon.append(recon_loss.item())
    assert sum(recon[-5:]) < 0.5 * sum(recon[:5])
    codes = vqvae.codes(frames)
    assert codes.shape == (16, 4, 4) and codes.dtype == torch.long and torch.equal(codes, vqvae.codes(frames))


def test_oreo_masks_drop_whole_codes_and_scale_the_rest_by_two():
    codes = torch.randint(0, 6, (3, 8, 8))
    fmap = torch.rand(3, 32, 8, 8) + 0.1
    out = drop_codes(fmap, codes, n_codes=6, n_masks=4).view(4, 3, 32, 8, 8)
    for mask in out:
        for sample, code_map, original in zip(mask, codes, fmap, strict=True):
            kept = sample[0] != 0  # (h, w)
            assert torch.allclose(sample[:, kept], 2 * original[:, kept])
            assert (sample[:, ~kept] == 0).all()
            for code in code_map.unique():  # a code is dropped everywhere or nowhere
                assert kept[code_map == code].unique().numel() == 1
    assert not torch.equal(out[0], out[1])  # different masks


def test_oreo_pretrains_its_vqvae_first_then_averages_bc_over_masks():
    config = make_config(regularizer="oreo", oreo_pretrain_steps=2, oreo_masks=3, oreo_codes=16)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    vq_before = [p.detach().clone() for p in policy.regularizer.parameters()]
    logs = [train_step(policy, make_batch(config, batch_size=4, seed=s), optimizer) for s in range(3)]
    assert "vq_loss" in logs[0] and "vq_loss" in logs[1] and "vq_loss" not in logs[2]
    assert int(policy.regularizer.vq_steps) == 2
    vq_after = [p.detach().clone() for p in policy.regularizer.parameters()]
    assert any(not torch.equal(b, a) for b, a in zip(vq_before, vq_after, strict=True))
    train_step(policy, make_batch(config, batch_size=4, seed=5), optimizer)  # frozen once pre-trained
    assert all(torch.equal(a, p) for a, p in zip(vq_after, policy.regularizer.parameters(), strict=True))
    batch = make_batch(config, batch_size=4)
    images = policy.regularizer.augment({OBS_IMAGE: batch[OBS_IMAGE]})
    logits, _ = policy.model(images, batch[OBS_STATE], policy.regularizer.feature_map)
    assert logits.shape == (3 * 4, config.n_actions)  # one copy of the batch per mask


def test_oreo_resumes_from_a_checkpoint_without_pretraining_again(tmp_path):
    config = make_config(regularizer="oreo", oreo_pretrain_steps=1, oreo_codes=16)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_batch(config, batch_size=4), optimizer)
    policy.save_pretrained(tmp_path)
    loaded = PointBCPolicy.from_pretrained(tmp_path)
    assert loaded.regularizer.pretrained and int(loaded.regularizer.vq_steps) == 1
    batch = make_batch(config, batch_size=4, seed=1)
    assert torch.equal(
        policy.regularizer.vqvae(OBS_IMAGE).codes(batch[OBS_IMAGE]),
        loaded.regularizer.vqvae(OBS_IMAGE).codes(batch[OBS_IMAGE]),
    )
    loaded_opt = config.get_optimizer_preset().build(loaded.get_optim_params())
    assert "vq_loss" not in train_step(loaded, batch, loaded_opt)


def stages_equal(policy: PointBCPolicy) -> bool:
    """Whether the policy encoder's IMPALA stages hold the VQ-VAE encoder's weights."""
    policy_stages = policy.model.encoder(OBS_IMAGE).stages.state_dict()
    vq_stages = policy.regularizer.vqvae(OBS_IMAGE).encoder[0].state_dict()
    return all(torch.equal(policy_stages[name], vq_stages[name]) for name in vq_stages)


def test_oreo_starts_the_policy_encoder_from_the_pretrained_vqvae_encoder():
    config = make_config(regularizer="oreo", oreo_pretrain_steps=2, oreo_codes=16)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_batch(config, batch_size=4, seed=0), optimizer)
    assert not stages_equal(policy)  # still pre-training: BC trains its own encoder
    train_step(policy, make_batch(config, batch_size=4, seed=1), optimizer)  # the last pre-training step
    assert policy.regularizer.pretrained and stages_equal(policy)
    params = {id(p) for p in policy.model.encoder(OBS_IMAGE).stages.parameters()}
    assert params <= {id(p) for group in optimizer.param_groups for p in group["params"]}  # still trained
    train_step(policy, make_batch(config, batch_size=4, seed=2), optimizer)
    assert not stages_equal(policy)  # copied once; BC then trains the encoder on from there


def test_oreo_without_pretraining_starts_from_the_fresh_vqvae_encoder_and_resumes_without_a_copy(tmp_path):
    config = make_config(regularizer="oreo", oreo_pretrain_steps=0, oreo_codes=16)
    policy = PointBCPolicy(config)
    assert stages_equal(policy)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_batch(config, batch_size=4), optimizer)
    policy.save_pretrained(tmp_path)
    loaded = PointBCPolicy.from_pretrained(tmp_path)
    trained = loaded.model.encoder(OBS_IMAGE).stages.state_dict()
    loaded_opt = config.get_optimizer_preset().build(loaded.get_optim_params())
    loaded_opt.param_groups[0]["lr"] = 0.0  # a step that changes nothing unless the VQ-VAE is copied in
    train_step(loaded, make_batch(config, batch_size=4, seed=1), loaded_opt)
    after = loaded.model.encoder(OBS_IMAGE).stages.state_dict()
    assert not stages_equal(loaded) and all(torch.equal(trained[k], after[k]) for k in trained)


def test_oreo_computes_each_frames_codes_once_and_looks_them_up_by_index():
    config = make_config(regularizer="oreo", oreo_pretrain_steps=0, oreo_codes=16)
    reg = PointBCPolicy(config).train().regularizer
    vqvae, index = reg.vqvae(OBS_IMAGE), torch.arange(4)
    images, other = torch.rand(4, 3, 32, 32), torch.rand(4, 3, 32, 32)
    with torch.no_grad():  # a fresh codebook sits near 0, one code for every cell: use the frames' own
        z = vqvae.encoder(torch.cat([images, other]))  # (8, 64, 4, 4)
        vqvae.codebook.weight.copy_(torch.cat([z[:, :, 0, 0], z[:, :, 1, 1]]))  # a code per frame and cell
    fresh = vqvae.codes(images)
    assert not torch.equal(vqvae.codes(other), fresh)
    assert torch.equal(reg.codes(OBS_IMAGE, images, index), fresh)
    # Other images under the same indices get the cached codes: the cache is keyed by frame index.
    assert torch.equal(reg.codes(OBS_IMAGE, other, index), fresh)
    assert torch.equal(reg.codes(OBS_IMAGE, other, index + 4), vqvae.codes(other))  # new frames: computed
    assert torch.equal(reg.codes(OBS_IMAGE, other, None), vqvae.codes(other))  # no index: computed
    reg.augment({OBS_IMAGE: other}, index)  # the training step's hook goes through the cache
    assert torch.equal(reg._codes[OBS_IMAGE], fresh)


def test_oreo_cache_off_computes_the_codes_every_step():
    config = make_config(regularizer="oreo", oreo_pretrain_steps=0, oreo_codes=16, oreo_cache_codes=False)
    reg = PointBCPolicy(config).train().regularizer
    index, other = torch.arange(4), torch.rand(4, 3, 32, 32)
    reg.codes(OBS_IMAGE, torch.rand(4, 3, 32, 32), index)
    assert torch.equal(reg.codes(OBS_IMAGE, other, index), reg.vqvae(OBS_IMAGE).codes(other))


@pytest.mark.parametrize(
    "field,value,rule",
    [
        ("dropout_p", 1.0, r"in \[0, 1\)"),
        ("crop_pad", -1, ">= 0"),
        ("cutout_size", 0, "at least 1"),
        ("mixreg_alpha", 0.0, "> 0"),
        ("clop_alpha", 1.5, r"in \[0, 1\]"),
        ("oreo_codes", 0, "at least 1"),
        ("oreo_code_dim", 0, "at least 1"),
        ("oreo_commitment", -0.1, ">= 0"),
        ("oreo_pretrain_steps", -1, ">= 0"),
        ("oreo_masks", 0, "at least 1"),
        ("oreo_lr", 0.0, "> 0"),
    ],
)
def test_bad_baseline_settings_are_refused_with_the_field_and_value(field, value, rule):
    with pytest.raises(ValueError, match=rf"`{field}` must be {rule}. Got {value}\."):
        make_config(**{field: value})
