"""`report DIR`: DIR/table.md in the paper's Table 1 layout (mean +- 95% interval over seeds, the pooled
episode-level interval and the paper's number beside each), the paired differences seed by seed that a
claim 'A beats B' rests on, a bar chart, the distractor (Figure 5) and data-size (Figure 6) line
figures when the grid has those axes, D's accuracy curves, and each cell's score against the position
its features hold when `diagnose` has run."""

from collections import defaultdict
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from point_lerobot.experiments import results
from point_lerobot.experiments.catalog import POINT_BC, POLICIES
from point_lerobot.experiments.diagnose import DIAGNOSTICS, mean_over_seeds
from point_lerobot.experiments.stats import Interval, t_interval, wilson

PAPER_TABLE1 = {
    "MR-T1-v0": {"none": 0.09, "dropout": 0.28, "crop": 0.42, "cutout": 0.19, "mixreg": 0.26, "oreo": 0.21,
                 "clop": 0.16, "point": 0.63},
    "MR-T1D-v0": {"none": 0.19, "dropout": 0.32, "crop": 0.44, "cutout": 0.27, "mixreg": 0.41, "oreo": 0.27,
                  "clop": 0.21, "point": 0.60},
    "MR-T2-v0": {"none": 0.25, "dropout": 0.48, "crop": 0.46, "cutout": 0.43, "mixreg": 0.44, "oreo": 0.37,
                 "clop": 0.32, "point": 0.75},
    "MR-T2D-v0": {"none": 0.27, "dropout": 0.35, "crop": 0.38, "cutout": 0.32, "mixreg": 0.33, "oreo": 0.27,
                  "clop": 0.23, "point": 0.70},
    "MR-T3-v0": {"none": 0.23, "dropout": 0.51, "crop": 0.47, "cutout": 0.32, "mixreg": 0.48, "oreo": 0.42,
                 "clop": 0.35, "point": 0.66},
}  # fmt: skip
"""Table 1 of "Spatial Generalization of Visual Imitation Learning with Position-Invariant Regularization"
(ICLR 2023 submission; POINT at the RSS 2023 Symmetry workshop): success rate = targets in the goal /
targets, 3 seeds, human demos (50 for MR-T1, 100 for the others). Copied from ../shared/POINT.md."""
PAPER_ORDER = ("none", "dropout", "crop", "cutout", "mixreg", "oreo", "clop", "point")
PAPER_NAMES = dict(
    zip(PAPER_ORDER, ("Vanilla", "Dropout", "Crop", "Cutout", "MixReg", "OREO", "CLOP", "POINT"), strict=True)
)
METRIC = "mean_score"
"""The paper's success rate is the mean score (targets in the goal / targets); `success` is the share of
fully solved episodes, the same for one target."""


class ReportError(ValueError):
    """Nothing to report."""


@dataclass
class Group:
    """The seeds of one (dataset, regularizer or policy, evaluation setting)."""

    task: str
    demos: int
    view: str
    label: str
    regularizer: str | None
    """point_bc's regularizer; None for LeRobot's own policies."""
    setting: str
    layouts: str
    n_distractors: int
    rows: list[dict]
    """In seed order, so every per-seed column lines up with `seeds`."""

    @property
    def policy(self) -> str:
        """`point_bc`, or LeRobot's policy (`act`); lines written before the field existed are point_bc's."""
        return self.rows[0].get("policy", POINT_BC)

    @property
    def method(self) -> str:
        """What the columns are: point_bc's regularizer, or the policy (`act`)."""
        return self.regularizer if self.policy == POINT_BC else self.policy

    @property
    def name(self) -> str:
        """The label, or for LeRobot's own policies its title (`ACT`, `ACT (label)` when labelled)."""
        if self.policy == POINT_BC:
            return self.label
        title = POLICIES[self.policy].title if self.policy in POLICIES else self.policy
        return title if self.label == self.policy else f"{title} ({self.label})"

    @property
    def seeds(self) -> list[int]:
        return [r["seed"] for r in self.rows]

    def over_seeds(self, metric: str = METRIC) -> Interval | None:
        return t_interval([r[metric] for r in self.rows])

    def pooled(self, metric: str = METRIC) -> Interval:
        n = sum(r["n_episodes"] for r in self.rows)
        mean = sum(r[metric] * r["n_episodes"] for r in self.rows) / n
        return wilson(mean, n)

    def mean(self, key: str, rows: list[dict] | None = None) -> float | None:
        values = [r[key] for r in (self.rows if rows is None else rows) if r.get(key) is not None]
        return sum(values) / len(values) if values else None


def groups(rows: list[dict]) -> list[Group]:
    by_key: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        key = (r["task"], r["demos"], r["noise"], r["view"], r["image_size"], r["label"], r["setting"])
        by_key[key].append(r)
    return [
        Group(k[0], k[1], k[3], k[5], v[0]["regularizer"], k[6], v[0]["layouts"], v[0]["n_distractors"],
              sorted(v, key=lambda r: r["seed"]))
        for k, v in by_key.items()
    ]  # fmt: skip


def _label_order(labels: set[str], method_of: dict[str, str]) -> list[str]:
    """The paper's order of regularizers, then LeRobot's policies in the catalog's order."""
    rank = {name: i for i, name in enumerate((*PAPER_ORDER, *POLICIES))}
    return sorted(labels, key=lambda lab: (rank.get(method_of[lab], len(rank)), lab))


def _fmt(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def cell_text(g: Group) -> str:
    """`0.31 +- 0.05 [0.27, 0.36]`: mean over seeds +- the t half-width, then the pooled interval."""
    seeds = g.over_seeds()
    pooled = g.pooled()
    spread = f" +- {seeds.half_width:.2f}" if seeds else ""
    return f"{pooled.mean:.2f}{spread} [{pooled.low:.2f}, {pooled.high:.2f}]"


def _paper(g: Group, default_distractors: dict[str, int]) -> float | None:
    if g.layouts != "test" or g.n_distractors != default_distractors.get(g.task, g.n_distractors):
        return None
    return PAPER_TABLE1.get(g.task, {}).get(g.regularizer)


def grid_names(rows: list[dict]) -> str:
    """`cpu-small + point-control`: a folder may hold several grids' lines, to compare them in one table."""
    return " + ".join(dict.fromkeys(r["grid"] for r in rows))


def table_markdown(rows: list[dict], out: Path, diagnostics: list[dict]) -> str:
    gs = groups(rows)
    grid = grid_names(rows)
    default_distractors = {
        r["task"]: r["n_distractors"] for r in rows if r["setting"] in ("test", "training")
    }
    method_of = {g.label: g.method for g in gs}
    labels = _label_order({g.label for g in gs}, method_of)
    n_cells = len({r["cell"] for r in rows})
    lines = [
        f"# Grid '{grid}': results",
        "",
        f"{n_cells} cells, {len(rows)} results lines from `{out / results.RESULTS}`, "
        f"written {datetime.now():%Y-%m-%d %H:%M}.",
        "",
        "Each entry: mean score (targets in the goal / targets, the paper's success rate) on held-out "
        "layouts, pooled over seeds; `+- h` is the half-width of the 95% t-interval of the mean over "
        "training seeds (absent with one seed); `[low, high]` is the pooled episode-level 95% Wilson "
        "interval (conservative for fractional scores). *paper* is Table 1 of the POINT paper (human "
        "demos: 50 for MR-T1, 100 for the others; 3 seeds).",
    ]
    settings = list(dict.fromkeys(g.setting for g in gs))
    for setting in settings:
        sub = [g for g in gs if g.setting == setting]
        first = sub[0]
        what = {
            "test": "held-out test layouts",
            "training": "the dataset's own training layouts",
        }.get(first.layouts, first.layouts)
        title = f"## {setting}: {what}" + (
            f", {first.n_distractors} distractors" if setting.startswith("test_d") else ""
        )
        cols = [lab for lab in labels if any(g.label == lab for g in sub)]
        lines += [
            "",
            title,
            "",
            "| task | demos | " + " | ".join(_column(c, method_of) for c in cols) + " |",
        ]
        lines.append("|---|---|" + "---|" * len(cols))
        for task, demos, view in dict.fromkeys((g.task, g.demos, g.view) for g in sub):
            entries = []
            for lab in cols:
                found = [g for g in sub if (g.task, g.demos, g.view, g.label) == (task, demos, view, lab)]
                if not found:
                    entries.append("")
                    continue
                paper = _paper(found[0], default_distractors)
                note = f"; *paper {paper:.2f}*" if paper is not None else ""
                entries.append(cell_text(found[0]) + note)
            shown = f"{task} ({view})" if len({g.view for g in gs}) > 1 else task
            lines.append(f"| {shown} | {demos} | " + " | ".join(entries) + " |")
    lines += paired_markdown(gs)
    lines += validation_markdown(gs)
    lines += diagnostics_markdown(diagnostics)
    lines += ["", "## Every group", ""]
    lines.append(
        "| task | demos | view | regularizer or policy | setting | seeds | episodes | success | mean score "
        "| progress | train acc. | D acc. | checkpoint steps | train s (uncut runs) | eval s | device |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for g in gs:
        fields = [g.task, g.demos, g.view, g.name, g.setting, ",".join(map(str, g.seeds))]
        fields += [sum(r["n_episodes"] for r in g.rows), _fmt(g.mean("success")), _fmt(g.mean(METRIC))]
        fields += [_fmt(g.mean("mean_progress")), _fmt(g.mean("train_acc"), 3), _fmt(g.mean("disc_acc"), 3)]
        uncut = [r for r in g.rows if not r.get("train_resumed")]  # a resumed run's train_s is its last part
        fields += [",".join(str(r["checkpoint_step"]) for r in g.rows), _fmt(g.mean("train_s", uncut), 0)]
        fields += [_fmt(g.mean("eval_s"), 0), g.rows[0]["device_name"]]
        lines.append("| " + " | ".join(map(str, fields)) + " |")
    return "\n".join(lines) + "\n"


def _comparisons(sub: list[Group]) -> list[tuple[Group, Group]]:
    """(A, B) pairs to subtract: every method against vanilla, POINT against every other baseline, and
    every POINT variant against POINT at the paper's settings."""
    vanilla = next((g for g in sub if g.label == "none"), None)
    paper_point = next((g for g in sub if g.label == "point"), None)
    pairs = [(g, vanilla) for g in sub if vanilla is not None and g is not vanilla]
    pairs += [(a, b) for a in sub if a.method == "point" for b in sub
              if b.method not in ("point", "none") and b.policy == POINT_BC]  # fmt: skip
    pairs += [(a, paper_point) for a in sub
              if paper_point is not None and a.method == "point" and a is not paper_point]  # fmt: skip
    return pairs


def _paired_row(where: str, setting: str, name: str, seeds: str, diffs: list[float]) -> str:
    interval = t_interval(diffs)
    mean = sum(diffs) / len(diffs)
    spread = f" ({interval.low:+.3f} to {interval.high:+.3f})" if interval else ""
    per_seed = ", ".join(f"{d:+.3f}" for d in diffs)
    return f"| {where} | {setting} | {name} | {seeds} | {per_seed} | {mean:+.3f}{spread} |"


def paired_markdown(gs: list[Group]) -> list[str]:
    """Differences seed by seed (the same demos and training seed on both sides), with the 95% t-interval
    of their mean: what a claim 'A beats B' rests on. Tasks are also pooled, pairing seed with seed."""
    held_out = [g for g in gs if g.layouts == "test"]
    method_of = {g.label: g.method for g in gs}
    rows, pooled = [], defaultdict(list)
    for task, demos, view, setting in dict.fromkeys((g.task, g.demos, g.view, g.setting) for g in held_out):
        sub = [g for g in held_out if (g.task, g.demos, g.view, g.setting) == (task, demos, view, setting)]
        for a, b in _comparisons(sub):
            score_b = {r["seed"]: r[METRIC] for r in b.rows}
            paired = [r for r in a.rows if r["seed"] in score_b]
            if not paired:
                continue
            diffs = [r[METRIC] - score_b[r["seed"]] for r in paired]
            name = f"{_column(a.label, method_of)} - {_column(b.label, method_of)}"
            seeds = ",".join(str(r["seed"]) for r in paired)
            rows.append(_paired_row(f"{task} ({view}, {demos} demos)", setting, name, seeds, diffs))
            pooled[(setting, name)].append(diffs)
    if not rows:
        return []
    lines = [
        "",
        "## paired: differences seed by seed",
        "",
        "Mean score of A minus B on the same held-out layouts, per training seed (both trained on the same "
        "demos with the same seed); the mean difference with its 95% t-interval over seeds. *all* pools "
        "the tasks' pairs.",
        "",
        "| task | setting | A - B | seeds | per seed | mean (95% t-interval) |",
        "|---|---|---|---|---|---|",
        *rows,
    ]
    for (setting, name), per_task in pooled.items():
        if len(per_task) > 1:
            diffs = [d for task_diffs in per_task for d in task_diffs]
            pairs = f"{len(diffs)} pairs, {len(per_task)} tasks"
            lines.append(_paired_row("all", setting, name, pairs, diffs))
    return lines


def diagnostics_markdown(lines: list[dict]) -> list[str]:
    """`diagnose`'s figures, mean over seeds: how much position each method's features hold."""
    if not lines:
        return []
    summary = mean_over_seeds(lines)
    objects = sorted({o for s in summary.values() for o in s["r2"]}, key=lambda o: (o[0] != "t", o))
    text = [
        "",
        f"## Diagnostics (`diagnose`: {lines[0]['episodes']} expert episodes on validation layouts)",
        "",
        "Held-out R^2 of each object's position (in the camera's frame) from the encoder feature, MINE "
        "bits of the targets' position, and BC accuracy on the same frames; mean over seeds.",
        "",
        "| task | view | method | checkpoint | seeds | " + " | ".join(f"R^2 {o}" for o in objects)
        + " | MINE bits | BC acc. |",
        "|---|---|---|---|---|" + "---|" * (len(objects) + 2),
    ]  # fmt: skip
    for (task, view, label, kind), s in sorted(summary.items()):
        fields = [task, view, label, kind, ",".join(map(str, s["seeds"]))]
        fields += [_fmt(s["r2"].get(o)) for o in objects] + [_fmt(s["mine_bits"]), _fmt(s["bc_accuracy"], 3)]
        text.append("| " + " | ".join(fields) + " |")
    return text


def validation_markdown(gs: list[Group]) -> list[str]:
    """Mean validation score over seeds at each saved step, for cells whose checkpoint was chosen on
    validation layouts: the only scores on which a setting (view, stack, lambda, loss) may be chosen."""
    cells: dict[tuple, dict[str, dict]] = defaultdict(dict)  # one row per cell: every setting has its curve
    for g in gs:
        if g.layouts == "test" and all(r.get("validation") for r in g.rows):
            cells[(g.task, g.demos, g.view, g.label, g.name)].update({r["cell"]: r for r in g.rows})
    if not cells:
        return []
    lines = [
        "",
        "## validation: what settings are chosen on",
        "",
        "Mean score on the validation layouts (never the test layouts), mean over seeds, at each saved "
        "checkpoint; *chosen* is the checkpoint each seed kept.",
        "",
        "| task | demos | view | regularizer or policy | seeds | chosen | by step |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, by_cell in cells.items():
        rows = sorted(by_cell.values(), key=lambda r: r["seed"])
        steps = sorted({int(step) for r in rows for step in r["validation"]})
        by_step = [sum(r["validation"][str(step)]["mean_score"] for r in rows) / len(rows) for step in steps]
        kept = sum(r["validation"][str(r["checkpoint_step"])]["mean_score"] for r in rows) / len(rows)
        curve = ", ".join(f"{step}: {v:.2f}" for step, v in zip(steps, by_step, strict=True))
        seeds = ",".join(str(r["seed"]) for r in rows)
        task, demos, view, _, name = key
        lines.append(f"| {task} | {demos} | {view} | {name} | {seeds} | {kept:.2f} | {curve} |")
    return lines


def _column(label: str, method_of: dict[str, str]) -> str:
    """`POINT`, `POINT (label)`, `ACT`: the paper's name of a regularizer, or a policy's title."""
    method = method_of[label]
    name = POLICIES[method].title if method in POLICIES else PAPER_NAMES.get(method, label)
    return name if label == method else f"{name} ({label})"


def _error_bar(g: Group) -> tuple[float, float, float]:
    """(mean, lower error, upper error): the seeds' t-interval where there are seeds, else Wilson's."""
    interval = g.over_seeds() or g.pooled()
    mean = g.pooled().mean
    return mean, max(0.0, mean - interval.low), max(0.0, interval.high - mean)


def bar_chart(rows: list[dict], path: Path, setting: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gs = [g for g in groups(rows) if g.setting == setting]
    method_of = {g.label: g.method for g in gs}
    labels = _label_order({g.label for g in gs}, method_of)
    rows_ = list(dict.fromkeys((g.task, g.demos) for g in gs))
    width = 0.8 / len(labels)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(rows_) * len(labels) * 0.5 + 2), 4.2))
    for j, lab in enumerate(labels):
        xs, means, errors, papers = [], [], [[], []], []
        for i, (task, demos) in enumerate(rows_):
            found = [g for g in gs if (g.task, g.demos, g.label) == (task, demos, lab)]
            if not found:
                continue
            mean, low, high = _error_bar(found[0])
            xs.append(i + (j - (len(labels) - 1) / 2) * width)
            means.append(mean)
            errors[0].append(low)
            errors[1].append(high)
            papers.append(PAPER_TABLE1.get(task, {}).get(found[0].regularizer))
        ax.bar(xs, means, width, yerr=errors, capsize=3, label=_column(lab, method_of))
        paper_x = [x for x, p in zip(xs, papers, strict=True) if p is not None]
        if paper_x and setting == "test":
            ax.scatter(
                paper_x, [p for p in papers if p is not None], marker="_", color="black", s=120, zorder=3
            )
    ax.set_xticks(range(len(rows_)), [f"{t}\n{d} demos" for t, d in rows_])
    ax.set_ylabel("mean score (held-out layouts)")
    ax.set_ylim(0, 1)
    ax.set_title(
        f"{grid_names(rows)}: {setting}\n(error bars: 95% interval; dashes: the paper's Table 1)", fontsize=9
    )
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def line_figure(points: dict[str, list[tuple[float, Group]]], path: Path, xlabel: str, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for label, series in points.items():
        series = sorted(series, key=lambda p: p[0])
        bars = [_error_bar(g) for _, g in series]
        ax.errorbar(
            [x for x, _ in series],
            [b[0] for b in bars],
            yerr=[[b[1] for b in bars], [b[2] for b in bars]],
            marker="o",
            capsize=3,
            label=label,
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("mean score (held-out layouts)")
    ax.set_ylim(0, 1)
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def disc_curve_figure(rows: list[dict], path: Path) -> Path | None:
    """D's accuracy over training, one line per cell that has it (POINT after its warm-up), against
    chance: a regularizer that works drives D towards 0.5. None when no cell has a curve."""
    curves = {r["cell"]: r for r in rows if r.get("disc_acc_curve")}
    if not curves:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = sorted({(r["task"], r["label"]) for r in curves.values()})
    # Ten colours, then the same ten dashed, dotted, ...: a levers grid has more settings than colours.
    styles = {key: (f"C{i % 10}", ("-", "--", ":", "-.")[i // 10 % 4]) for i, key in enumerate(series)}
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    labelled = set()
    for _, r in sorted(curves.items()):
        key = (r["task"], r["label"])
        steps, accs = zip(*r["disc_acc_curve"], strict=True)
        colour, style = styles[key]
        label = None if key in labelled else f"{r['task']} {r['label']}"
        ax.plot(steps, accs, lw=1.2, color=colour, ls=style, label=label)
        labelled.add(key)
    ax.axhline(0.5, color="black", ls="--", lw=0.8, label="chance")
    ax.set_xlabel("training step")
    ax.set_ylabel("discriminator accuracy")
    ax.set_ylim(0.4, 1.0)
    ax.set_title(f"{grid_names(rows)}: D's accuracy during training (one line per seed)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the curves, not on them
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def _target_r2(line: dict) -> float | None:
    """The probe's R^2 of the targets' positions (mean over targets): what POINT is meant to remove."""
    values = [v for k, v in line["r2"].items() if k.startswith("target") and v is not None]
    return sum(values) / len(values) if values else None


def position_figure(rows: list[dict], lines: list[dict], path: Path, setting: str) -> Path | None:
    """Each diagnosed cell's held-out score against the position its features hold (at the chosen
    checkpoint): if position in the features is what keeps BC from generalising, the points fall to the
    right. Pearson's r per task in the title. None when fewer than two cells have both."""
    scores = {r["cell"]: r for r in rows if r["setting"] == setting}
    chosen = [line for line in lines if "chosen" in line["checkpoints"] and line.get("cell") in scores]
    points = [(scores[line["cell"]], x) for line in chosen if (x := _target_r2(line)) is not None]
    if len(points) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = sorted({row["label"] for row, _ in points})
    tasks = sorted({row["task"] for row, _ in points})
    marker = {task: "osD^v"[i % 5] for i, task in enumerate(tasks)}
    # Ten colours, then the same ten hollow: a levers grid has more settings than colours.
    style = {label: {"color": f"C{i % 10}" if i < 10 else "none", "edgecolors": f"C{i % 10}"}
             for i, label in enumerate(labels)}  # fmt: skip
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for row, x in points:
        ax.scatter(x, row[METRIC], marker=marker[row["task"]], s=36, **style[row["label"]])
    for label in labels:
        ax.scatter([], [], label=label, **style[label])
    r_text = []
    for task in tasks:
        xy = np.array([(x, row[METRIC]) for row, x in points if row["task"] == task])
        r = f"{np.corrcoef(xy.T)[0, 1]:+.2f}" if len(xy) > 2 and xy.std(axis=0).all() else "-"
        r_text.append(f"{task} ({marker[task]}): r = {r}, {len(xy)} cells")
    ax.set_xlabel("R^2 of the target's position from the features (chosen checkpoint)")
    ax.set_ylabel(f"mean score ({setting} layouts)")
    ax.set_ylim(0, 1)
    ax.set_title(f"{grid_names(rows)}: does position in the features predict the score?\n"
                 + "; ".join(r_text), fontsize=8)  # fmt: skip
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def write_report(out: Path) -> list[Path]:
    rows = results.read(out)
    if not rows:
        raise ReportError(f"{out / results.RESULTS}: no results yet (run the grid first)")
    written = [out / "table.md"]
    diagnostics = results.read(out, DIAGNOSTICS)
    written[0].write_text(table_markdown(rows, out, diagnostics))
    gs = groups(rows)
    main_setting = "test" if any(g.setting == "test" for g in gs) else gs[0].setting
    written.append(bar_chart(rows, out / "table.png", main_setting))
    by_run: dict[tuple, list] = defaultdict(list)
    for g in gs:  # `test` at the task's own count, `test_d{k}` at the others
        if g.setting == "test" or g.setting.startswith("test_d"):
            by_run[(g.name, g.task, g.demos, g.view)].append((g.n_distractors, g))
    points = {f"{k[0]} ({k[1]})": p for k, p in by_run.items() if len({n for n, _ in p}) > 1}
    if points:
        written.append(line_figure(points, out / "distractors.png", "distractors at evaluation",
                                   "trained with the task's distractors (Figure 5)"))  # fmt: skip
    test_groups = [g for g in gs if g.setting == main_setting]
    if any(len({g.demos for g in test_groups if g.task == t}) > 1 for t in {g.task for g in test_groups}):
        most = {t: max(g.demos for g in test_groups if g.task == t) for t in {g.task for g in test_groups}}
        points = defaultdict(list)
        for g in test_groups:
            points[f"{g.name} ({g.task})"].append((100 * g.demos / most[g.task], g))
        written.append(line_figure(points, out / "data_size.png", "% of the demonstrations",
                                   "data size (Figure 6)"))  # fmt: skip
    if curve := disc_curve_figure(rows, out / "disc_acc.png"):
        written.append(curve)
    if scatter := position_figure(rows, diagnostics, out / "position.png", main_setting):
        written.append(scatter)
    return written
