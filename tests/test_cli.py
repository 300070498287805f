"""The `lerobot` short form: key=value words become lerobot-train's draccus flags, and a bad key, value or
dataset gets one line naming it before LeRobot starts."""

import subprocess
import sys
from pathlib import Path

import pytest
from lerobot_policy_point_bc import PointBCPolicy
from test_policy import make_config
from test_quiet_video import make_dataset

from point_lerobot.cli import UsageError, check, translate

LEROBOT = str(Path(sys.executable).with_name("lerobot"))


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory) -> Path:
    return make_dataset(tmp_path_factory.mktemp("cli") / "tiny", "image")


@pytest.fixture(scope="module")
def saved_policy(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cli_policy") / "pretrained_model"
    PointBCPolicy(make_config()).save_pretrained(path)
    return path


def check_words(command: str, words: list[str]) -> None:
    check(command, translate(words))


def test_words_become_draccus_flags():
    words = ["policy=point_bc", "dataset.root=data/mr_t1", "env=magical", "env.task=MR-T1-v0", "steps=2000"]
    assert translate(words) == [
        "--policy.type=point_bc",
        "--dataset.root=data/mr_t1",
        "--env.type=magical",
        "--env.task=MR-T1-v0",
        "--steps=2000",
        "--dataset.repo_id=local/mr_t1",
    ]


def test_flags_pass_through_and_an_explicit_repo_id_wins():
    flags = translate(["--policy.device=cpu", "dataset.root=/x/y", "dataset.repo_id=me/y"])
    assert flags == ["--policy.device=cpu", "--dataset.root=/x/y", "--dataset.repo_id=me/y"]


def test_a_flag_and_its_value_as_two_words_become_one_flag():
    flags = translate(["--num_workers", "0", "--resume", "steps=2"])
    assert flags == ["--num_workers=0", "--resume", "--steps=2"]


def test_a_word_without_equals_is_a_clear_error():
    with pytest.raises(UsageError, match="expected key=value or --flag=value, got 'steps'"):
        translate(["steps"])


def test_a_good_train_command_passes_the_checks(dataset_root):
    check_words(
        "train",
        [
            "policy=point_bc",
            f"dataset.root={dataset_root}",
            "env=magical",
            "env.task=MR-T1D-v0",
            "steps=2",
            "policy.regularizer=oreo",
            "policy.point_cameras=[image]",
            "eval.n_episodes=3",
            "--policy.device=cpu",
            "--num_workers",
            "0",
        ],
    )


@pytest.mark.parametrize(
    "word,message",
    [
        ("stpes=2", "unknown key `stpes`; did you mean `steps`?"),
        ("policy.regulariser=point", "unknown key `policy.regulariser`; did you mean `policy.regularizer`?"),
        ("root=data/x", "unknown key `root`; did you mean `dataset.root`?"),
        ("eval.n_episode=3", "unknown key `eval.n_episode`; did you mean `eval.n_episodes`?"),
        ("env.tsak=MR-T1-v0", "unknown key `env.tsak`; did you mean `env.task`?"),
    ],
)
def test_a_misspelt_key_gets_one_line_with_the_nearest_key(dataset_root, word, message):
    words = ["policy=point_bc", f"dataset.root={dataset_root}", "env=magical", word]
    with pytest.raises(UsageError) as err:
        check_words("train", words)
    assert str(err.value) == message


def test_a_misspelt_type_key_is_caught_before_any_class_is_chosen(dataset_root):
    with pytest.raises(UsageError, match=r"^unknown key `policy.tpye`; did you mean `policy.type`\?$"):
        check_words("train", ["policy.tpye=point_bc", f"dataset.root={dataset_root}"])


def test_a_bad_policy_value_gets_the_policy_configs_own_message(dataset_root):
    with pytest.raises(UsageError) as err:
        check_words("train", ["policy=point_bc", f"dataset.root={dataset_root}", "policy.regularizer=pointt"])
    assert str(err.value) == (
        "policy: `regularizer` must be one of ['clop', 'crop', 'cutout', 'dropout', 'mixreg', 'none', "
        "'oreo', 'point']. Got 'pointt'."
    )


def test_an_unknown_policy_type_lists_the_types_and_the_nearest(dataset_root):
    with pytest.raises(
        UsageError,
        match=r"^`policy.type` must be one of \[act, .*point_bc.*\]\. Got 'pointbc'\. "
        r"Did you mean 'point_bc'\?$",
    ):
        check_words("train", ["policy=pointbc", f"dataset.root={dataset_root}"])


def test_a_value_of_the_wrong_type_names_the_field_and_type(dataset_root):
    with pytest.raises(UsageError, match=r"^`steps` must be an int\. Got 'abc'\.$"):
        check_words("train", ["policy=point_bc", f"dataset.root={dataset_root}", "steps=abc"])


def test_an_unknown_task_gets_the_env_configs_own_message(dataset_root):
    with pytest.raises(UsageError, match=r"^env: unknown MatchRegion task 'MR-T9-v0'; known tasks: MR-T1-v0"):
        check_words(
            "train", ["policy=point_bc", f"dataset.root={dataset_root}", "env=magical", "env.task=MR-T9-v0"]
        )


def test_a_missing_dataset_says_which_path_it_looked_at(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(UsageError) as err:
        check_words("train", ["policy=point_bc", f"dataset.root={missing}"])
    assert str(err.value) == (
        f"`dataset.root` must hold a LeRobot dataset. Got '{missing}': {missing}/meta/info.json is missing."
    )


def test_eval_checks_the_saved_policys_fields_and_its_path(saved_policy, tmp_path):
    base = [f"policy.path={saved_policy}", "env=magical", "env.task=MR-T1D-v0"]
    check_words("eval", [*base, "policy.device=cpu", "eval.n_episodes=2"])
    with pytest.raises(UsageError, match=r"^policy: `point_loss` must be one of \['positive'"):
        check_words("eval", [*base, "policy.point_loss=postive"])
    with pytest.raises(
        UsageError, match=r"^unknown key `policy.point_lamda`; did you mean `policy.point_lambda`"
    ):
        check_words("eval", [*base, "policy.point_lamda=1"])
    missing = tmp_path / "run" / "pretrained_model"
    with pytest.raises(UsageError) as err:
        check_words("eval", [f"policy.path={missing}", "env=magical"])
    assert (
        str(err.value)
        == f"`policy.path` must hold a saved policy. Got '{missing}': {missing}/config.json is missing."
    )


def test_help_says_what_it_translates():
    out = subprocess.run([LEROBOT, "--help"], capture_output=True, text=True, check=True).stdout
    assert "--policy.type=point_bc" in out and "lerobot train policy=point_bc" in out


def test_a_bad_key_is_one_line_on_stderr_and_exit_code_2():
    result = subprocess.run([LEROBOT, "train", "policy=point_bc", "stpes=2"], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.splitlines() == ["error: unknown key `stpes`; did you mean `steps`?"]
    assert result.stdout == ""


def test_unknown_command_is_one_clear_error():
    result = subprocess.run([LEROBOT, "fly"], capture_output=True, text=True)
    assert result.returncode == 2 and result.stderr.strip().startswith("error: unknown command 'fly'")


@pytest.mark.slow
def test_the_short_form_trains_then_evaluates_without_a_traceback(dataset_root, tmp_path):
    out = tmp_path / "train"
    words = [
        "policy=point_bc",
        f"dataset.root={dataset_root}",
        "steps=2",
        "batch_size=4",
        "num_workers=0",
        "save_freq=2",
        "policy.device=cpu",
        "policy.point_warmup_steps=0",
        f"output_dir={out}",
    ]
    train = subprocess.run([LEROBOT, "train", *words], capture_output=True, text=True, timeout=900)
    assert train.returncode == 0, train.stderr[-3000:]
    assert train.stderr.splitlines()[0].startswith("lerobot-train --policy.type=point_bc --dataset.root=")
    assert "Traceback" not in train.stderr
    model = out / "checkpoints" / "last" / "pretrained_model"
    words = [
        f"policy.path={model}",
        "env=magical",
        "env.task=MR-T1D-v0",
        "eval.n_episodes=1",
        "eval.batch_size=1",
    ]
    evaluation = subprocess.run(
        [LEROBOT, "eval", *words, f"output_dir={tmp_path / 'eval'}"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert evaluation.returncode == 0, evaluation.stderr[-3000:]
    assert "Traceback" not in evaluation.stderr and (tmp_path / "eval" / "eval_info.json").exists()
