"""The `point_bc` policy as LeRobot drives it: shapes, actions, checkpoints, target syncs, bad input."""

import dataclasses

import pytest
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_IMAGES, OBS_STATE
from lerobot_policy_point_bc import PointBCConfig, PointBCPolicy
from lerobot_policy_point_bc.regularizers import REGULARIZERS, StepContext

TOP, WRIST = f"{OBS_IMAGES}.top", f"{OBS_IMAGES}.wrist"


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_config(cameras=(OBS_IMAGE,), size=32, state_dim=4, **overrides) -> PointBCConfig:
    inputs = {cam: PolicyFeature(FeatureType.VISUAL, (3, size, size)) for cam in cameras}
    if state_dim:
        inputs[OBS_STATE] = PolicyFeature(FeatureType.STATE, (state_dim,))
    defaults = {"device": "cpu", "point_warmup_steps": 0, "n_actions": 18}
    return PointBCConfig(
        input_features=inputs,
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (1,))},
        **{**defaults, **overrides},
    )


def make_batch(config: PointBCConfig, batch_size: int = 4, seed: int = 0) -> dict:
    gen = torch.Generator().manual_seed(seed)
    batch = {key: torch.rand(batch_size, *f.shape, generator=gen) for key, f in config.image_features.items()}
    if config.robot_state_feature is not None:
        batch[OBS_STATE] = torch.randn(batch_size, *config.robot_state_feature.shape, generator=gen)
    batch[ACTION] = torch.randint(0, config.n_actions, (batch_size,), generator=gen).float()
    batch["index"] = torch.arange(batch_size)
    return batch


def train_step(
    policy: PointBCPolicy, batch: dict, optimizer: torch.optim.Optimizer, bf16: bool = False
) -> dict:
    """One step as LeRobot's `update_policy` runs it (`bf16`: under accelerate's CPU autocast)."""
    policy.train()
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        loss, logs = policy.forward(batch)
    loss.backward()
    optimizer.step()
    optimizer.zero_grad()
    policy.update()
    return logs


@pytest.mark.parametrize(
    "cameras,state_dim",
    [((OBS_IMAGE,), 4), ((TOP, WRIST), 4), ((TOP, WRIST), 0)],
    ids=["one", "two", "nostate"],
)
def test_forward_and_select_action_shapes(cameras, state_dim):
    config = make_config(cameras, state_dim=state_dim)
    policy = PointBCPolicy(config)
    batch = make_batch(config, batch_size=3)
    loss, logs = policy.forward(batch)
    assert loss.shape == () and torch.isfinite(loss)
    assert set(logs) == {"bc_loss", "acc", "reg_loss", "disc_loss", "disc_acc"}
    assert all(isinstance(v, float) for v in logs.values())
    action = policy.select_action(batch)
    assert action.shape == (3, 1)
    assert torch.equal(action, action.round()) and 0 <= action.min() and action.max() < config.n_actions


def test_action_arriving_as_one_by_batch_is_reshaped():
    """A (1,) dataset feature can reach the policy as (1, B) after LeRobot's batch step."""
    config = make_config()
    policy = PointBCPolicy(config).eval()
    batch = make_batch(config, batch_size=5)
    loss_flat, _ = policy.forward(batch)
    loss_row, _ = policy.forward({**batch, ACTION: batch[ACTION][None, :]})
    loss_col, _ = policy.forward({**batch, ACTION: batch[ACTION][:, None]})
    assert torch.allclose(loss_flat, loss_row) and torch.allclose(loss_flat, loss_col)


def test_encoder_size_follows_the_image_size():
    for size, map_side in ((64, 8), (96, 12)):
        policy = PointBCPolicy(make_config(size=size))
        encoder = policy.model.encoder(OBS_IMAGE)
        assert encoder.map_hw == (map_side, map_side)
        assert encoder.fc.in_features == 32 * map_side * map_side
        assert policy.select_action(make_batch(policy.config, 2)).shape == (2, 1)
    at_64 = PointBCPolicy(make_config(size=64, state_dim=0)).model
    assert sum(p.numel() for p in at_64.encoders.parameters()) == 622_144  # POINT.md's count


# Settings under which every regularizer is fully engaged from the second training step on.
ENGAGED = {"oreo": {"oreo_pretrain_steps": 1, "oreo_codes": 16, "oreo_masks": 2}}


def engaged_config(regularizer: str, cameras=(OBS_IMAGE,), **overrides) -> PointBCConfig:
    return make_config(cameras, regularizer=regularizer, **{**ENGAGED.get(regularizer, {}), **overrides})


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_registered_regularizer_trains(regularizer):
    config = engaged_config(regularizer)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(2):
        before = [p.detach().clone() for p in policy.model.parameters()]
        logs = train_step(policy, make_batch(config, batch_size=6, seed=seed), optimizer)
        assert all(torch.isfinite(torch.tensor(v)) for v in logs.values())
        assert any(not torch.equal(b, p) for b, p in zip(before, policy.model.parameters(), strict=True))
        # The BC loss never leaves gradients on the regularizer's own parts (D, target, VQ-VAE): they
        # would distort LeRobot's gradient clipping over policy.parameters().
        assert all(p.grad is None for p in policy.regularizer.parameters())


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_registered_regularizer_acts_only_in_training(regularizer):
    config = engaged_config(regularizer, (TOP, WRIST))
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_batch(config, batch_size=4), optimizer)
    policy.eval()
    batch = make_batch(config, batch_size=5, seed=1)
    logits, _ = policy.model({key: batch[key] for key in (TOP, WRIST)}, batch[OBS_STATE])
    loss, logs = policy.forward(batch)
    assert torch.allclose(loss, F.cross_entropy(logits, batch[ACTION].long())) and logs["reg_loss"] == 0.0
    assert torch.equal(policy.select_action(batch), logits.argmax(1).float()[:, None])


@pytest.mark.parametrize("regularizer", sorted(set(REGULARIZERS) - {"mixreg"}))
def test_every_per_camera_regularizer_leaves_cameras_outside_point_cameras_alone(regularizer):
    """mixreg is left out: it mixes whole observations, all cameras with one weight."""
    config = engaged_config(regularizer, (TOP, WRIST), point_cameras=["top"])
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(2):  # OREO pre-trains on the first step and masks from the second
        train_step(policy, make_batch(config, batch_size=4, seed=seed), optimizer)
    reg, batch = policy.regularizer.train(), make_batch(config, batch_size=4, seed=2)
    images = reg.augment({key: batch[key] for key in (TOP, WRIST)})
    assert torch.equal(images[WRIST], batch[WRIST])
    fmap = torch.rand(4, 32, 4, 4)
    out = reg.feature_map(WRIST, fmap)
    assert torch.equal(out, fmap.repeat(out.shape[0] // 4, 1, 1, 1))
    if regularizer not in ("none", "point"):  # the named camera is regularised
        top = reg.feature_map(TOP, fmap)
        changed_map = not torch.equal(top, fmap.repeat(top.shape[0] // 4, 1, 1, 1))
        assert changed_map or not torch.equal(images[TOP], batch[TOP])


@pytest.mark.parametrize("regularizer", sorted(REGULARIZERS))
def test_every_registered_regularizer_survives_save_and_load(regularizer, tmp_path):
    config = engaged_config(regularizer, (TOP, WRIST))
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(2):
        train_step(policy, make_batch(config, batch_size=4, seed=seed), optimizer)
    policy.save_pretrained(tmp_path)
    loaded = PointBCPolicy.from_pretrained(tmp_path)
    assert loaded.config.regularizer == regularizer
    state, loaded_state = policy.state_dict(), loaded.state_dict()
    assert list(state) == list(loaded_state)
    assert all(torch.equal(state[name], loaded_state[name]) for name in state)  # VQ-VAE, D, target
    loaded_opt = config.get_optimizer_preset().build(loaded.get_optim_params())
    assert torch.isfinite(torch.tensor(train_step(loaded, make_batch(config, seed=3), loaded_opt)["bc_loss"]))


def test_point_cameras_limits_the_penalty_to_the_named_camera():
    config = make_config((TOP, WRIST), point_cameras=["top"])
    policy = PointBCPolicy(config).train()
    assert list(policy.regularizer.discs) == ["observation_images_top"]
    batch = make_batch(config, batch_size=6)
    images = {key: batch[key] for key in (TOP, WRIST)}
    logits, features = policy.model(images, batch[OBS_STATE])
    ctx = StepContext(images, batch[OBS_STATE], batch[ACTION].long(), logits, features, None, 0)
    reg_term, logs = policy.regularizer.loss(policy.model, ctx)
    reg_term.backward()
    assert 0.0 <= logs["disc_acc"] <= 1.0 and logs["reg_loss"] < 0
    assert policy.model.encoder(TOP).fc.weight.grad.abs().sum() > 0
    assert policy.model.encoder(WRIST).fc.weight.grad is None
    with pytest.raises(ValueError, match="`point_cameras` must name"):
        PointBCPolicy(make_config((TOP,), point_cameras=["side"]))


def test_save_and_load_gives_the_same_actions_and_training_state(tmp_path):
    config = make_config((TOP, WRIST), target_update_period=3)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    for seed in range(2):
        train_step(policy, make_batch(config, batch_size=4, seed=seed), optimizer)
    policy.save_pretrained(tmp_path)
    loaded = PointBCPolicy.from_pretrained(tmp_path)
    batch = make_batch(config, batch_size=8, seed=9)
    assert torch.equal(policy.eval().select_action(batch), loaded.select_action(batch))
    assert int(loaded.n_steps) == 2
    for a, b in zip(policy.state_dict().values(), loaded.state_dict().values(), strict=True):
        assert torch.equal(a, b)  # target and discriminators included
    loaded_opt = config.get_optimizer_preset().build(loaded.get_optim_params())
    assert "disc_acc" in train_step(loaded, batch, loaded_opt)  # D's optimiser is rebuilt on demand


def test_target_is_copied_when_warmup_ends_and_every_period():
    config = make_config(point_warmup_steps=2, target_update_period=3)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    target, live = policy.regularizer.target, policy.model

    def synced() -> bool:
        pairs = zip(target.state_dict().values(), live.state_dict().values(), strict=True)
        return all(torch.equal(a, b) for a, b in pairs)

    history = []
    for step in range(1, 7):
        logs = train_step(policy, make_batch(config, seed=step), optimizer)
        history.append((step, synced(), "disc_acc" in logs))
    # steps 1-2: warm-up, no regularizer; copies after steps 2 and 5; active from the 3rd step on.
    assert history == [
        (1, False, False),
        (2, True, False),
        (3, False, True),
        (4, False, True),
        (5, True, True),
        (6, False, True),
    ]


def test_cached_maps_equal_fresh_maps_until_the_target_is_copied():
    config = make_config(target_update_period=1)
    policy = PointBCPolicy(config).train()
    reg = policy.regularizer
    batch = make_batch(config, batch_size=4)
    fresh = reg.target.gradcam_maps({OBS_IMAGE: batch[OBS_IMAGE]}, batch[OBS_STATE], [OBS_IMAGE])[OBS_IMAGE]
    images = {OBS_IMAGE: batch[OBS_IMAGE]}
    ctx = StepContext(
        images, batch[OBS_STATE], batch[ACTION].long(), torch.zeros(4, 18), {}, batch["index"], 0
    )
    assert torch.allclose(reg.target_maps(ctx)[OBS_IMAGE], fresh)
    # A different image under a cached index returns the cached map: the cache is keyed by index.
    other = {**ctx.__dict__, "images": {OBS_IMAGE: torch.rand(4, 3, 32, 32)}}
    assert torch.allclose(reg.target_maps(StepContext(**other))[OBS_IMAGE], fresh)
    reg.on_step(policy.model, 1)  # a target copy clears the cache
    assert not torch.allclose(reg.target_maps(StepContext(**other))[OBS_IMAGE], fresh)


def test_config_without_images_is_refused():
    with pytest.raises(ValueError, match="`input_features` must contain at least one image feature"):
        PointBCPolicy(make_config(cameras=()))


def test_dataset_with_more_actions_than_the_head_is_refused():
    config = make_config(n_actions=4)
    stats = {ACTION: {"min": torch.tensor([0.0]), "max": torch.tensor([17.0])}}
    with pytest.raises(ValueError, match=r"`n_actions` must be greater than .* Got n_actions=4 .* 17"):
        PointBCPolicy(config, dataset_stats=stats)
    PointBCPolicy(make_config(n_actions=18), dataset_stats=stats)  # 0..17 fits 18 actions
    with pytest.raises(ValueError, match="`action` must hold ids >= 0"):
        PointBCPolicy(
            make_config(), dataset_stats={ACTION: {"min": torch.tensor([-1.0]), "max": stats[ACTION]["max"]}}
        )


def test_unknown_regularizer_is_refused():
    with pytest.raises(ValueError, match=r"`regularizer` must be one of \[.*'point'.*\]. Got 'pointt'"):
        make_config(regularizer="pointt")


def test_an_action_feature_that_is_neither_an_id_nor_one_hot_is_refused():
    config = make_config()
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (2, 3))}
    with pytest.raises(ValueError, match=r"must have shape \(1,\) holding a discrete action id or \(n,\)"):
        PointBCPolicy(config)
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (7,))}
    with pytest.raises(ValueError, match="`n_actions` must equal the length of the one-hot `action`, 7"):
        PointBCPolicy(config)


def test_one_hot_actions_train_as_their_ids_and_size_the_head():
    ids = PointBCPolicy(make_config(regularizer="none")).train()
    config = make_config(regularizer="none", n_actions=None)
    config.output_features = {ACTION: PolicyFeature(FeatureType.ACTION, (18,))}
    onehot = PointBCPolicy(config).train()
    onehot.load_state_dict(ids.state_dict())
    assert config.n_actions == 18
    batch = make_batch(ids.config)
    vectors = {**batch, ACTION: torch.eye(18)[batch[ACTION].long()]}
    assert onehot.forward(vectors)[0].item() == pytest.approx(ids.forward(batch)[0].item())
    assert onehot.eval().select_action(vectors).shape == (4, 1)  # ids: the envs take either


def test_n_actions_unset_without_a_dataset_says_what_to_do():
    with pytest.raises(ValueError, match="`n_actions` is unknown: set --policy.n_actions"):
        PointBCPolicy(make_config(n_actions=None))


def test_every_config_field_is_documented():
    base = {f.name for f in dataclasses.fields(PreTrainedConfig)} - {"push_to_hub"}
    own = [f.name for f in dataclasses.fields(PointBCConfig) if f.name not in base]
    missing = [name for name in own if f"        {name}: " not in PointBCConfig.__doc__]
    assert not missing, f"fields without an Args: entry: {missing}"


@pytest.mark.parametrize("point_loss", ["positive", "confusion", "minimax"])
def test_every_point_loss_trains_the_encoder_against_a_frozen_discriminator(point_loss):
    config = make_config(point_loss=point_loss)
    policy = PointBCPolicy(config)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    train_step(policy, make_batch(config, batch_size=8, seed=0), optimizer)
    disc = [p.detach().clone() for p in policy.regularizer.discs.parameters()]
    policy.train()
    loss, logs = policy.forward(make_batch(config, batch_size=8, seed=1))
    torch.autograd.backward(loss)
    assert all(p.grad is None for p in policy.regularizer.discs.parameters())  # only D's own Adam moves D
    assert policy.model.encoder(OBS_IMAGE).fc.weight.grad.abs().sum() > 0
    assert "disc_acc" in logs and torch.isfinite(loss)
    after = policy.regularizer.discs.parameters()
    assert not all(torch.equal(a, b) for a, b in zip(disc, after, strict=True))


def test_unknown_point_loss_is_refused():
    with pytest.raises(ValueError, match=r"`point_loss` must be one of \['positive', 'confusion', 'min"):
        make_config(point_loss="negative")
