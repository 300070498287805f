"""The feature analyses end to end on tiny point_bc checkpoints: the frames and positions they read from
the env, position_probe and mine as commands (every object in the JSON, sane values), Figure 4 as a PNG,
and bad input as one line."""

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_STATE
from lerobot_policy_point_bc import PointBCConfig, PointBCPolicy

from point_lerobot.analysis import figure4, heatmaps, mine, position_probe
from point_lerobot.analysis.checkpoint import load_policy
from point_lerobot.analysis.heatmaps import heatmap_grid
from point_lerobot.analysis.rollouts import (
    Frames,
    ObservationSpec,
    check_point_bc,
    collect_frames,
    encode,
    expert_episodes,
    model_batch,
    object_positions,
    observation_spec,
    run_command,
    select_positions,
    stack_history,
)
from point_lerobot.seeds import SCRIPTED_START, TEST, VALIDATION

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TASK = "MR-T1D-v0"
SIZE = 32
"""Smaller than the envs' default 64, so the commands must read the image size from the checkpoint."""


def tiny_config(regularizer: str = "point", n_obs_steps: int = 1) -> PointBCConfig:
    return PointBCConfig(
        input_features={
            OBS_IMAGE: PolicyFeature(FeatureType.VISUAL, (3, SIZE, SIZE)),
            OBS_STATE: PolicyFeature(FeatureType.STATE, (4,)),
        },
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (1,))},
        device="cpu",
        regularizer=regularizer,
        n_obs_steps=n_obs_steps,
        point_warmup_steps=0,
        n_actions=18,
        frame_cache=False,
    )


def make_checkpoint(path: Path, regularizer: str, steps: int = 15) -> Path:
    """A point_bc checkpoint as lerobot-train writes one (policy and processors), trained a few steps on
    expert frames of training layouts."""
    torch.manual_seed(0)
    config = tiny_config(regularizer)
    stats = {OBS_STATE: {"mean": torch.zeros(4), "std": torch.full((4,), 0.5)}}
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=stats)
    policy = PointBCPolicy(config)
    spec = ObservationSpec(SIZE, "allo", {OBS_IMAGE: None})
    episodes = list(expert_episodes(TASK, [SCRIPTED_START, SCRIPTED_START + 1], spec))
    batch = model_batch(preprocessor, [o for e in episodes for o in e.observations])
    batch[ACTION] = torch.as_tensor(np.concatenate([e.expert_actions for e in episodes]), dtype=torch.float32)
    optimizer = config.get_optimizer_preset().build(policy.get_optim_params())
    policy.train()
    for _ in range(steps):
        loss, _ = policy.forward(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        policy.update()
    for part in (policy, preprocessor, postprocessor):
        part.save_pretrained(path)
    return path


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("checkpoints")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    made = {reg: make_checkpoint(base / reg, reg) for reg in ("dropout", "point")}
    torch.set_num_threads(threads)
    return made


def test_positions_are_the_envs_true_state_with_every_object_named():
    env = gym.make("gym_magical/MR-T2D-v0")
    env.reset(seed=VALIDATION.start)
    positions = object_positions(env)
    assert list(positions) == ["robot", "goal", "target_0", "target_1", "distractor_0"]
    world, layout = env.unwrapped.world, env.unwrapped.layout
    assert np.allclose(positions["robot"], world.robot.body.position)
    targets = [world.blocks[i].body.position for i in layout.target_ids]
    assert np.allclose([positions["target_0"], positions["target_1"]], targets)
    x0, y0, x1, y1 = layout.goal
    assert x0 < positions["goal"][0] < x1 and y0 < positions["goal"][1] < y1
    stacked = {name: p[None] for name, p in positions.items()}
    assert select_positions(stacked, "target").shape == (1, 4)
    assert select_positions(stacked, "target_1").shape == (1, 2)
    with pytest.raises(ValueError, match="`object` must be one of"):
        select_positions(stacked, "wall")


def test_the_egocentric_camera_sees_positions_in_the_robots_frame():
    """A robot at (0.5, 0) facing -x (angle pi/2): the origin is 0.5 ahead, (0.5, 0.5) 0.5 to its right."""
    positions = {"robot": np.array([[0.5, 0.0]] * 2), "target_0": np.array([[0.0, 0.0], [0.5, 0.5]])}
    spec = ObservationSpec(SIZE, "ego", {OBS_IMAGE: None})
    frames = Frames(
        {}, positions, np.full(2, np.pi / 2), np.zeros(2), np.zeros(2), np.zeros(2), [0], 1.0, spec
    )
    seen = frames.camera_positions(OBS_IMAGE)
    assert list(seen) == ["target_0"] and np.allclose(seen["target_0"], [[0.0, 0.5], [0.5, 0.0]])
    allo = Frames({}, positions, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), [0], 1.0,
                  ObservationSpec(SIZE, "allo", {OBS_IMAGE: None}))  # fmt: skip
    assert allo.camera_positions(OBS_IMAGE) is positions


def test_observation_spec_follows_the_checkpoints_image_features():
    def config(*keys, size=64):
        return SimpleNamespace(
            image_features={k: PolicyFeature(FeatureType.VISUAL, (3, size, size)) for k in keys},
            robot_state_feature=PolicyFeature(FeatureType.STATE, (4,)),
        )

    assert observation_spec(config(OBS_IMAGE, size=96), "allo") == ObservationSpec(
        96, "allo", {OBS_IMAGE: None}
    )
    assert observation_spec(config(OBS_IMAGE), "ego").view == "ego"
    with pytest.raises(ValueError, match="does not record its camera: pass --view allo or --view ego"):
        observation_spec(config(OBS_IMAGE))  # an ego model probed on allo frames would be silently wrong
    both = observation_spec(config("observation.images.allo", "observation.images.ego"))
    assert both.view == "both" and both.cameras["observation.images.ego"] == "ego"
    with pytest.raises(ValueError, match="must be observation.image or"):
        observation_spec(config("observation.images.top"))
    with pytest.raises(ValueError, match="must be a point_bc policy"):
        check_point_bc(SimpleNamespace(type="act"))


def test_frames_hold_the_models_features_and_the_expert_actions(checkpoints):
    policy, preprocessor = load_policy(checkpoints["point"])
    seeds = [VALIDATION.start, VALIDATION.start + 1]
    frames = collect_frames(policy, preprocessor, TASK, seeds, "allo", progress=False)
    features = frames.features[OBS_IMAGE]
    assert features.shape == (frames.num_frames, 256) and frames.num_frames > 20
    assert set(np.unique(frames.episodes)) == {0, 1}
    assert {name: p.shape for name, p in frames.positions.items()} == {
        name: (frames.num_frames, 2) for name in ("robot", "goal", "target_0", "distractor_0")
    }
    first = next(expert_episodes(TASK, seeds[:1], frames.spec))
    batch = model_batch(preprocessor, first.observations[:3])
    _, direct = policy.model({OBS_IMAGE: batch[OBS_IMAGE]}, batch[OBS_STATE])
    assert np.allclose(direct[OBS_IMAGE].detach().numpy(), features[:3], atol=1e-5)
    assert np.array_equal(frames.expert_actions[: len(first.expert_actions)], first.expert_actions)
    assert 0.0 <= frames.bc_accuracy <= 1.0 and frames.summary()["image_size"] == SIZE


def test_stacked_frames_are_what_select_action_stacks_in_an_episode():
    """With n_obs_steps = 3 the features are those of the frames the policy's own queue would hold."""
    torch.manual_seed(1)
    config = tiny_config(n_obs_steps=3)
    policy = PointBCPolicy(config).eval()
    preprocessor, _ = make_pre_post_processors(
        config, dataset_stats={OBS_STATE: {"mean": torch.zeros(4), "std": torch.ones(4)}}
    )
    episode = next(expert_episodes(TASK, [VALIDATION.start], observation_spec(config, "allo")))
    features, actions = encode(policy, model_batch(preprocessor, episode.observations))
    assert features[OBS_IMAGE].shape == (len(episode.observations), 256)
    policy.reset()
    online = [
        int(policy.select_action(model_batch(preprocessor, [obs]))[0, 0]) for obs in episode.observations
    ]
    assert online == actions.tolist() and len(set(online)) > 1
    images = torch.arange(4.0)[:, None, None, None]  # frame t holds the value t
    assert stack_history(images, 3)[:, :, 0, 0].tolist() == [[0, 0, 0], [0, 0, 1], [0, 1, 2], [1, 2, 3]]


def run_json(main, argv: list[str], capsys) -> dict:
    assert run_command(main, argv) == 0
    return json.loads(capsys.readouterr().out)


def test_position_probe_reports_r2_of_every_object(checkpoints, tmp_path, capsys):
    out = tmp_path / "probe.json"
    argv = [str(checkpoints["point"]), "--task", TASK, "--episodes", "10", "--out", str(out)]
    result = run_json(position_probe.main, argv + ["--view", "allo"], capsys)
    assert json.loads(out.read_text()) == result and result["episodes"] == 10
    objects = result["r2"][OBS_IMAGE]
    assert set(objects) == {"robot", "goal", "target_0", "distractor_0"}
    for entry in objects.values():
        assert all(np.isfinite(entry[c]) and entry[c] <= 1.0 for c in ("x", "y", "mean"))
        assert entry["mean"] == pytest.approx((entry["x"] + entry["y"]) / 2) and len(entry["alpha"]) == 2
    assert result["frames"] == result["train_frames"] + result["test_frames"]
    assert 0.0 <= result["bc_accuracy"] <= 1.0 and result["seeds"][0] == VALIDATION.start
    assert result["image_size"] == SIZE and result["view"] == "allo"
    assert result["frame_of"] == {OBS_IMAGE: "arena"} and result["r2_arena"] == {}
    ego = run_json(position_probe.main, argv[:-2] + ["--view", "ego"], capsys)
    assert ego["frame_of"] == {OBS_IMAGE: "robot"} and "robot" not in ego["r2"][OBS_IMAGE]
    assert set(ego["r2_arena"][OBS_IMAGE]) == set(objects)


@pytest.mark.parametrize("target", ["target", "robot", "goal", "distractor"])
def test_mine_reports_bits_for_each_object(checkpoints, capsys, target):
    argv = [str(checkpoints["point"]), "--episodes", "5", "--object", target, "--steps", "40"]
    argv += ["--view", "allo"]
    result = run_json(mine.main, argv + ["--batch-size", "64", "--hidden", "32"], capsys)
    assert result["object"] == target and result["camera"] == OBS_IMAGE
    assert np.isfinite(result["bits"]) and result["bits"] == pytest.approx(result["nats"] / np.log(2))
    assert -1.0 < result["bits"] < 10.0 and result["test_pairs"] > 0 and result["frames"] > 0
    assert result["folds"] == 5 and len(result["fold_bits"]) == 5  # every episode tested once


def test_figure4_draws_both_models_on_the_same_frames(checkpoints, tmp_path, capsys):
    out = tmp_path / "fig4.png"
    argv = [str(checkpoints["dropout"]), str(checkpoints["point"]), "--episodes", "2", "--out", str(out)]
    argv += ["--view", "allo"]
    assert run_command(figure4.main, argv) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and str(out) in capsys.readouterr().out
    assert figure4.frame_times(30, 3) == [0, 14, 29] and figure4.frame_times(1, 2) == [0]


@pytest.mark.parametrize(
    "argv,message",
    [
        (["missing_dir"], "has no config.json"),
        (["{ckpt}", "--seeds-from", str(TEST.start)], "lie in the test range"),
        (["{ckpt}", "--seeds-from", "1000"], "LeRobot's default evaluation range"),
        (["{ckpt}", "--task", "MR-T9-v0"], "unknown MatchRegion task"),
        (["{ckpt}", "--episodes", "1"], "`episodes` must be at least 2"),
        (["{ckpt}", "--episodes", "4", "--folds", "5"], "`folds` must be between 2 and `episodes` (4)"),
        (["{ckpt}", "--object", "wall", "--episodes", "2"], "`object` must be one of"),
        (["{ckpt}", "--object", "robot", "--view", "ego", "--episodes", "2"], "shows the robot at one spot"),
    ],
)
def test_bad_input_is_one_clear_line(checkpoints, capsys, argv, message):
    argv = [a.format(ckpt=checkpoints["point"]) for a in argv]
    if "--view" not in argv:
        argv += ["--view", "allo"]  # the checkpoint's camera, so that each case fails on its own fault
    assert run_command(mine.main, argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and err[-1].startswith("error: ")


@pytest.mark.parametrize("command", [position_probe, mine, figure4, heatmaps])
def test_a_one_image_checkpoint_needs_its_camera_named(checkpoints, capsys, command):
    """The checkpoint does not record its camera: a guess would probe an ego model on allo frames."""
    argv = [str(checkpoints["point"])] + ([str(checkpoints["dropout"])] if command is figure4 else [])
    assert run_command(command.main, argv + ["--episodes", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: ") and "does not record its camera: pass --view allo or" in err[-1]


def test_the_commands_run_as_modules(checkpoints, tmp_path):
    out = tmp_path / "probe.json"
    argv = [str(checkpoints["point"]), "--episodes", "3", "--view", "allo", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "point_lerobot.analysis.position_probe", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout) == json.loads(out.read_text())


def test_heatmaps_follow_the_checkpoints_image_size(checkpoints, tmp_path):
    out = heatmap_grid(
        checkpoints["point"], TASK, tmp_path / "heatmaps.png", episodes=1, frames=2, view="allo"
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_probe_and_mine_read_a_checkpoint_written_by_lerobot_train(scripted_run, tmp_path):
    """The real pipeline: lerobot-train writes the checkpoint, the commands run as programs."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    train = subprocess.run(
        [
            str(Path(sys.executable).with_name("lerobot-train")),
            "--policy.type=point_bc",
            "--dataset.repo_id=local/ds",
            f"--dataset.root={scripted_run['root']}",
            "--steps=4",
            "--batch_size=8",
            "--policy.device=cpu",
            "--num_workers=0",
            "--save_freq=4",
            "--policy.point_warmup_steps=1",
            f"--output_dir={tmp_path / 'train'}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert train.returncode == 0, train.stderr[-3000:]
    model = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    for module, extra in [("position_probe", []), ("mine", ["--object", "target", "--steps", "50"])]:
        done = subprocess.run(
            [sys.executable, "-m", f"point_lerobot.analysis.{module}", str(model), "--episodes", "5"]
            + ["--view", "allo", *extra],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr[-3000:]
        result = json.loads(done.stdout)
        assert result["image_size"] == 64 and result["frames"] > 0
        assert ("r2" in result) if module == "position_probe" else np.isfinite(result["bits"])
