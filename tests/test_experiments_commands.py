"""Each cell's command lines are the user's own commands with the grid's settings, evaluation plays only
held-out test seeds, and the training log's accuracies are read from LeRobot's log lines."""

import json
import subprocess
from pathlib import Path

from experiments_helpers import write_grid

from point_lerobot import seeds
from point_lerobot.experiments import commands
from point_lerobot.experiments.cell import CellRun
from point_lerobot.experiments.grid import EvalSetting, load
from point_lerobot.experiments.results import disc_acc_curve, training_accuracies
from point_lerobot.train_flags import fast_train_flags

LOG = """\
INFO 2026-12-15 21:12:37 ot_train.py:641 step:5 smpl:80 ep:2 epch:0.58 loss:2.733 grdn:2.045 lr:3.0e-04 \
updt_s:0.092 data_s:0.016 smp/s:148 bc_loss:2.733 acc:0.200 reg_loss:0.000
INFO 2026-12-15 21:12:37 ot_train.py:641 step:10 smpl:160 ep:5 epch:1.16 loss:1.675 grdn:4.495 lr:3.0e-04 \
updt_s:0.077 data_s:0.009 smp/s:186 bc_loss:2.360 acc:0.400 reg_loss:-0.686 disc_loss:1.386 disc_acc:0.508
INFO 2026-12-15 21:12:37 ot_train.py:687 Checkpoint policy after step 10
INFO 2026-12-15 21:12:38 ot_train.py:641 step:15 smpl:240 ep:7 epch:1.74 loss:1.511 grdn:4.573 lr:3.0e-04 \
updt_s:0.082 data_s:0.011 smp/s:173 bc_loss:2.204 acc:0.600 reg_loss:-0.693 disc_loss:1.387 disc_acc:0.600
INFO 2026-12-15 21:12:38 ot_train.py:641 step:20 smpl:320 ep:9 epch:2.32 loss:1.435 grdn:4.459 lr:3.0e-04 \
updt_s:0.075 data_s:0.010 smp/s:188 bc_loss:2.128 acc:0.800 reg_loss:-0.693 disc_loss:1.387 disc_acc:0.700
"""


def test_training_accuracies_average_the_last_log_lines():
    acc, disc = training_accuracies(LOG)
    assert acc == 0.6  # (0.4 + 0.6 + 0.8) / 3: the last three lines, disc_acc not mistaken for acc
    assert disc == 0.6027  # (0.508 + 0.6 + 0.7) / 3
    assert training_accuracies(LOG.replace("disc_acc", "x")) == (0.6, None)


def test_disc_acc_curve_puts_each_line_at_its_step_across_a_resume():
    def run(total: int, accs: list[float]) -> str:
        start = "INFO 2026-12-16 02:28:58 ot_train.py:598 Start offline training on a fixed dataset\n"
        bar = "Training:  28%|##8       | {n}/{total} [16:33<44:21,  1.09step/s]"
        line = "INFO 2026-12-16 02:45:31 ot_train.py:641 step:1K smpl:70K acc:0.768 disc_acc:{acc}\n"
        return start + "".join(bar.format(n=n, total=total) + line.format(acc=a) for n, a in enumerate(accs))

    # 4000 steps logged every 1000; cut off after step 3000 with its last checkpoint at 2000, resumed
    log = run(4000, [0.5, 0.6, 0.7]) + "Resuming data order at epoch 3\n" + run(2000, [0.65, 0.75])
    assert disc_acc_curve(log, 4000, 1000) == [[1000, 0.5], [2000, 0.6], [3000, 0.65], [4000, 0.75]]
    assert disc_acc_curve(log.replace("disc_acc", "x"), 4000, 1000) is None


def test_point_chooses_only_among_checkpoints_saved_after_its_warm_up(tmp_path):
    """Before its warm-up ends a POINT cell is plain BC, weight for weight its vanilla twin: a choice that
    took such a checkpoint would report vanilla BC as POINT."""
    cells = {c.regularizer.tag: c for c in load("cpu-small").cells}
    none, point = CellRun(tmp_path, cells["none"], 1), CellRun(tmp_path, cells["point"], 1)
    assert point.cell.overrides["point_warmup_steps"] == 1000
    steps = [1000, 2000, 3000, 4000]
    assert none.eligible_steps(steps) == steps and point.eligible_steps(steps) == [2000, 3000, 4000]
    assert point.eligible_steps([500, 1000]) == [1000]  # none after the warm-up: the last one
    cell = point.train_dir / "checkpoints"
    for step in steps:
        (cell / f"{step:06d}" / "pretrained_model").mkdir(parents=True)
    values = [0.9, 0.5, 0.7, 0.6]
    scores = {str(s): {"mean_score": v, "mean_progress": v} for s, v in zip(steps, values, strict=True)}
    (point.dir / "checkpoint.json").write_text(json.dumps({"step": 1000, "validation": scores}))
    assert point.choose_checkpoint("cpu")[0] == 3000  # the stored scores, re-chosen by the rule
    assert json.loads((point.dir / "checkpoint.json").read_text())["eligible"] == [2000, 3000, 4000]


def test_train_command_has_the_grid_settings_and_no_in_training_eval(tmp_path):
    cell = load("smoke").cells[1]
    cmd = commands.train_command(cell, tmp_path / "data", tmp_path / "train", "cpu")
    assert Path(cmd[0]).name == "lerobot-train"
    for flag in [
        "--policy.type=point_bc", "--policy.device=cpu", "--policy.regularizer=point",
        "--policy.n_actions=18", "--policy.point_warmup_steps=10", "--seed=0", "--steps=20",
        "--batch_size=16", "--save_freq=10",
        "--env_eval_freq=0", "--num_workers=0", f"--output_dir={tmp_path / 'train'}",
    ]:  # fmt: skip
        assert flag in cmd, flag
    assert not any(c.startswith("--env.") for c in cmd)
    assert fast_train_flags("cpu")[0] in cmd  # amp on by default: bf16 where this CPU has it natively


def test_amp_false_trains_in_fp32(tmp_path):
    grid = write_grid(
        tmp_path / "g.toml",
        'tasks = ["MR-T1-v0"]\nregularizers = ["none"]\nseeds = [0]\n[train]\namp = false\n',
    )
    cmd = commands.train_command(load(grid).cells[0], tmp_path, tmp_path / "t", "cuda")
    assert "--policy.use_amp=false" in cmd and "--num_workers=0" in cmd


def test_amp_is_on_by_default_and_overrides_reach_the_policy(tmp_path):
    grid = write_grid(
        tmp_path / "g.toml",
        'tasks = ["PickPlace-v0"]\nregularizers = [{ name = "point", overrides = {'
        ' point_cameras = ["workspace"], point_cache_maps = false } }]\nseeds = [3]\n',
    )
    cell = load(grid).cells[0]
    cmd = commands.train_command(cell, tmp_path, tmp_path / "t", "cuda")
    assert {"--policy.use_amp=true", "--policy.n_actions=8", "--policy.point_cameras=[workspace]"} <= set(cmd)
    assert "--policy.point_cache_maps=false" in cmd and "--policy.device=cuda" in cmd
    collect = commands.collect_command(cell.dataset, tmp_path / "d", 2)
    assert collect[collect.index("--env") + 1] == "point_arm" and "--view" not in collect


def test_eval_commands_play_held_out_seeds(tmp_path):
    cell = load("distractors").cells[0]
    test = commands.eval_command(cell, tmp_path / "ckpt", "cpu", cell.evals[2], tmp_path / "e")
    assert f"--seed={seeds.TEST.start}" in test and "--env.n_distractors=2" in test
    assert "--eval.n_episodes=200" in test and "--env.task=MR-T1D-v0" in test
    assert "--policy.use_amp=false" in test  # scored in fp32 whatever trained it
    assert not any(c.startswith("--env.layout_seeds") for c in test)
    training = EvalSetting("training", "training", 50)
    layouts = commands.eval_command(
        cell, tmp_path / "ckpt", "cpu", training, tmp_path / "e", tmp_path / "s.json"
    )
    assert f"--env.layout_seeds={tmp_path / 's.json'}" in layouts and "--seed=1000" in layouts


def test_commands_sh_is_valid_bash(tmp_path):
    cell = load("smoke").cells[0]
    lines = ["training", commands.train_command(cell, tmp_path / "data dir", tmp_path / "train", "cpu")]
    script = tmp_path / "commands.sh"
    script.write_text(commands.shell_script({"OMP_NUM_THREADS": "1"}, lines))
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0
    assert "export OMP_NUM_THREADS=1" in script.read_text() and "'--dataset.root=" in script.read_text()


def test_act_cells_train_and_evaluate_with_their_own_flags(tmp_path):
    none, point, act = load("act-vs-point").cells
    train = commands.train_command(act, tmp_path / "data", tmp_path / "train", "cpu")
    for flag in [
        "--policy.type=act", "--policy.device=cpu", "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null", "--policy.chunk_size=8", "--policy.n_action_steps=8",
        "--seed=0", "--steps=4000", "--batch_size=64", "--save_freq=1000", "--env_eval_freq=0",
        f"--dataset.root={tmp_path / 'data'}", f"--output_dir={tmp_path / 'train'}",
    ]:  # fmt: skip
        assert flag in train, flag
    assert fast_train_flags("cpu")[0] in train  # ACT has use_amp too
    for point_bc_only in ("--policy.regularizer", "--policy.n_actions", "--policy.point_", "--policy.frame"):
        assert not any(c.startswith(point_bc_only) for c in train), point_bc_only
    assert not any(c.startswith("--policy.target_update_period") for c in train)  # [train]'s, point_bc's

    test = commands.eval_command(act, tmp_path / "ckpt", "cpu", act.evals[0], tmp_path / "e")
    assert "--env.action_encoding=onehot" in test and f"--seed={seeds.TEST.start}" in test
    assert "--env.view=ego" in test and "--eval.n_episodes=200" in test
    for cell in (none, point):
        cmd = commands.train_command(cell, tmp_path / "data", tmp_path / "train", "cpu")
        assert "--policy.type=point_bc" in cmd and "--policy.n_actions=18" in cmd
        assert "--policy.point_warmup_steps=1000" in cmd and "--policy.push_to_hub=false" not in cmd
        played = commands.eval_command(cell, tmp_path / "ckpt", "cpu", cell.evals[0], tmp_path / "e")
        assert not any(c.startswith("--env.action_encoding") for c in played)


def test_only_a_grid_with_lerobot_policies_collects_one_hot_actions(tmp_path):
    onehot = commands.collect_command(load("act-vs-point").datasets[0], tmp_path / "d", 2)
    assert onehot[onehot.index("--action-encoding") + 1] == "onehot"
    assert onehot[onehot.index("--view") + 1] == "ego" and onehot[onehot.index("--episodes") + 1] == "200"
    assert "--action-encoding" not in commands.collect_command(load("smoke").datasets[0], tmp_path / "d", 2)
