"""`--policy.n_obs_steps`: frames stacked on channels, from LeRobot's delta indices or the frame cache in
training and from the policy's own queue in evaluation."""

import pytest
import torch
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy, make_policy_config, make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_STATE
from lerobot_policy_point_bc import PointBCConfig, PointBCPolicy
from lerobot_policy_point_bc.regularizers import REGULARIZERS
from test_policy import TOP, WRIST, engaged_config, make_config, train_step

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_stacked_batch(config: PointBCConfig, batch_size: int = 4, seed: int = 0) -> dict:
    """A batch as LeRobot's reader serves `observation_delta_indices`: every observation key (B, n, ...)."""
    gen = torch.Generator().manual_seed(seed)
    n = config.n_obs_steps
    batch = {
        key: torch.rand(batch_size, n, *f.shape, generator=gen) for key, f in config.image_features.items()
    }
    if config.robot_state_feature is not None:
        batch[OBS_STATE] = torch.randn(batch_size, n, *config.robot_state_feature.shape, generator=gen)
    batch[ACTION] = torch.randint(0, config.n_actions, (batch_size,), generator=gen).float()
    batch["index"] = torch.arange(batch_size)
    return batch


def test_n_obs_steps_asks_lerobot_for_the_past_frames_and_is_validated():
    assert make_config().observation_delta_indices is None
    assert make_config(n_obs_steps=4).observation_delta_indices == [-3, -2, -1, 0]
    assert "        n_obs_steps: " in PointBCConfig.__doc__
    with pytest.raises(ValueError, match=r"^`n_obs_steps` must be at least 1\. Got 0\.$"):
        make_config(n_obs_steps=0)


def test_each_encoder_takes_the_stacked_channels():
    policy = PointBCPolicy(engaged_config("oreo", (TOP, WRIST), n_obs_steps=4))
    for key in (TOP, WRIST):
        assert policy.model.encoder(key).stages[0][0].in_channels == 12
        assert policy.config.encoder_input_shape(key) == (12, 32, 32)
    assert policy.regularizer.vqvae(TOP).encoder[0][0][0].in_channels == 12  # it reconstructs the stack


def test_frames_from_delta_indices_are_stacked_oldest_first_and_only_the_current_state_is_read():
    config = make_config(n_obs_steps=3)
    policy = PointBCPolicy(config).eval()
    batch = make_stacked_batch(config, batch_size=5)
    stacked = {**batch, OBS_IMAGE: batch[OBS_IMAGE].flatten(1, 2), OBS_STATE: batch[OBS_STATE][:, -1]}
    assert torch.equal(policy._images(batch)[OBS_IMAGE][:, 3:6], batch[OBS_IMAGE][:, 1])
    loss, _ = policy.forward(batch)
    loss_stacked, _ = policy.forward(stacked)
    assert torch.equal(loss, loss_stacked)
    with pytest.raises(ValueError, match=r"`observation\.image` must be \(B, 3, C, H, W\)"):
        policy.forward({**batch, OBS_IMAGE: batch[OBS_IMAGE][:, 0]})  # one frame where three belong


def test_select_action_queues_the_last_frames_filled_with_the_first_after_reset():
    config = make_config(n_obs_steps=3)
    policy = PointBCPolicy(config).eval()
    seen = []
    predict = policy.predict_action_chunk
    policy.predict_action_chunk = lambda batch: seen.append(batch[OBS_IMAGE]) or predict(batch)
    frames = [torch.rand(2, 3, 32, 32) for _ in range(5)]  # 2 envs in lockstep
    state = torch.randn(2, 4)
    policy.reset()
    actions = [policy.select_action({OBS_IMAGE: f, OBS_STATE: state}) for f in frames[:4]]
    policy.reset()
    policy.select_action({OBS_IMAGE: frames[4], OBS_STATE: state})
    expected = [(0, 0, 0), (0, 0, 1), (0, 1, 2), (1, 2, 3), (4, 4, 4)]
    for got, order in zip(seen, expected, strict=True):
        assert torch.equal(got, torch.cat([frames[i] for i in order], dim=1))  # (2, 9, 32, 32)
    logits, _ = policy.model({OBS_IMAGE: seen[3]}, state)
    assert torch.equal(actions[3], logits.argmax(1).float()[:, None])


def test_one_obs_step_keeps_select_action_as_it_was():
    policy = PointBCPolicy(make_config()).eval()
    batch = make_stacked_batch(policy.config, batch_size=3)
    batch = {**batch, OBS_IMAGE: batch[OBS_IMAGE][:, 0], OBS_STATE: batch[OBS_STATE][:, 0]}
    assert torch.equal(policy.select_action(batch), policy.predict_action_chunk(batch)[:, 0])
    assert all(len(q) == 0 for q in policy._queues.values())


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_registered_regularizer_trains_on_stacked_frames(regularizer):
    config = engaged_config(regularizer, n_obs_steps=3)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(2):  # OREO pre-trains on the first step and masks from the second
        logs = train_step(policy, make_stacked_batch(config, batch_size=6, seed=seed), optimizer)
        assert all(torch.isfinite(torch.tensor(v)) for v in logs.values()), logs


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_augmentation_treats_the_frames_of_a_stack_alike(regularizer):
    """A stack of four copies of one frame stays four copies: one shift, hole or mixing per sample."""
    n = 4
    policy = PointBCPolicy(engaged_config(regularizer, n_obs_steps=n)).train()
    frame = torch.rand(8, 3, 32, 32)
    out = policy.regularizer.augment({OBS_IMAGE: frame.repeat(1, n, 1, 1)})[OBS_IMAGE]  # (8, 12, 32, 32)
    frames = out.chunk(n, dim=1)
    assert all(torch.equal(f, frames[0]) for f in frames[1:])
    if regularizer in ("crop", "cutout", "mixreg"):
        assert not torch.equal(frames[0], frame)


def test_a_checkpoint_keeps_n_obs_steps_and_acts_from_its_queue(tmp_path):
    config = make_config(n_obs_steps=4)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_stacked_batch(config), optimizer)
    policy.save_pretrained(tmp_path)
    loaded = PointBCPolicy.from_pretrained(tmp_path)
    assert loaded.config.n_obs_steps == 4 and loaded.config.observation_delta_indices == [-3, -2, -1, 0]
    policy.eval().reset()
    frames = [{OBS_IMAGE: torch.rand(3, 3, 32, 32), OBS_STATE: torch.randn(3, 4)} for _ in range(5)]
    assert all(torch.equal(policy.select_action(f), loaded.select_action(f)) for f in frames)


def test_held_stacks_equal_the_stacks_lerobot_decodes(scripted_run):
    """The frame cache builds each stack from its store, clamped to the episode's first frame as LeRobot's
    reader clamps its delta indices: the same stacked inputs and the same loss as decoded frames."""
    root = scripted_run["root"]
    config = make_policy_config("point_bc", device="cpu", regularizer="none", n_obs_steps=4)
    delta = resolve_delta_timestamps(config, LeRobotDatasetMetadata("local/test", root=root))
    decoded_ds = LeRobotDataset("local/test", root=root, delta_timestamps=delta)
    held_ds = LeRobotDataset("local/test", root=root, delta_timestamps=delta)
    policy = make_policy(config, ds_meta=held_ds.meta).eval()
    assert policy.frames is not None
    preprocessor, _ = make_pre_post_processors(config, dataset_stats=held_ds.meta.stats)
    starts = [int(s) for s in decoded_ds.meta.episodes["dataset_from_index"]]
    rows = sorted({s + k for s in starts for k in (0, 1, 2, 5)} | {len(decoded_ds) - 1})

    def batch_of(ds: LeRobotDataset) -> dict:
        loader = torch.utils.data.DataLoader(torch.utils.data.Subset(ds, rows), batch_size=len(rows))
        return preprocessor(next(iter(loader)))

    decoded, held = batch_of(decoded_ds), batch_of(held_ds)
    assert decoded[OBS_IMAGE].shape == (len(rows), 4, 3, 64, 64) and OBS_IMAGE not in held
    # The reader skips the past states the policy never reads: the item keeps its current row.
    assert held[OBS_STATE].shape == (len(rows), 4) and decoded[OBS_STATE].shape == (len(rows), 4, 4)
    assert torch.equal(policy._state(held), policy._state(decoded))
    held_images, decoded_images = policy._images(held)[OBS_IMAGE], policy._images(decoded)[OBS_IMAGE]
    assert held_images.shape == (len(rows), 12, 64, 64)
    assert torch.equal(held_images, decoded_images)
    first = rows.index(starts[1])  # an episode's first frame: its three past frames are copies of it
    assert all(torch.equal(held_images[first, 3 * k : 3 * k + 3], held_images[first, 9:]) for k in range(3))
    loss_decoded, _ = policy.forward(decoded)
    loss_held, _ = policy.forward(held)
    assert torch.allclose(loss_decoded, loss_held, rtol=1e-4)  # memory layouts may pick other kernels
