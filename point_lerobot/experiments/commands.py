"""Each cell's command lines, exactly as a user would type them: `collect.scripted`, `lerobot-train`
(fresh or resumed) and `lerobot-eval` on held-out seeds, plus the `commands.sh` written beside the
results so that any cell can be rerun by hand. point_bc's cells and LeRobot's own policies (ACT) differ
only in the policy flags and, for the latter, the one-hot action the eval env declares."""

import shlex
import sys
from pathlib import Path

from point_lerobot import seeds
from point_lerobot.experiments import catalog
from point_lerobot.experiments.grid import Cell, Dataset, EvalSetting, flag_value
from point_lerobot.train_flags import fast_train_flags

BIN = Path(sys.executable).parent
REPO_ID_PREFIX = "local/"
POLICY_DEFAULTS = {"act": {"pretrained_backbone_weights": None}}
"""Flags the engine gives LeRobot's own policies unless the grid's overrides say otherwise: ACT's default
downloads ImageNet ResNet weights at start-up, which fails offline, where cells run (HF_HUB_OFFLINE)."""


def collect_command(dataset: Dataset, root: Path, workers: int) -> list[str]:
    env_type = _task(dataset.task).env_type
    cmd = [sys.executable, "-m", "collect.scripted", "--env", env_type, "--task", dataset.task]
    cmd += ["--episodes", str(dataset.demos), "--root", str(root), "--repo-id", REPO_ID_PREFIX + root.name]
    cmd += ["--seed", str(dataset.seed), "--noise", f"{dataset.noise:g}", "--workers", str(workers)]
    cmd += ["--image-size", str(dataset.image_size)]
    cmd += ["--action-encoding", dataset.action_encoding] if dataset.action_encoding != "id" else []
    return cmd + (["--view", dataset.view] if _task(dataset.task).has_view else [])


def train_command(cell: Cell, root: Path, output_dir: Path, device: str) -> list[str]:
    """A fresh `lerobot-train` run; no in-training evaluation (it would play seeds from --seed)."""
    t = cell.train
    cmd = [str(BIN / "lerobot-train"), f"--policy.type={cell.policy}", f"--policy.device={device}"]
    if cell.policy == catalog.POINT_BC:
        cmd += [f"--policy.regularizer={cell.regularizer.name}", f"--policy.n_actions={cell.task.n_actions}"]
        overrides = cell.overrides
    else:
        cmd += ["--policy.push_to_hub=false"]  # LeRobot's policies push to the Hub by default
        overrides = POLICY_DEFAULTS.get(cell.policy, {}) | cell.overrides
    # amp: bf16 where the device runs it natively (train_flags), as fast as this machine trains.
    cmd += fast_train_flags(device) if t.amp else ["--policy.use_amp=false", "--num_workers=0"]
    cmd += [f"--policy.{k}={flag_value(v)}" for k, v in sorted(overrides.items())]
    cmd += [f"--dataset.repo_id={REPO_ID_PREFIX}{root.name}", f"--dataset.root={root}"]
    cmd += [f"--seed={cell.seed}", f"--steps={t.steps}", f"--batch_size={t.batch_size}"]
    cmd += [f"--save_freq={t.save_freq or t.steps}", f"--log_freq={t.log_freq}", "--env_eval_freq=0"]
    return cmd + ["--wandb.enable=false", f"--output_dir={output_dir}"]


def resume_command(output_dir: Path) -> list[str]:
    """Continues a run that was cut off from its last checkpoint (LeRobot restores step, optimizer, RNG)."""
    config = output_dir / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
    return [str(BIN / "lerobot-train"), "--resume=true", f"--config_path={config}"]


def eval_command(
    cell: Cell,
    checkpoint: Path,
    device: str,
    setting: EvalSetting,
    out: Path,
    layouts_file: Path | None = None,
    first_seed: int = seeds.TEST.start,
) -> list[str]:
    """`lerobot-eval` of one setting. Test layouts are seeds.TEST (episode i plays first_seed + i); the
    training-layout setting keeps LeRobot's seed 1000 + i, which `--env.layout_seeds` maps to the
    dataset's i-th layout."""
    task, d = cell.task, cell.dataset
    cmd = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", f"--policy.device={device}"]
    cmd += ["--policy.use_amp=false"]  # the fp32 weights scored in fp32, whatever precision trained them
    cmd += [f"--env.type={task.env_type}", f"--env.task={d.task}", f"--env.image_size={d.image_size}"]
    cmd += [f"--env.view={d.view}"] if task.has_view else []
    # LeRobot's eval sizes the policy's action output from the env's features: one-hot for ACT.
    cmd += ["--env.action_encoding=onehot"] if cell.policy != catalog.POINT_BC else []
    cmd += [f"--env.n_distractors={setting.n_distractors}"] if setting.n_distractors is not None else []
    cmd += [f"--env.episode_log={out / 'episodes.jsonl'}"]
    if layouts_file is not None:
        cmd += [f"--env.layout_seeds={layouts_file}", f"--seed={seeds.LEROBOT_EVAL_SEED}"]
    else:
        cmd += [f"--seed={first_seed}"]
    cmd += [f"--eval.n_episodes={setting.episodes}", f"--eval.batch_size={cell.eval.batch_size}"]
    return cmd + ["--eval.use_async_envs=false", f"--output_dir={out / 'lerobot'}"]


def shell_script(env: dict[str, str], lines: list[str | list[str]]) -> str:
    """A bash script of commented command lines; a str is a comment, a list a command."""
    text = [
        "#!/usr/bin/env bash",
        "# Written by point_lerobot.experiments; rerun this cell by hand with:",
        "set -e",
    ]
    text += [f"export {k}={shlex.quote(v)}" for k, v in env.items()]
    for line in lines:
        text.append(f"# {line}" if isinstance(line, str) else shlex.join(line))
    return "\n".join(text) + "\n"


def _task(name: str) -> catalog.TaskInfo:
    return catalog.tasks()[name]
