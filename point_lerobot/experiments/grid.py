"""Grid files: load a TOML grid, check every field (one line naming the field, before anything runs) and
expand it into cells with stable ids. A cell is one (task, demos, noise, view, image size, regularizer
with its overrides, training seed); a dataset is shared by every cell with the same data settings.

Besides point_bc's regularizers a grid may list LeRobot's own policies (`policies = ["act"]`), each a cell
of its own on the same datasets; such a grid records its datasets with one-hot actions, which ACT needs
and point_bc reads too, so every cell trains on the same demonstrations."""

import difflib
import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from point_lerobot import seeds
from point_lerobot.experiments import catalog

GRIDS_DIR = Path(__file__).parent / "grids"
TASK_SEED_STRIDE = 1_000_000
"""Each task of a grid draws its demonstrations from its own block of seeds: data seed + k * stride."""
CHECKPOINTS = ("last", "best-val")
DEVICES = ("auto", "cpu", "cuda")

TOP = ("name", "description", "tasks", "regularizers", "policies", "seeds", "data", "train", "eval")
DATA = ("demos", "noise", "view", "image_size", "seed")
TRAIN = ("steps", "batch_size", "log_freq", "save_freq", "amp", "device", "checkpoint", "overrides")
EVAL = ("episodes", "batch_size", "distractors", "training_layouts", "validation_episodes")
REGULARIZER = ("name", "label", "overrides", "sweep")


class GridError(ValueError):
    """A grid file the engine refuses; the message is one line naming the file and the field."""


@dataclass(frozen=True)
class Dataset:
    """One `collect.scripted` run, shared by every cell that trains on it."""

    task: str
    demos: int
    noise: float
    view: str
    image_size: int
    seed: int
    """First layout seed (`--seed`); the dataset's layouts lie in [seed, seed + 1000 * demos)."""
    action_encoding: str = "id"
    """`collect.scripted --action-encoding`: `onehot` in a grid with LeRobot's own policies."""

    @property
    def key(self) -> str:
        key = f"{self.task}_n{self.demos}_dart{self.noise:g}_{self.view}{self.image_size}_seed{self.seed}"
        return key + ("" if self.action_encoding == "id" else f"_{self.action_encoding}")


@dataclass(frozen=True)
class Regularizer:
    """What one cell trains: point_bc with the regularizer `name`, or (`policy` other than point_bc) that
    LeRobot policy itself, `name` then being its type too."""

    name: str
    overrides: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    policy: str = catalog.POINT_BC

    @property
    def tag(self) -> str:
        """The label, or the name with its overrides (`point-point_lambda=0.1`)."""
        if self.label:
            return self.label
        return "-".join([self.name, *(f"{k}={flag_value(v)}" for k, v in self.overrides)])


@dataclass(frozen=True)
class TrainSettings:
    steps: int = 3000
    batch_size: int = 64
    log_freq: int = 100
    save_freq: int = 0
    """Steps between checkpoints; 0 means only the last one (best-val needs several)."""
    amp: bool = True
    device: str = "auto"
    checkpoint: str = "last"
    overrides: tuple[tuple[str, Any], ...] = ()
    """Policy fields set in every cell whose policy has the field (a regularizer's own overrides win)."""


@dataclass(frozen=True)
class EvalSetting:
    """One evaluation of a trained cell, one results line."""

    name: str
    layouts: str
    """`test` (held-out seeds from seeds.TEST) or `training` (the dataset's own layouts)."""
    episodes: int
    n_distractors: int | None = None
    """None: the task's own count."""


@dataclass(frozen=True)
class EvalSettings:
    episodes: int = 200
    batch_size: int = 50
    distractors: tuple[tuple[str, tuple[int, ...]], ...] = ()
    """(task, counts) pairs: each count other than the task's own adds a `test_d{k}` setting (Figure 5)."""
    training_layouts: int = 0
    validation_episodes: int = 50


@dataclass(frozen=True)
class Cell:
    grid: str
    dataset: Dataset
    regularizer: Regularizer
    seed: int
    train: TrainSettings
    evals: tuple[EvalSetting, ...]
    eval: EvalSettings

    @property
    def id(self) -> str:
        d = self.dataset
        return (
            f"{d.task}_n{d.demos}_dart{d.noise:g}_{d.view}{d.image_size}_{self.regularizer.tag}_s{self.seed}"
        )

    @property
    def task(self) -> catalog.TaskInfo:
        return catalog.tasks()[self.dataset.task]

    @property
    def policy(self) -> str:
        return self.regularizer.policy

    @property
    def overrides(self) -> dict[str, Any]:
        fields = catalog.policy_fields(self.policy)
        shared = {k: v for k, v in self.train.overrides if k in fields}
        return shared | dict(self.regularizer.overrides)


@dataclass(frozen=True)
class Grid:
    name: str
    path: Path
    description: str
    cells: tuple[Cell, ...] = field(repr=False)

    @property
    def datasets(self) -> list[Dataset]:
        return list(dict.fromkeys(c.dataset for c in self.cells))


def flag_value(value: Any) -> str:
    """A TOML value as LeRobot's draccus command line reads it."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return "[" + ",".join(str(v) for v in value) + "]"
    return str(value)


def resolve(grid: str | Path) -> Path:
    """A shipped grid's name (`smoke`) or a path to a TOML file."""
    path = Path(grid)
    if path.suffix != ".toml" and not path.exists():
        shipped = GRIDS_DIR / f"{grid}.toml"
        if shipped.is_file():
            return shipped
        names = ", ".join(shipped_grids())
        raise GridError(f"{grid}: no such grid file, and no shipped grid of that name (shipped: {names})")
    if not path.is_file():
        raise GridError(f"{grid}: no such grid file")
    return path


def shipped_grids() -> list[str]:
    return sorted(p.stem for p in GRIDS_DIR.glob("*.toml"))


class _Checker:
    """Reads one table of the grid, naming `[section] field` in every error."""

    def __init__(self, path: Path, section: str, table: Any, allowed: tuple[str, ...]):
        self.path, self.section = path, section
        if not isinstance(table, dict):
            self.fail(None, f"must be a table; got {table!r}")
        self.table = table
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; known fields: {', '.join(allowed)}"
                self.fail(key, f"unknown field{hint}")

    def fail(self, key: str | None, problem: str):
        where = " ".join(p for p in (f"[{self.section}]" if self.section else "", key or "") if p)
        raise GridError(f"{self.path.name}: {where}: {problem}")

    def get(self, key: str, default: Any, kind: type | tuple[type, ...], rule: str = "") -> Any:
        value = self.table.get(key, default)
        if not _is(value, kind):
            self.fail(key, f"must be {rule or _kind_name(kind)}; got {value!r}")
        return value

    def number(self, key: str, default: int, minimum: int) -> int:
        value = self.get(key, default, int, f"an integer >= {minimum}")
        if value < minimum:
            self.fail(key, f"must be an integer >= {minimum}; got {value!r}")
        return value

    def items(self, key: str, default: list, kind: type | tuple[type, ...], rule: str) -> list:
        """A scalar or a non-empty list of them -> the list."""
        value = self.table.get(key, default)
        values = value if isinstance(value, list) else [value]
        if not values or not all(_is(v, kind) for v in values):
            self.fail(key, f"must be {rule} or a non-empty list of them; got {value!r}")
        if len(set(map(repr, values))) != len(values):
            self.fail(key, f"lists a value twice; got {value!r}")
        return values


def _is(value: Any, kind: type | tuple[type, ...]) -> bool:
    if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
        return False
    return isinstance(value, kind)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def load(grid: str | Path) -> Grid:
    """Reads, checks and expands a grid; raises GridError with one line naming the field."""
    path = resolve(grid)
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise GridError(f"{path.name}: not valid TOML: {e}") from None
    top = _Checker(path, "", raw, TOP)
    name = top.get("name", path.stem, str)
    description = top.get("description", "", str)

    known_tasks = catalog.tasks()
    task_names = top.items("tasks", [], str, "a task name")
    for task in task_names:
        if task not in known_tasks:
            close = difflib.get_close_matches(task, list(known_tasks), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            top.fail("tasks", f"unknown task {task!r}{hint} (known: {', '.join(sorted(known_tasks))})")
    training_seeds = top.items("seeds", [], int, "a training seed")
    if any(s < 0 for s in training_seeds):
        top.fail("seeds", f"must be integers >= 0; got {training_seeds!r}")

    point_bc = _entries(path, "regularizers", raw.get("regularizers", []))
    others = _entries(path, "policies", raw.get("policies", []))
    if not point_bc and not others:
        top.fail("regularizers", "the grid names no cells: list point_bc's regularizers or `policies`")
    owners = ([catalog.POINT_BC] if point_bc else []) + list(dict.fromkeys(r.policy for _, r in others))
    train = _train_settings(_Checker(path, "train", raw.get("train", {}), TRAIN), owners)
    for i, reg in others:
        _check_config(path, i, reg, train)
    regs = [r for _, r in point_bc + others]
    eval_settings = _eval_settings(_Checker(path, "eval", raw.get("eval", {}), EVAL), task_names)
    data = _Checker(path, "data", raw.get("data", {}), DATA)
    datasets = _datasets(data, task_names, known_tasks, "onehot" if others else "id")

    cells = []
    for dataset, reg, seed in itertools.product(datasets, regs, training_seeds):
        evals = _evals(eval_settings, dataset)
        cells.append(Cell(name, dataset, reg, seed, train, evals, eval_settings))
    ids = [c.id for c in cells]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        top.fail("regularizers", f"two entries give the same cell {duplicates[0]!r}; give each a `label`")
    return Grid(name, path, description, tuple(cells))


def _train_settings(t: _Checker, owners: list[str]) -> TrainSettings:
    steps = t.number("steps", TrainSettings.steps, 1)
    checkpoint = t.get("checkpoint", "last", str)
    if checkpoint not in CHECKPOINTS:
        t.fail("checkpoint", f"must be one of {', '.join(CHECKPOINTS)}; got {checkpoint!r}")
    save_freq = t.number("save_freq", 0, 0)
    if checkpoint == "best-val" and not 0 < save_freq < steps:
        t.fail("save_freq", f"must be in [1, steps) with checkpoint = 'best-val'; got {save_freq}")
    device = t.get("device", "auto", str)
    if device not in DEVICES:
        t.fail("device", f"must be one of {', '.join(DEVICES)}; got {device!r}")
    return TrainSettings(
        steps=steps,
        batch_size=t.number("batch_size", TrainSettings.batch_size, 1),
        log_freq=t.number("log_freq", TrainSettings.log_freq, 1),
        save_freq=save_freq,
        amp=t.get("amp", True, bool),
        device=device,
        checkpoint=checkpoint,
        overrides=_overrides(t, t.table.get("overrides", {}), "overrides", owners),
    )


def _overrides(t: _Checker, table: Any, key: str, owners: list[str]) -> tuple[tuple[str, Any], ...]:
    """Checks policy fields: each must be a field of one of `owners` (the policies it applies to) and fit
    the type of every owner that has it."""
    names = " or ".join(owners)
    if not isinstance(table, dict):
        t.fail(key, f"must be a table of {names} fields; got {table!r}")
    fields = [catalog.policy_fields(owner) for owner in owners]
    for name, value in table.items():
        if name in catalog.ENGINE_FIELDS:
            t.fail(f"{key}.{name}", "is set by the engine (see the grid's regularizers, device and amp)")
        if not any(name in f for f in fields):
            close = difflib.get_close_matches(name, sorted({n for f in fields for n in f}), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            t.fail(f"{key}.{name}", f"unknown {names} field{hint}")
        for f in fields:
            if name in f and not catalog.value_fits(f[name], value):
                t.fail(f"{key}.{name}", f"must be of type {f[name]}; got {value!r}")
    return tuple(sorted(table.items()))


def _entries(path: Path, key: str, entries: Any) -> list[tuple[int, Regularizer]]:
    """`regularizers` (point_bc's) or `policies` (LeRobot's own): names or tables of name, label,
    overrides and sweep; -> (entry index, cell kind) for each point of each entry's sweep."""
    point_bc = key == "regularizers"
    known = catalog.regularizers() if point_bc else tuple(catalog.POLICIES)
    what = "regularizer" if point_bc else "policy"
    if not isinstance(entries, list):
        _Checker(path, "", {}, ()).fail(key, f"must be a list of names or tables; got {entries!r}")
    found = []
    for i, entry in enumerate(entries):
        entry = {"name": entry} if isinstance(entry, str) else entry
        t = _Checker(path, f"{key}[{i}]", entry, REGULARIZER)
        name = t.get("name", None, str, f"a {what} name")
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            also = "" if point_bc else "; point_bc's cells are its `regularizers`"
            t.fail("name", f"unknown {what} {name!r}{hint} (known: {', '.join(known)}{also})")
        policy = catalog.POINT_BC if point_bc else name
        label = t.get("label", "", str)
        fixed = dict(_overrides(t, entry.get("overrides", {}), "overrides", [policy]))
        sweep = entry.get("sweep", {})
        if not isinstance(sweep, dict) or not all(isinstance(v, list) and v for v in sweep.values()):
            t.fail("sweep", f"must be a table of field = [values]; got {sweep!r}")
        names = sorted(sweep)
        for values in itertools.product(*(sweep[n] for n in names)):
            point = dict(_overrides(t, dict(zip(names, values, strict=True)), "sweep", [policy]))
            tag = label and "-".join([label, *(f"{k}={flag_value(v)}" for k, v in point.items())])
            found.append((i, Regularizer(name, tuple(sorted((fixed | point).items())), tag, policy)))
    return found


def _check_config(path: Path, i: int, reg: Regularizer, train: TrainSettings) -> None:
    """The rules a LeRobot policy's config enforces, on what its cell will pass (the [train] overrides it
    has the fields of, then its own)."""
    fields = catalog.policy_fields(reg.policy)
    values = {k: v for k, v in train.overrides if k in fields} | dict(reg.overrides)
    problem = catalog.config_problem(reg.policy, values)
    if problem is None:
        return
    name, rule = problem
    if name in dict(reg.overrides) or name not in dict(train.overrides):
        _Checker(path, f"policies[{i}]", {}, ()).fail(f"overrides.{name}", rule)
    hint = "; a [train] override applies to every policy with the field: set it per regularizer instead"
    _Checker(path, "train", {}, ()).fail(f"overrides.{name}", rule + hint)


def _eval_settings(t: _Checker, task_names: list[str]) -> EvalSettings:
    distractors = t.get("distractors", [], (list, dict), "a list of counts or a table task -> counts")
    by_task = distractors if isinstance(distractors, dict) else dict.fromkeys(task_names, distractors)
    for task, counts in by_task.items():
        where = "distractors" if isinstance(distractors, list) else f"distractors.{task}"
        if task not in task_names:
            t.fail(where, f"names a task the grid does not train ({', '.join(task_names)})")
        valid = isinstance(counts, list) and all(_is(k, int) and 0 <= k <= 3 for k in counts)
        if not valid or len(set(counts)) != len(counts):
            t.fail(where, f"must list distinct distractor counts in 0..3; got {counts!r}")
    settings = EvalSettings(
        episodes=t.number("episodes", EvalSettings.episodes, 1),
        batch_size=t.number("batch_size", EvalSettings.batch_size, 1),
        distractors=tuple((task, tuple(counts)) for task, counts in by_task.items()),
        training_layouts=t.number("training_layouts", 0, 0),
        validation_episodes=t.number("validation_episodes", EvalSettings.validation_episodes, 1),
    )
    if settings.episodes > len(seeds.TEST):
        t.fail("episodes", f"must be at most {len(seeds.TEST)} (the test range); got {settings.episodes}")
    return settings


def _datasets(t: _Checker, task_names: list[str], known: dict, action_encoding: str) -> list[Dataset]:
    demos_value = t.table.get("demos", [100])
    if isinstance(demos_value, dict):
        for task in demos_value:
            if task not in task_names:
                t.fail(f"demos.{task}", f"is not one of the grid's tasks ({', '.join(task_names)})")
        sub = _Checker(t.path, "data.demos", demos_value, tuple(task_names))
        demos = {task: sub.items(task, [100], int, "a demo count") for task in task_names}
    else:
        all_tasks = t.items("demos", [100], int, "a demo count")
        demos = {task: all_tasks for task in task_names}
    most = TASK_SEED_STRIDE // seeds.SEED_STRIDE
    for task, counts in demos.items():
        if not all(1 <= n <= most for n in counts):
            t.fail("demos", f"must be in [1, {most}] for each task; got {counts!r} for {task}")
    noises = t.items("noise", [0.1], (int, float), "a DART noise probability")
    if not all(0 <= x <= 1 for x in noises):
        t.fail("noise", f"must be probabilities in [0, 1]; got {noises!r}")
    views = t.items("view", ["allo"], str, "a view (allo, ego, both)")
    for view in views:
        if view not in ("allo", "ego", "both"):
            t.fail("view", f"must be allo, ego or both; got {view!r}")
    sizes = t.items("image_size", [64], int, "an image size in pixels")
    if not all(16 <= s <= 512 for s in sizes):
        t.fail("image_size", f"must be in [16, 512] pixels; got {sizes!r}")
    first = t.get("seed", seeds.SCRIPTED_START, int, "an integer seed")
    for k, task in enumerate(task_names):
        if not known[task].has_view and views != ["allo"]:
            t.fail("view", f"does not apply to {task} (it records its own cameras); leave it at 'allo'")
        try:
            seeds.check_collection_span(first + k * TASK_SEED_STRIDE, most, f"task {task}")
        except ValueError as e:
            t.fail("seed", str(e))
    return [
        Dataset(task, n, float(noise), view, size, first + k * TASK_SEED_STRIDE, action_encoding)
        for k, task in enumerate(task_names)
        for n in demos[task]
        for noise in noises
        for view in views
        for size in sizes
    ]


def _evals(settings: EvalSettings, dataset: Dataset) -> tuple[EvalSetting, ...]:
    own = catalog.tasks()[dataset.task].n_distractors
    evals = [EvalSetting("test", "test", settings.episodes)]
    counts = dict(settings.distractors).get(dataset.task, ())
    evals += [EvalSetting(f"test_d{k}", "test", settings.episodes, k) for k in counts if k != own]
    if settings.training_layouts:
        n = min(settings.training_layouts, dataset.demos)
        evals.append(EvalSetting("training", "training", n))
    return tuple(evals)
