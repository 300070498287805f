"""Grid files: every bad field gets one line naming it and exit code 2 before anything runs; the shipped
grids expand into the cells the issue names, with stable ids."""

from dataclasses import fields
from pathlib import Path

import pytest
from experiments_helpers import experiments, write_grid

from point_lerobot.experiments import catalog
from point_lerobot.experiments.grid import GridError, load, shipped_grids

GOOD = """
tasks = ["MR-T1-v0"]
regularizers = ["none", "point"]
seeds = [0]
[train]
steps = 10
"""

BAD = {
    "unknown regularizer": (
        GOOD.replace('"point"]', '"pointt"]'),
        "bad.toml: [regularizers[1]] name: unknown regularizer 'pointt'; did you mean 'point'?",
    ),
    "unknown field": (
        GOOD.replace("steps = 10", "stpes = 10"),
        "bad.toml: [train] stpes: unknown field; did you mean 'steps'?",
    ),
    "unknown task": (GOOD.replace("MR-T1-v0", "MR-T9-v0"), "bad.toml: tasks: unknown task 'MR-T9-v0'"),
    "zero seeds": (GOOD.replace("seeds = [0]", "seeds = []"), "bad.toml: seeds: must be a training seed"),
    "bad type": (GOOD.replace("steps = 10", 'steps = "many"'), "bad.toml: [train] steps: must be an integer"),
    "unknown override": (
        GOOD.replace('"point"]', '{ name = "point", overrides = { point_lamda = 1.0 } }]'),
        "bad.toml: [regularizers[1]] overrides.point_lamda: unknown point_bc field; "
        "did you mean 'point_lambda'?",
    ),
    "override type": (
        GOOD.replace('"point"]', '{ name = "point", overrides = { point_lambda = "big" } }]'),
        "bad.toml: [regularizers[1]] overrides.point_lambda: must be of type float",
    ),
    "unknown top-level field": (
        GOOD + "\n[evaluation]\nepisodes = 5\n",
        "bad.toml: evaluation: unknown field",
    ),
    "bad distractors": (GOOD + "\n[eval]\ndistractors = [7]\n", "bad.toml: [eval] distractors: must list"),
    "distractors of a task not trained": (
        GOOD + '\n[eval]\ndistractors = { "MR-T2-v0" = [0, 1] }\n',
        "bad.toml: [eval] distractors.MR-T2-v0: names a task the grid does not train (MR-T1-v0)",
    ),
    "best-val without checkpoints": (
        GOOD.replace("steps = 10", 'steps = 10\ncheckpoint = "best-val"'),
        "bad.toml: [train] save_freq: must be in [1, steps)",
    ),
    "unknown policy": (
        GOOD.replace("seeds = [0]", 'policies = ["actt"]\nseeds = [0]'),
        "bad.toml: [policies[0]] name: unknown policy 'actt'; did you mean 'act'? (known: act; point_bc's "
        "cells are its `regularizers`)",
    ),
    "a point_bc field on ACT": (
        GOOD.replace(
            "seeds = [0]", 'policies = [{ name = "act", overrides = { point_lambda = 1.0 } }]\nseeds = [0]'
        ),
        "bad.toml: [policies[0]] overrides.point_lambda: unknown act field",
    ),
    "an ACT field of the wrong type": (
        GOOD.replace(
            "seeds = [0]", 'policies = [{ name = "act", overrides = { chunk_size = "8" } }]\nseeds = [0]'
        ),
        "bad.toml: [policies[0]] overrides.chunk_size: must be of type int; got '8'",
    ),
    "more action steps than ACT's chunk": (
        GOOD.replace(
            "seeds = [0]", 'policies = [{ name = "act", overrides = { chunk_size = 8 } }]\nseeds = [0]'
        ),
        "bad.toml: [policies[0]] overrides.n_action_steps: must be at most ACT's chunk_size (8); got 100",
    ),
    "stacked frames for every cell, ACT included": (
        GOOD.replace("seeds = [0]", 'policies = ["act"]\nseeds = [0]') + "overrides = { n_obs_steps = 4 }\n",
        "bad.toml: [train] overrides.n_obs_steps: ACT handles one observation step only (ACTConfig refuses "
        "others); got 4; a [train] override applies to every policy with the field: set it per regularizer",
    ),
    "a [train] field no policy of the grid has": (
        GOOD.replace("seeds = [0]", 'policies = ["act"]\nseeds = [0]')
        + "overrides = { point_lamda = 1.0 }\n",
        "bad.toml: [train] overrides.point_lamda: unknown point_bc or act field; did you mean "
        "'point_lambda'?",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_grid_gets_one_line_naming_the_field_and_exit_2(tmp_path, case):
    text, message = BAD[case]
    out = tmp_path / "out"
    done = experiments("run", write_grid(tmp_path / "bad.toml", text), "--out", out, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"error: {message}"), lines[0]
    assert not out.exists()  # nothing ran


def test_a_missing_grid_names_the_shipped_ones(tmp_path):
    with pytest.raises(GridError, match="no shipped grid of that name .*smoke"):
        load("smok")


def test_shipped_grids_expand_into_the_cells_of_the_issue():
    shipped = ["act-vs-point", "cpu-small", "cpu-small-allo", "data-size", "distractors", "fidelity"]
    shipped += ["levers", "point-control", "smoke", "table1"]
    assert shipped_grids() == shipped
    counts = {name: len(load(name).cells) for name in shipped_grids()}
    assert counts == {
        "smoke": 2, "cpu-small": 30, "cpu-small-allo": 18, "table1": 120, "distractors": 9,
        "data-size": 36, "fidelity": 8, "levers": 33, "act-vs-point": 3, "point-control": 6,
    }  # fmt: skip
    act = load("act-vs-point")
    assert [(c.policy, c.regularizer.tag) for c in act.cells] == [
        ("point_bc", "none"), ("point_bc", "point"), ("act", "act")
    ]  # fmt: skip
    assert [(s.name, s.episodes) for s in act.cells[2].evals] == [("test", 200), ("training", 50)]
    table1 = load("table1")
    demos = {d.task: d.demos for d in table1.datasets}
    assert demos == {"MR-T1-v0": 50, "MR-T1D-v0": 100, "MR-T2-v0": 100, "MR-T2D-v0": 100, "MR-T3-v0": 100}
    assert {c.regularizer.name for c in table1.cells} == set(catalog.regularizers())
    distractors = load("distractors").cells[0]  # trained with 1 distractor: `test` is that count
    evals = [(s.name, s.n_distractors) for s in distractors.evals]
    assert evals == [("test", None), ("test_d0", 0), ("test_d2", 2), ("test_d3", 3)]
    control = load("point-control")  # the study's MR-T1D demos, layout for layout
    assert control.datasets[0] == next(d for d in load("cpu-small").datasets if d.task == "MR-T1D-v0")
    study = {c.dataset.task: [s.name for s in c.evals] for c in load("cpu-small").cells}
    assert study == {  # Figure 5 on the study's own MR-T1D cells
        "MR-T1-v0": ["test", "training"], "MR-T1D-v0": ["test", "test_d0", "test_d2", "test_d3", "training"]
    }  # fmt: skip
    assert sorted({c.dataset.demos for c in load("data-size").cells}) == [25, 50, 75, 100]
    assert len({c.dataset.seed for c in load("data-size").cells}) == 1  # nested: prefixes of one stream


def test_cell_ids_are_stable_and_unique():
    first, again = load("smoke"), load("smoke")
    assert (
        [c.id for c in first.cells]
        == [c.id for c in again.cells]
        == [
            "MR-T1-v0_n4_dart0.1_allo64_none_s0",
            "MR-T1-v0_n4_dart0.1_allo64_point_s0",
        ]
    )
    ids = [c.id for c in load("table1").cells]
    assert len(set(ids)) == len(ids)
    assert len(load("smoke").datasets) == 1  # both regularizers share one dataset


def test_a_lambda_sweep_is_a_grid(tmp_path):
    path = write_grid(
        tmp_path / "sweep.toml",
        GOOD.replace('"point"]', '{ name = "point", sweep = { point_lambda = [0.1, 1.0, 10.0] } }]'),
    )
    cells = load(path).cells
    assert [c.regularizer.tag for c in cells] == [
        "none", "point-point_lambda=0.1", "point-point_lambda=1.0", "point-point_lambda=10.0"
    ]  # fmt: skip
    assert cells[1].overrides == {"point_lambda": 0.1}


def test_a_grid_may_stack_frames_with_the_base_class_n_obs_steps(tmp_path):
    """`n_obs_steps` is LeRobot's `PreTrainedConfig` field, not declared in PointBCConfig's source."""
    path = write_grid(
        tmp_path / "stack.toml",
        GOOD.replace('"point"]', '{ name = "point", overrides = { n_obs_steps = 4 } }]'),
    )
    cells = load(path).cells
    assert cells[0].overrides == {} and cells[1].overrides == {"n_obs_steps": 4}
    bad = write_grid(
        tmp_path / "bad.toml",
        GOOD.replace('"point"]', '{ name = "point", overrides = { n_obs_steps = 2.5 } }]'),
    )
    with pytest.raises(GridError, match="overrides.n_obs_steps: must be of type int"):
        load(bad)


def test_two_identical_entries_are_refused(tmp_path):
    path = write_grid(tmp_path / "twice.toml", GOOD.replace('"point"]', '"point", "point"]'))
    with pytest.raises(
        GridError, match="regularizers: two entries give the same cell .*; give each a `label`"
    ):
        load(path)


def test_the_catalog_reads_the_policy_without_importing_it():
    """point_lerobot may not import the policy package; the names it reads from its source must match."""
    from lerobot_policy_point_bc.configuration_point_bc import PointBCConfig
    from lerobot_policy_point_bc.regularizers import REGULARIZERS

    assert catalog.regularizers() == tuple(REGULARIZERS)
    own = {f.name for f in fields(PointBCConfig)}
    assert set(catalog.policy_fields()) <= own
    assert {"point_lambda", "dropout_p", "target_update_period"} <= set(catalog.policy_fields())


def test_act_cells_share_one_one_hot_dataset_and_get_only_their_own_overrides():
    grid = load("act-vs-point")
    assert len(grid.datasets) == 1 and all(c.dataset == grid.datasets[0] for c in grid.cells)
    dataset = grid.datasets[0]
    assert dataset.action_encoding == "onehot" and dataset.key.endswith("_onehot")
    assert (dataset.task, dataset.demos, dataset.view, dataset.noise) == ("MR-T1-v0", 200, "ego", 0.1)
    none, point, act = grid.cells
    assert act.id == "MR-T1-v0_n200_dart0.1_ego64_act_s0"
    assert point.overrides == {"point_warmup_steps": 1000, "target_update_period": 500}
    assert act.overrides == {"chunk_size": 8, "n_action_steps": 8}  # [train]'s point_bc fields left out
    assert (act.train.checkpoint, act.eval.validation_episodes) == ("best-val", 100)
    # A grid of point_bc alone keeps its id datasets and their keys.
    assert load("cpu-small").datasets[0].action_encoding == "id"
    assert load("cpu-small").datasets[0].key == "MR-T1-v0_n200_dart0.1_ego64_seed100000"


def test_a_train_override_reaches_every_policy_that_has_the_field(tmp_path):
    path = write_grid(
        tmp_path / "lr.toml",
        GOOD.replace("seeds = [0]", 'policies = ["act"]\nseeds = [0]')
        + "overrides = { optimizer_lr = 3e-4 }\n",
    )
    assert [c.overrides for c in load(path).cells] == [{"optimizer_lr": 3e-4}] * 3
    only_act = write_grid(tmp_path / "act.toml", 'tasks = ["MR-T1-v0"]\npolicies = ["act"]\nseeds = [0]\n')
    assert [c.id for c in load(only_act).cells] == ["MR-T1-v0_n100_dart0.1_allo64_act_s0"]


def test_the_catalog_reads_act_without_importing_it():
    from dataclasses import MISSING

    from lerobot.policies.act.configuration_act import ACTConfig

    own = {f.name: f for f in fields(ACTConfig)}
    assert set(catalog.policy_fields("act")) <= set(own)
    assert {"chunk_size", "n_action_steps", "dim_model", "n_obs_steps"} <= set(catalog.policy_fields("act"))
    for name, value in catalog.policy_defaults("act").items():
        assert own[name].default is not MISSING and own[name].default == value, name


def test_tasks_are_the_registered_gym_ids():
    tasks = catalog.tasks()
    assert {"MR-T1-v0", "MR-T1D-v0", "MR-T3D-v0", "PickPlace-v0"} <= set(tasks)
    assert tasks["PickPlace-v0"].env_type == "point_arm" and tasks["PickPlace-v0"].n_actions == 8
    assert tasks["MR-T1D-v0"].env_type == "magical" and tasks["MR-T1D-v0"].n_distractors == 1


def test_grid_files_ship_as_package_data():
    pyproject = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    assert '"point_lerobot.experiments" = ["grids/*.toml"]' in pyproject


def test_first_puts_the_chosen_cells_ahead_and_keeps_every_cell():
    from point_lerobot.experiments.runner import first_cells

    cells = load("cpu-small").cells
    ordered = first_cells(cells, ["MR-T1D-v0*_point_*", "MR-T1D-v0*_none_*"])
    assert [c.id for c in ordered[:6]] == [
        *(f"MR-T1D-v0_n200_dart0.1_ego64_point_s{s}" for s in range(3)),
        *(f"MR-T1D-v0_n200_dart0.1_ego64_none_s{s}" for s in range(3)),
    ]
    assert sorted(c.id for c in ordered) == sorted(c.id for c in cells)


def test_only_keeps_just_the_matching_cells_in_grid_order():
    from point_lerobot.experiments.runner import only_cells

    cells = load("cpu-small").cells
    chosen = only_cells(cells, ["MR-T1-*dropout_s0", "MR-T1-*_none_*"])
    assert [c.id for c in chosen] == [
        *(f"MR-T1-v0_n200_dart0.1_ego64_none_s{s}" for s in range(3)),
        "MR-T1-v0_n200_dart0.1_ego64_dropout_s0",
    ]
    assert only_cells(cells, []) == cells


@pytest.mark.parametrize("option", ["--first", "--only"])
def test_a_cell_pattern_that_matches_nothing_is_refused_before_anything_runs(tmp_path, option):
    out = tmp_path / "out"
    done = experiments("run", "cpu-small", "--out", out, option, "MR-T9*", timeout=120)
    assert done.returncode == 2, done.stderr
    message = f"error: {option} 'MR-T9*' matches no cell of grid 'cpu-small' (see `check`)"
    assert done.stderr.strip() == message
    assert not out.exists()
