"""What a grid may name (tasks, regularizers, point_bc config fields), found without importing the policy
package: point_lerobot never imports `lerobot_policy_point_bc`, so the policy's own source is read with
`ast`, and tasks are the gym ids `import point_lerobot` registers."""

import ast
import importlib.util
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import gymnasium as gym

import point_lerobot  # noqa: F401  (registers the gym ids)

POLICY_PACKAGE = "lerobot_policy_point_bc"
NAMESPACES = ("gym_magical", "gym_point_arm")
ENGINE_FIELDS = frozenset({"regularizer", "n_actions", "device", "use_amp", "type"})
"""Policy fields the engine sets itself; a grid's overrides may not name them."""
BASE_FIELDS = {"n_obs_steps": "int"}
"""Fields of LeRobot's `PreTrainedConfig` that point_bc uses, with their annotation: `PointBCConfig`'s
source, which the catalog reads, does not declare them."""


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


@cache
def policy_fields() -> dict[str, str]:
    """`PointBCConfig`'s own fields and the `BASE_FIELDS` it uses -> their annotation as written (`float`,
    `list[str]`, ...)."""
    for node in _policy_source("configuration_point_bc").body:
        if isinstance(node, ast.ClassDef) and node.name == "PointBCConfig":
            return BASE_FIELDS | {
                item.target.id: ast.unparse(item.annotation)
                for item in node.body
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)
            }
    raise RuntimeError(f"{POLICY_PACKAGE}.configuration_point_bc defines no PointBCConfig")


def value_fits(annotation: str, value: object) -> bool:
    """Whether a TOML value can be given for a field of this annotation on LeRobot's command line."""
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
