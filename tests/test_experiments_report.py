"""`report`: the intervals on a results file whose answer is known, the paper's column, and the figures
for the distractor and data-size axes."""

import json

import pytest
from experiments_helpers import experiments

from point_lerobot.experiments.report import PAPER_TABLE1, write_report
from point_lerobot.experiments.stats import t_interval, wilson


def row(**fields) -> dict:
    base = {
        "grid": "g", "cell": "c", "task": "MR-T1-v0", "regularizer": "none", "label": "none", "overrides": {},
        "seed": 0, "demos": 50, "noise": 0.1, "data_seed": 100000, "view": "allo", "image_size": 64,
        "steps": 10, "batch_size": 8, "amp": False, "setting": "test", "layouts": "test", "n_distractors": 0,
        "n_episodes": 100, "successes": 0, "success": 0.0, "mean_score": 0.0, "mean_progress": 0.0,
        "train_acc": 0.9, "disc_acc": None, "checkpoint": "last", "checkpoint_step": 10, "train_s": 1.0,
        "eval_s": 1.0, "device": "cpu", "device_name": "cpu: test",
    }  # fmt: skip
    return base | fields


def write(tmp_path, rows):
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_interval_math():
    seeds = t_interval([0.2, 0.4, 0.6])
    assert seeds.mean == pytest.approx(0.4) and seeds.half_width == pytest.approx(4.302653 * 0.2 / 3**0.5)
    assert t_interval([0.3]) is None
    pooled = wilson(0.4, 300)  # 120 of 300
    assert (pooled.low, pooled.high) == pytest.approx((0.3462, 0.4564), abs=1e-4)
    assert wilson(0.0, 20).low == 0.0 and wilson(0.0, 20).high == pytest.approx(0.1611, abs=1e-4)


def test_table_md_has_the_intervals_and_the_paper_column(tmp_path):
    rows = []
    for seed, score in enumerate([0.2, 0.4, 0.6]):
        for reg in ("none", "point"):
            cell = f"{reg}_s{seed}"
            rows.append(
                row(cell=cell, seed=seed, regularizer=reg, label=reg, mean_score=score, success=score)
            )
            rows.append(row(cell=cell, seed=seed, regularizer=reg, label=reg, setting="training",
                            layouts="training", n_episodes=50, mean_score=0.5, success=0.5))  # fmt: skip
    write(tmp_path, rows)
    paths = write_report(tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert [p.name for p in paths] == ["table.md", "table.png"]
    assert "| task | demos | Vanilla | POINT |" in table
    paper = PAPER_TABLE1["MR-T1-v0"]["none"]
    assert f"| MR-T1-v0 | 50 | 0.40 +- 0.50 [0.35, 0.46]; *paper {paper:.2f}* |" in table
    assert "*paper 0.63*" in table
    training = table.split("## training")[1].split("##")[0]
    assert "paper" not in training  # the paper's numbers are for held-out layouts only
    assert (tmp_path / "table.png").stat().st_size > 10_000


def test_distractor_and_data_size_figures(tmp_path):
    rows = []
    for k in range(4):  # trained with 1 distractor: `test` is that count, `test_d{k}` the others
        setting = {"setting": "test" if k == 1 else f"test_d{k}", "n_distractors": k}
        rows.append(row(cell="a", task="MR-T1D-v0", mean_score=0.5 - k / 10, **setting))
    for demos in (25, 50, 75, 100):
        rows.append(row(cell=f"n{demos}", demos=demos, mean_score=demos / 200))
    write(tmp_path, rows)
    names = [p.name for p in write_report(tmp_path)]
    assert names == ["table.md", "table.png", "distractors.png", "data_size.png"]


def test_discriminator_curves_are_drawn_for_the_cells_that_have_them(tmp_path):
    curve = [[1100, 0.56], [1200, 0.6]]
    rows = [row(cell="none"), row(cell="p0", regularizer="point", label="point", disc_acc_curve=curve)]
    rows.append(row(cell="p0", setting="training", layouts="training", regularizer="point", label="point",
                    disc_acc_curve=curve))  # fmt: skip
    rows.append(row(grid="control", cell="p0_lambda0", regularizer="point", label="point-point_lambda=0.0",
                    disc_acc_curve=curve))  # fmt: skip
    write(tmp_path, rows)
    assert [p.name for p in write_report(tmp_path)][-1] == "disc_acc.png"
    assert (tmp_path / "disc_acc.png").stat().st_size > 5_000
    # one folder may hold two grids' lines (lambda 1 from one grid, its lambda 0 control from another)
    assert (tmp_path / "table.md").read_text().startswith("# Grid 'g + control': results")


def test_diagnostics_are_averaged_over_seeds_for_each_checkpoint_kind(tmp_path):
    write(tmp_path, [row()])
    diag = {"task": "MR-T1-v0", "view": "ego", "label": "point", "episodes": 100, "bc_accuracy": 0.7}
    lines = [diag | {"seed": 0, "checkpoints": ["chosen", "last"], "r2": {"goal": 0.6}, "mine_bits": 2.0},
             diag | {"seed": 1, "checkpoints": ["chosen"], "r2": {"goal": 0.8}, "mine_bits": 3.0},
             diag | {"seed": 1, "checkpoints": ["last"], "r2": {"goal": 0.2}, "mine_bits": 1.0}]  # fmt: skip
    (tmp_path / "diagnostics.jsonl").write_text("".join(json.dumps(d) + "\n" for d in lines))
    write_report(tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "| MR-T1-v0 | ego | point | chosen | 0,1 | 0.70 | 2.50 | 0.700 |" in table
    assert "| MR-T1-v0 | ego | point | last | 0,1 | 0.40 | 1.50 | 0.700 |" in table


def test_score_against_position_is_drawn_from_the_chosen_checkpoints(tmp_path):
    rows = [row(cell=f"c{i}", seed=i, mean_score=0.2 * i) for i in range(3)]
    write(tmp_path, rows)
    diag = {"task": "MR-T1-v0", "view": "allo", "label": "none", "episodes": 100, "bc_accuracy": 0.7,
            "mine_bits": 1.0}  # fmt: skip
    lines = [diag | {"cell": "c0", "seed": 0, "checkpoints": ["last"], "r2": {"target_0": 0.1}}]
    (tmp_path / "diagnostics.jsonl").write_text("".join(json.dumps(d) + "\n" for d in lines))
    assert "position.png" not in [p.name for p in write_report(tmp_path)]  # no chosen checkpoint diagnosed
    lines += [diag | {"cell": f"c{i}", "seed": i, "checkpoints": ["chosen"], "r2": {"target_0": 0.1 * i}}
              for i in range(3)]  # fmt: skip
    (tmp_path / "diagnostics.jsonl").write_text("".join(json.dumps(d) + "\n" for d in lines))
    assert [p.name for p in write_report(tmp_path)][-1] == "position.png"
    assert (tmp_path / "position.png").stat().st_size > 5_000


def test_report_via_the_command_line(tmp_path):
    empty = experiments("report", tmp_path, timeout=120)
    assert empty.returncode == 2 and empty.stderr.startswith("error: ") and "no results yet" in empty.stderr
    write(tmp_path, [row()])
    done = experiments("report", tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"wrote {tmp_path / 'table.md'}" in done.stdout


def test_validation_scores_are_reported_per_step_and_views_get_their_own_rows(tmp_path):
    curve = {"10": {"mean_score": 0.2, "success": 0.2, "n_episodes": 50}}
    curve |= {"20": {"mean_score": 0.4, "success": 0.4, "n_episodes": 50}}
    rows = [
        row(cell=f"{view}_s{seed}", seed=seed, view=view, mean_score=score, checkpoint="best-val",
            checkpoint_step=20, validation=curve)
        for seed in (0, 1) for view, score in (("allo", 0.1), ("ego", 0.7))
    ]  # fmt: skip
    write(tmp_path, rows)
    write_report(tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "| MR-T1-v0 (allo) | 50 | 0.10" in table and "| MR-T1-v0 (ego) | 50 | 0.70" in table
    assert "| MR-T1-v0 | 50 | ego | none | 0,1 | 0.40 | 10: 0.20, 20: 0.40 |" in table

    # an extra evaluation that only seed 0 has so far (more distractors) leaves every seed's curve counted
    extra = dict(rows[1], setting="test_d2", n_distractors=2)
    write(tmp_path, [*rows, extra])
    write_report(tmp_path)
    assert "| MR-T1-v0 | 50 | ego | none | 0,1 | 0.40 |" in (tmp_path / "table.md").read_text()


def test_every_group_lists_the_chosen_steps_in_the_seeds_order(tmp_path):
    write(tmp_path, [row(cell="s1", seed=1, checkpoint_step=30), row(cell="s0", seed=0, checkpoint_step=10)])
    write_report(tmp_path)
    assert "| 0,1 | 200 | 0.00 | 0.00 | 0.00 | 0.900 | - | 10,30 |" in (tmp_path / "table.md").read_text()


def test_lerobot_policies_get_their_own_column(tmp_path):
    rows = [row(cell="none"), row(cell="point", regularizer="point", label="point", mean_score=0.5)]
    act = {"policy": "act", "regularizer": None, "train_acc": None}
    rows += [row(cell="act", label="act", mean_score=0.25, **act)]
    rows += [row(cell="act8", label="act-chunk_size=8", mean_score=0.75, **act)]
    write(tmp_path, rows)
    write_report(tmp_path)
    table = (tmp_path / "table.md").read_text()
    assert "| task | demos | Vanilla | POINT | ACT | ACT (act-chunk_size=8) |" in table
    assert "| 0.25 [0.18, 0.34] | 0.75 [0.66, 0.82] |" in table  # no paper number beside ACT's
    assert "| MR-T1-v0 | 50 | allo | ACT | test | 0 | 100 | 0.00 | 0.25 | 0.00 | - | - |" in table
    assert (tmp_path / "table.png").is_file()


def test_paired_differences_are_taken_seed_by_seed_and_pooled_over_tasks(tmp_path):
    scores = {  # (task, regularizer): the three seeds' test scores
        ("MR-T1-v0", "none"): [0.5, 0.6, 0.7], ("MR-T1-v0", "point"): [0.6, 0.6, 0.9],
        ("MR-T1-v0", "crop"): [0.7, 0.8, 0.9], ("MR-T1D-v0", "none"): [0.4, 0.5, 0.6],
        ("MR-T1D-v0", "point"): [0.5, 0.5, 0.6],
    }  # fmt: skip
    rows = [
        row(cell=f"{task}_{reg}_s{seed}", task=task, regularizer=reg, label=reg, seed=seed, mean_score=score)
        for (task, reg), seed_scores in scores.items()
        for seed, score in enumerate(seed_scores)
    ]
    variant = "point-point_loss=minimax"
    on_t1 = {"task": "MR-T1-v0", "regularizer": "point", "label": variant}
    rows += [row(cell=f"{variant}{s}", seed=s, mean_score=v, **on_t1) for s, v in enumerate([0.7, 0.6, 0.8])]
    rows.append(row(cell="MR-T1-v0_none_s0", setting="training", layouts="training", mean_score=1.0))
    write(tmp_path, rows)
    write_report(tmp_path)
    paired = (tmp_path / "table.md").read_text().split("## paired")[1].split("\n## ")[0]
    half = 4.302653 * 0.1 / 3**0.5  # t(0.975, 2) * sd(+0.1, 0.0, +0.2) / sqrt(3)
    assert (
        f"| MR-T1-v0 (allo, 50 demos) | test | POINT - Vanilla | 0,1,2 | +0.100, +0.000, +0.200 | +0.100 "
        f"({0.1 - half:+.3f} to {0.1 + half:+.3f}) |" in paired
    )
    assert "| MR-T1-v0 (allo, 50 demos) | test | POINT - Crop | 0,1,2 | -0.100, -0.200, +0.000 |" in paired
    pooled = "| all | test | POINT - Vanilla | 6 pairs, 2 tasks |"
    assert f"{pooled} +0.100, +0.000, +0.200, +0.100, +0.000, +0.000 | +0.067 (" in paired
    assert "Crop - Vanilla | 0,1,2 |" in paired and "| all | test | Crop" not in paired  # one task only
    assert "| training |" not in paired  # the training layouts are no held-out comparison
    minimax = f"| MR-T1-v0 (allo, 50 demos) | test | POINT ({variant}) - "
    assert f"{minimax}POINT | 0,1,2 | +0.100, +0.000, -0.100 |" in paired  # against the paper's settings
    assert f"{minimax}Vanilla | 0,1,2 | +0.200, +0.000, +0.100 |" in paired
    assert "| test | POINT - POINT (" not in paired  # the paper's POINT is the reference, not a variant


def test_training_time_is_the_mean_of_runs_that_were_not_cut_off(tmp_path):
    # a resumed cell's train_s is only the part after its resume: averaging it in would halve the figure
    write(tmp_path, [row(cell="s0", seed=0, train_s=3000.0, train_resumed=False),
                     row(cell="s1", seed=1, train_s=100.0, train_resumed=True)])  # fmt: skip
    write_report(tmp_path)
    every = (tmp_path / "table.md").read_text().split("## Every group")[1]
    assert "| train s (uncut runs) |" in every
    assert "| 10,10 | 3000 |" in every
