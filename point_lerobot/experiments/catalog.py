"""What a grid may name (tasks, regularizers, the config fields of point_bc and of LeRobot's own policies),
found without importing a policy: point_lerobot never imports `lerobot_policy_point_bc`, and importing
LeRobot's policies takes seconds (torch), so each config's source is read with `ast`; tasks are the gym
ids `import point_lerobot` registers."""

import ast
import importlib.util
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import gymnasium as gym

import point_lerobot  # noqa: F401  (registers the gym ids)

POLICY_PACKAGE = "lerobot_policy_point_bc"
POINT_BC = "point_bc"
NAMESPACES = ("gym_magical", "gym_point_arm")
ENGINE_FIELDS = frozenset({"regularizer", "n_actions", "device", "use_amp", "type"})
"""Policy fields the engine sets itself; a grid's overrides may not name them."""
BASE_FIELDS = {"n_obs_steps": "int"}
"""Fields of LeRobot's `PreTrainedConfig` that point_bc uses, with their annotation: `PointBCConfig`'s
source, which the catalog reads, does not declare them."""


@dataclass(frozen=True)
class PolicyInfo:
    """A LeRobot policy a grid may train beside point_bc (`policies = [...]`), on one-hot action datasets."""

    name: str
    """Its `--policy.type`."""
    title: str
    """The report's column."""
    config: tuple[str, str]
    """(its configuration file under the `lerobot` package, the config class)."""


POLICIES = {"act": PolicyInfo("act", "ACT", ("policies/act/configuration_act.py", "ACTConfig"))}


@dataclass(frozen=True)
class TaskInfo:
    name: str
    gym_id: str
    env_type: str
    """LeRobot's `--env.type` and `collect.scripted --env` (gym ids are `gym_<type>/<task>`)."""
    n_actions: int
    n_distractors: int
    has_view: bool


@cache
def tasks() -> dict[str, TaskInfo]:
    """Short task name (`MR-T1D-v0`) -> what the commands need to know about it."""
    found = {}
    for gym_id, spec in gym.registry.items():
        namespace, _, name = gym_id.partition("/")
        if namespace not in NAMESPACES:
            continue
        env = gym.make(gym_id)
        found[name] = TaskInfo(
            name=name,
            gym_id=gym_id,
            env_type=namespace.removeprefix("gym_"),
            n_actions=int(env.action_space.n),
            n_distractors=int(spec.kwargs.get("n_distractors", 0)),
            has_view="view" in spec.kwargs or namespace == "gym_magical",
        )
        env.close()
    return found


def _policy_source(module: str) -> ast.Module:
    spec = importlib.util.find_spec(POLICY_PACKAGE)  # finds the package without importing it
    if spec is None or spec.origin is None:
        raise RuntimeError(f"the policy package {POLICY_PACKAGE} is not installed (pip install -e .)")
    return ast.parse((Path(spec.origin).parent / f"{module}.py").read_text())


@cache
def regularizers() -> tuple[str, ...]:
    """The keys of `lerobot_policy_point_bc.regularizers.REGULARIZERS`, in their order."""
    for node in _policy_source("regularizers").body:
        target = node.target if isinstance(node, ast.AnnAssign) else getattr(node, "targets", [None])[0]
        if isinstance(target, ast.Name) and target.id == "REGULARIZERS":
            return tuple(ast.literal_eval(node.value))
    raise RuntimeError(f"{POLICY_PACKAGE}.regularizers defines no REGULARIZERS")


def _config_fields(source: ast.Module, class_name: str, where: str) -> dict[str, ast.AnnAssign]:
    for node in source.body:
        if isinstance(node, ast.ClassDef) and node.name == class_name:
            return {
                item.target.id: item
                for item in node.body
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)
            }
    raise RuntimeError(f"{where} defines no {class_name}")


def _lerobot_config(policy: str) -> dict[str, ast.AnnAssign]:
    path, class_name = POLICIES[policy].config
    spec = importlib.util.find_spec("lerobot")  # the top-level package only: nothing is imported
    if spec is None or spec.origin is None:
        raise RuntimeError("lerobot is not installed (pip install -e .)")
    source = ast.parse((Path(spec.origin).parent / path).read_text())
    return _config_fields(source, class_name, f"lerobot/{path}")


def _config_items(policy: str) -> dict[str, ast.AnnAssign]:
    if policy == POINT_BC:
        return _config_fields(_policy_source("configuration_point_bc"), "PointBCConfig", POLICY_PACKAGE)
    return _lerobot_config(policy)


@cache
def policy_fields(policy: str = POINT_BC) -> dict[str, str]:
    """A policy's config fields -> their annotation as written (`float`, `list[str]`, ...): for point_bc
    `PointBCConfig`'s own fields and the `BASE_FIELDS` it uses, for LeRobot's policies (`POLICIES`) the
    fields their config class declares."""
    declared = {name: ast.unparse(item.annotation) for name, item in _config_items(policy).items()}
    return BASE_FIELDS | declared if policy == POINT_BC else declared


@cache
def policy_defaults(policy: str) -> dict[str, object]:
    """A policy's literal field defaults (`chunk_size = 100`); computed defaults are left out."""
    found = {}
    for name, item in _config_items(policy).items():
        try:
            found[name] = ast.literal_eval(item.value) if item.value is not None else None
        except ValueError:
            continue
    return found


def config_problem(policy: str, values: dict[str, object]) -> tuple[str, str] | None:
    """(field, problem) where a cell's values break a rule that ACTConfig's `__post_init__` enforces, so
    the grid is refused before anything runs; None when they pass (and for point_bc, as before)."""
    if policy != "act":
        return None
    v = policy_defaults("act") | values
    if v["n_obs_steps"] != 1:
        rule = "ACT handles one observation step only (ACTConfig refuses others)"
        return "n_obs_steps", f"{rule}; got {v['n_obs_steps']}"
    if v["n_action_steps"] > v["chunk_size"]:
        return (
            "n_action_steps",
            f"must be at most ACT's chunk_size ({v['chunk_size']}); got {v['n_action_steps']}",
        )
    return None


def value_fits(annotation: str, value: object) -> bool:
    """Whether a TOML value can be given for a field of this annotation on LeRobot's command line (TOML
    has no null: `X | None` takes the values of X)."""
    annotation = annotation.removesuffix(" | None")
    if annotation == "bool":
        return isinstance(value, bool)
    if annotation == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation == "float":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation == "str":
        return isinstance(value, str)
    if annotation == "list[str]":
        return isinstance(value, list) and all(isinstance(v, str) for v in value)
    return False
