"""The fast training path: bf16 autocast (LeRobot's `--policy.use_amp=true`) for every regularizer, and the
decoded-frame cache that lets LeRobot's reader skip image decoding."""

import logging

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy, make_policy_config, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_IMAGE
from lerobot_policy_point_bc import PointBCPolicy
from lerobot_policy_point_bc.frame_cache import HELD_ATTR, load_frames
from lerobot_policy_point_bc.regularizers import REGULARIZERS
from test_policy import engaged_config, make_batch, train_step

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_registered_regularizer_trains_under_bf16_autocast(regularizer):
    config = engaged_config(regularizer)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(3):  # POINT's third step reads its map cache, filled in bf16 steps
        logs = train_step(policy, make_batch(config, batch_size=6, seed=seed), optimizer, bf16=True)
        assert all(torch.isfinite(torch.tensor(v)) for v in logs.values()), logs
    assert all(p.dtype == torch.float32 for p in policy.parameters())


def test_bf16_gradcam_maps_match_fp32_maps_on_a_trained_model(scripted_run):
    """GradCAM++ runs its conv stages in bf16 under autocast and the rest in fp32 (gradcam.py)."""
    torch.manual_seed(0)
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    config = make_policy_config("point_bc", device="cpu", regularizer="none", optimizer_lr=1e-3)
    policy = make_policy(config, ds_meta=ds.meta)
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=ds.meta.stats)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    loader = torch.utils.data.DataLoader(ds, batch_size=32, shuffle=True, drop_last=True)
    policy.train()
    for _ in range(25):  # 100 steps: the model fits most frames, so its maps explain a decision
        for batch in loader:
            loss, _ = policy.forward(preprocessor(batch))
            loss.backward()
            optimizer.step()
            optimizer.zero_grad()
    batch = preprocessor(next(iter(torch.utils.data.DataLoader(ds, batch_size=len(ds)))))
    _, logs = policy.eval().forward(batch)
    assert logs["acc"] > 0.6
    model = policy.model
    images = policy._images(batch)  # the held frames: the reader left them out
    fp32 = model.gradcam_maps(images, batch["observation.state"], [OBS_IMAGE])[OBS_IMAGE]
    with torch.autocast("cpu", dtype=torch.bfloat16):
        bf16 = model.gradcam_maps(images, batch["observation.state"], [OBS_IMAGE])[OBS_IMAGE]
    assert bf16.dtype == torch.float32
    same_class = fp32.flatten(1).argmax(1) == bf16.flatten(1).argmax(1)
    assert same_class.float().mean() > 0.9  # the hottest cell agrees on almost every frame
    assert (bf16 - fp32).abs().mean() < 0.03
    corr = torch.corrcoef(torch.stack([fp32.flatten(), bf16.flatten()]))[0, 1]
    assert corr > 0.98


def test_held_frames_equal_the_frames_lerobot_decodes(scripted_run):
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    shape = tuple(ds.meta.features[OBS_IMAGE]["shape"])
    store = load_frames(scripted_run["root"], [OBS_IMAGE], {OBS_IMAGE: shape})
    for i in (0, len(ds) // 2, len(ds) - 1):
        item = ds[i]
        held = store.images(item["index"][None])[OBS_IMAGE][0]
        assert torch.equal(held, item[OBS_IMAGE])


def test_a_policy_built_for_training_holds_the_frames_and_the_reader_skips_them(scripted_run):
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    assert OBS_IMAGE in ds[0]
    config = make_policy_config("point_bc", device="cpu", point_warmup_steps=0)
    policy = make_policy(config, ds_meta=ds.meta)
    assert policy.frames is not None and getattr(ds.meta, HELD_ATTR).keys == (OBS_IMAGE,)
    item = ds[3]
    assert OBS_IMAGE not in item and ACTION in item and "index" in item  # nothing else is left out
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=ds.meta.stats)
    batch = preprocessor(next(iter(torch.utils.data.DataLoader(ds, batch_size=8))))
    policy.train()
    loss, logs = policy.forward(batch)
    loss.backward()
    assert torch.isfinite(loss) and "disc_acc" in logs
    # Evaluation hands the policy images, which it uses as they come.
    frame = {OBS_IMAGE: torch.zeros(2, 3, 64, 64), "observation.state": torch.zeros(2, 4)}
    assert policy.select_action(preprocessor(frame)).shape == (2, 1)


def test_held_frames_give_the_same_loss_as_decoded_frames(scripted_run):
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    decoded = next(iter(torch.utils.data.DataLoader(ds, batch_size=8)))
    config = make_policy_config("point_bc", device="cpu", regularizer="none")
    policy = make_policy(config, ds_meta=ds.meta).eval()
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=ds.meta.stats)
    held = next(iter(torch.utils.data.DataLoader(ds, batch_size=8)))
    assert OBS_IMAGE in decoded and OBS_IMAGE not in held
    assert torch.equal(policy._images(preprocessor(held))[OBS_IMAGE], decoded[OBS_IMAGE])
    loss_decoded, _ = policy.forward(preprocessor(decoded))
    loss_held, _ = policy.forward(preprocessor(held))
    assert torch.allclose(loss_decoded, loss_held, rtol=1e-4)  # memory layouts may pick other kernels


def test_spawned_dataloader_workers_skip_held_frames_too(scripted_run):
    """lerobot-train's workers are spawned: they unpickle the dataset, and with it the reader patch."""
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    make_policy(make_policy_config("point_bc", device="cpu"), ds_meta=ds.meta)
    loader = torch.utils.data.DataLoader(ds, batch_size=4, num_workers=1, multiprocessing_context="spawn")
    batch = next(iter(loader))
    assert OBS_IMAGE not in batch and batch[ACTION].shape[0] == 4


def test_a_dataset_over_the_bound_trains_without_the_cache_and_says_so(scripted_run, caplog):
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    config = make_policy_config("point_bc", device="cpu", frame_cache_gb=1e-6)
    with caplog.at_level(logging.WARNING):
        policy = make_policy(config, ds_meta=ds.meta)
    assert policy.frames is None and "--policy.frame_cache_gb" in caplog.text
    assert OBS_IMAGE in ds[0]


def test_frame_cache_off_leaves_the_dataset_alone(scripted_run):
    ds = LeRobotDataset("local/test", root=scripted_run["root"])
    policy = make_policy(make_policy_config("point_bc", device="cpu", frame_cache=False), ds_meta=ds.meta)
    assert policy.frames is None and OBS_IMAGE in ds[0]


def test_a_batch_without_images_or_held_frames_names_the_missing_feature():
    config = engaged_config("none")
    policy = PointBCPolicy(config)
    batch = make_batch(config)
    del batch[OBS_IMAGE]
    with pytest.raises(KeyError, match=r"observation\.image"):
        policy.forward(batch)


def test_bf16_autocast_is_chosen_only_where_the_cpu_has_bf16_instructions():
    """On plain AVX512 oneDNN emulates bf16 and autocast is slower than fp32: the fast flags leave it off."""
    from pathlib import Path

    from point_lerobot.train_flags import fast_train_flags

    flags = set(Path("/proc/cpuinfo").read_text().split())
    native = bool(flags & {"amx_bf16", "avx512_bf16"})
    assert ("--policy.use_amp=true" in fast_train_flags("cpu")) == native
    assert "--policy.use_amp=true" in fast_train_flags("cuda")
