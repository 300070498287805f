"""`lerobot train policy=point_bc env=magical steps=2000`: the short form users asked for.

LeRobot 0.6.1 parses draccus flags only (`--policy.type=point_bc`); this front door translates
`key=value` words into those flags, checks the keys and values of `train` and `eval` against LeRobot's
own config classes (so a typo gets one line, not draccus's 690), prints the long command and runs it.
"""

import dataclasses
import difflib
import importlib
import json
import logging
import os
import sys
import types
import typing
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

CHOICE_KEYS = ("policy", "env", "robot", "teleop")
"""Config fields that are draccus choice registries: `policy=act` means `--policy.type=act`."""
COMMANDS = ("train", "eval", "record", "replay", "teleoperate", "rollout", "info", "edit-dataset")
PIPELINES = {
    "train": "lerobot.configs.train:TrainPipelineConfig",
    "eval": "lerobot.configs.eval:EvalPipelineConfig",
}
"""The commands whose words are checked, and the config class each parses its flags into."""
CHOICE_EXTRAS = ("type", "path", "discover_packages_path")
"""Keys LeRobot accepts under any choice field besides the chosen class's fields."""
CONFIG_ARG = "config_path"  # draccus's own flag: a config file whose keys the command line overrides
USAGE = f"""usage: lerobot COMMAND [key=value ...] [--flag=value ...]

Runs lerobot-COMMAND with each `key=value` word translated into LeRobot's draccus flag:
  policy=point_bc      -> --policy.type=point_bc   (also env=, robot=, teleop=)
  env.task=MR-T1-v0    -> --env.task=MR-T1-v0
  steps=2000           -> --steps=2000
  dataset.root=DIR     -> --dataset.root=DIR, plus --dataset.repo_id=local/<DIR name> when none is given
Words that already start with `--` pass through unchanged. For train and eval every key, the chosen
policy's and env's fields and the dataset are checked first; a bad one gets one line and exit code 2.
The translated command is printed, then run.

commands: {", ".join(COMMANDS)}
example:  lerobot train policy=point_bc dataset.root=data/mr_t1 env=magical env.task=MR-T1-v0 steps=2000
"""


class UsageError(ValueError):
    """A bad word on the command line; its message is the one line the user sees."""


def translate(words: list[str]) -> list[str]:
    """key=value words -> draccus flags, in order."""
    flags: list[str] = []
    words = list(words)
    while words:
        word = words.pop(0)
        if word.startswith("-"):
            value_next = bool(words) and not words[0].startswith("-") and "=" not in words[0]
            takes_next = value_next and "=" not in word and word not in ("-h", "--help")
            flags.append(f"{word}={words.pop(0)}" if takes_next else word)  # `--steps 2` -> `--steps=2`
            continue
        key, sep, value = word.partition("=")
        if not sep or not key:
            raise UsageError(f"expected key=value or --flag=value, got {word!r}")
        flags.append(f"--{key}.type={value}" if key in CHOICE_KEYS else f"--{key}={value}")
    keys = {f.split("=", 1)[0] for f in flags}
    root = next((f.split("=", 1)[1] for f in flags if f.startswith("--dataset.root=")), None)
    if root is not None and "--dataset.repo_id" not in keys:
        flags.append(f"--dataset.repo_id=local/{Path(root).name}")
    return flags


def flag_values(flags: list[str]) -> dict[str, Any]:
    """Draccus flags `--a.b=v` -> nested {"a": {"b": "v"}}, the values still strings (None for a bare
    `--flag`, whose value is LeRobot's to judge)."""
    tree: dict[str, Any] = {}
    for flag in flags:
        key, sep, value = flag.removeprefix("--").partition("=")
        node = tree
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UsageError(f"`{part}` is given both a value and sub-keys")
        node[leaf] = value if sep else None
    return tree


def check(command: str, flags: list[str]) -> None:
    """Raise UsageError naming the first bad key, value or dataset of a `train` or `eval` command line,
    before LeRobot starts; other commands, and `--help`, are left to LeRobot."""
    if command not in PIPELINES or any(f in ("-h", "--help") for f in flags):
        return
    values = flag_values(flags)
    module, name = PIPELINES[command].split(":")
    pipeline = getattr(importlib.import_module(module), name)
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()  # as lerobot-train does: our policy and env types, and anyone's
    top = {k: v for k, v in values.items() if k != CONFIG_ARG}
    check_fields(pipeline, top, "", default=None)
    if CONFIG_ARG in values:  # the file may hold what the command line leaves out
        return
    if command == "train":
        check_dataset(values.get("dataset", {}))
    check_policy_path(values.get("policy", {}))


def check_fields(cls: type, values: dict[str, Any], prefix: str, default: Any) -> dict[str, Any]:
    """Check `values` against dataclass `cls` recursively; -> the decoded values of its leaf fields."""
    import draccus
    from draccus import cfgparsing

    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    decoded: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if key not in fields:
            raise UsageError(f"unknown key `{name}`{did_you_mean(key, prefix, cls)}")
        inner = dataclass_in(hints[key])
        if inner is not None and not isinstance(value, dict):
            continue  # `--dataset=FILE`: draccus reads that part of the config from a file
        if inner is not None:
            sub_default = getattr(default, key, None) if default is not None else field_default(fields[key])
            if is_choice(inner):
                check_choice(inner, value, f"{name}.", sub_default)
            else:
                check_fields(inner, value, f"{name}.", sub_default)
            continue
        if isinstance(value, dict):
            if typing.get_origin(hints[key]) is dict or hints[key] is dict:
                continue  # a dict field (`rename_map`) takes any keys
            raise UsageError(f"`{name}` takes a value, not sub-keys (got `{name}.{next(iter(value))}`)")
        if value is None:
            continue
        try:
            decoded[key] = draccus.decode(hints[key], cfgparsing.parse_string(value))
        except Exception:
            raise UsageError(f"`{name}` must be {type_name(hints[key])}. Got {value!r}.") from None
    return decoded


def check_choice(base: type, values: dict[str, Any], prefix: str, default: Any) -> None:
    """A choice field (`policy`, `env`, ...): pick the class its `type` (or its checkpoint's `path`, or
    its default) names, check the other keys against it, then build it so its own checks speak."""
    values = dict(values)
    extras = {key: values.pop(key) for key in CHOICE_EXTRAS if key in values}
    if extras.get("discover_packages_path"):
        from lerobot.configs.parser import PluginLoadError, load_plugin

        try:
            load_plugin(str(extras["discover_packages_path"]))  # as LeRobot's parser does first
        except PluginLoadError as err:
            raise UsageError(f"`{prefix}discover_packages_path`: {err}") from None
    choices = base.get_known_choices()
    pretrained = None
    if "type" in extras:
        kind = str(extras["type"])
        if kind not in choices:
            hint = near(kind, choices)
            raise UsageError(
                f"`{prefix}type` must be one of [{', '.join(sorted(choices))}]. Got '{kind}'."
                + (f" Did you mean '{hint}'?" if hint else "")
            )
        cls = choices[kind]
    elif "path" in extras:
        pretrained = load_pretrained_config(base, str(extras["path"]))
        cls = type(pretrained) if pretrained is not None else None
    elif isinstance(default, base):
        cls = type(default)
    else:
        cls = None
    if cls is None:  # nothing says which class: LeRobot reports that itself, but a near-miss is ours
        for key in values:
            hint = near(key, CHOICE_EXTRAS)
            if hint is not None:
                raise UsageError(f"unknown key `{prefix}{key}`; did you mean `{prefix}{hint}`?")
        return
    decoded = check_fields(cls, values, prefix, default=pretrained)
    with quiet_logging():
        try:
            if pretrained is not None:
                dataclasses.replace(pretrained, **decoded)
            else:
                cls(**decoded)
        except (ValueError, TypeError, KeyError) as err:
            text = err.args[0] if isinstance(err, KeyError) and err.args else err  # KeyError quotes its str
            message = " ".join(str(text).split())
            raise UsageError(f"{prefix.rstrip('.')}: {message}") from None


def check_dataset(dataset: dict[str, Any]) -> None:
    """`dataset.root` must hold a LeRobot dataset; without one, an offline Hub must have it cached."""
    root = dataset.get("root")
    if root is not None:
        info = Path(root).expanduser() / "meta" / "info.json"
        if not info.is_file():
            raise UsageError(
                f"`dataset.root` must hold a LeRobot dataset. Got '{root}': {info.absolute()} is missing."
            )
        return
    repo_id = dataset.get("repo_id")
    if repo_id is None:
        raise UsageError("`dataset.root` (a local dataset) or `dataset.repo_id` (a Hub dataset) is required.")
    from huggingface_hub import constants
    from lerobot.utils.constants import HF_LEROBOT_HOME

    info = HF_LEROBOT_HOME / repo_id / "meta" / "info.json"
    if constants.HF_HUB_OFFLINE and not info.is_file():
        raise UsageError(
            f"`dataset.repo_id` '{repo_id}' is not cached ({info} is missing) and HF_HUB_OFFLINE=1 forbids "
            "the download; pass dataset.root=DIR for a local dataset."
        )


def check_policy_path(policy: dict[str, Any]) -> None:
    """`policy.path` must hold a saved policy here, or name a Hub repo (`user/name`) that can be fetched:
    with HF_HUB_OFFLINE=1, only one already in the Hub cache."""
    path = policy.get("path")
    if path is None:
        return
    config = (Path(path).expanduser() / "config.json").absolute()
    if config.is_file():
        return
    from huggingface_hub import constants, try_to_load_from_cache

    if looks_local(str(path)):
        raise UsageError(f"`policy.path` must hold a saved policy. Got '{path}': {config} is missing.")
    if constants.HF_HUB_OFFLINE and not isinstance(try_to_load_from_cache(str(path), "config.json"), str):
        raise UsageError(
            f"`policy.path` must hold a saved policy. Got '{path}': {config} is missing, and as a Hub repo "
            "it is not cached while HF_HUB_OFFLINE=1 forbids the download."
        )


def load_pretrained_config(base: type, path: str) -> Any:
    """The config saved at a local `path`, or None (a Hub id, or no config there: checked elsewhere)."""
    config = Path(path).expanduser() / "config.json"
    if not config.is_file():
        return None
    kind = json.loads(config.read_text()).get("type")
    if kind not in base.get_known_choices():
        return None
    with quiet_logging():
        return base.from_pretrained(str(config.parent))


def looks_local(path: str) -> bool:
    """A Hub repo id is `user/name`; anything else (or anything that exists here) is a local path."""
    return Path(path).expanduser().exists() or path.startswith((".", "/", "~")) or path.count("/") != 1


def dataclass_in(hint: Any) -> type | None:
    """The dataclass a field holds (`X` or `X | None`), else None."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        members = [a for a in typing.get_args(hint) if a is not type(None)]
        return dataclass_in(members[0]) if len(members) == 1 else None
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


def is_choice(cls: type) -> bool:
    return hasattr(cls, "get_known_choices") and hasattr(cls, "get_choice_class")


def field_default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        with quiet_logging():
            return field.default_factory()
    return None


def type_name(hint: Any) -> str:
    """`int` -> 'an int', `float | None` -> 'a float or null', for the rule part of a message."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join("null" if a is type(None) else type_name(a) for a in typing.get_args(hint))
    name = getattr(hint, "__name__", str(hint))
    return f"an {name}" if name[0] in "aeiou" else f"a {name}"


def did_you_mean(key: str, prefix: str, cls: type) -> str:
    """'; did you mean `steps`?' for the nearest field at this level or, failing that, one level down."""
    fields = [f.name for f in dataclasses.fields(cls) if f.init]
    extras = list(CHOICE_EXTRAS) if is_choice(cls) else []
    hint = near(key, fields + extras)
    if hint is None:
        hint = near(key, list(nested_fields(cls)))
    return f"; did you mean `{prefix}{hint}`?" if hint else f" ({type_name_of(cls)} has no such field)."


def nested_fields(cls: type) -> Iterator[str]:
    """`dataset.root`, `eval.n_episodes`, ...: the fields of the plain dataclass fields of `cls`."""
    hints = typing.get_type_hints(cls)
    for field in dataclasses.fields(cls):
        inner = dataclass_in(hints[field.name])
        if inner is not None and not is_choice(inner):
            yield from (f"{field.name}.{f.name}" for f in dataclasses.fields(inner) if f.init)


def near(word: str, candidates: Iterable[str]) -> str | None:
    """The closest candidate by difflib's ratio, compared on the last dotted part; None if none is close."""
    candidates = list(candidates)
    tails = {c.rsplit(".", 1)[-1]: c for c in candidates}
    match = difflib.get_close_matches(word, list(tails), n=1, cutoff=0.7)
    return tails[match[0]] if match else None


def type_name_of(cls: type) -> str:
    return getattr(cls, "__name__", str(cls))


@contextmanager
def quiet_logging() -> Iterator[None]:
    """Building configs logs device and dataset-backend warnings that the real run logs again."""
    logging.disable(logging.WARNING)
    try:
        yield
    finally:
        logging.disable(logging.NOTSET)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE, end="")
        sys.exit(0 if argv else 2)
    command, words = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"error: unknown command {command!r}; commands: {', '.join(COMMANDS)}", file=sys.stderr)
        sys.exit(2)
    found = entry_points(group="console_scripts", name=f"lerobot-{command}")
    if not found:
        print(f"error: lerobot-{command} is not installed next to {sys.executable}", file=sys.stderr)
        sys.exit(2)
    # OpenMP threads spin-wait by default; on a small shared CPU that made training steps 20x slower.
    # Set before the checks import torch, which reads it once.
    os.environ.setdefault("OMP_NUM_THREADS", str(os.cpu_count() or 1))
    try:
        flags = translate(words)
        check(command, flags)
    except UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(" ".join([f"lerobot-{command}", *flags]), file=sys.stderr, flush=True)
    # The same process runs LeRobot's script, so its imports (about 4 s) are not paid twice.
    script = next(iter(found)).load()
    sys.argv = [f"lerobot-{command}", *flags]
    sys.exit(script())
