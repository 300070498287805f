"""PNG of the spatial generalisation results: success and progress per run on unseen and training layouts,
and D's accuracy over training. Usage: python benchmarks/plot_spatial_generalisation.py RESULTS.jsonl
[more.jsonl] --out results.png"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(paths: list[Path]) -> list[dict]:
    return [json.loads(line) for p in paths for line in p.read_text().splitlines() if line.strip()]


def plot(records: list[dict], out: Path) -> Path:
    runs = sorted({(r["task"], r["demos"], r["regularizer"], r["seed"]) for r in records})
    labels = [f"{t}\n{d} demos\n{reg} s{s}" for t, d, reg, s in runs]
    fig, (ax_s, ax_p, ax_d) = plt.subplots(1, 3, figsize=(17, 4.8))
    width = 0.38
    x = np.arange(len(runs))
    for offset, split in ((-width / 2, "unseen layouts"), (width / 2, "training layouts")):
        for ax, key in ((ax_s, "success"), (ax_p, "progress")):
            values = [
                next(
                    (
                        r[key]
                        for r in records
                        if (r["task"], r["demos"], r["regularizer"], r["seed"]) == run
                        and r["figure"] == split
                    ),
                    np.nan,
                )
                for run in runs
            ]
            ax.bar(x + offset, values, width, label=split)
    for ax, title in ((ax_s, "success rate"), (ax_p, "progress (closed distance)")):
        ax.set_xticks(x, labels, fontsize=7)
        ax.set_title(title)
        ax.set_ylim(0, 1)
        ax.legend(fontsize=8)
    for r in records:
        if r["figure"] == "disc_acc" and r["curve"]:
            steps, acc = zip(*r["curve"], strict=True)
            ax_d.plot(steps, acc, label=f"{r['task']} {r['demos']} demos s{r['seed']}")
    ax_d.axhline(0.5, color="grey", linestyle="--", linewidth=1)
    ax_d.set_title("POINT: discriminator accuracy over training")
    ax_d.set_xlabel("training step")
    ax_d.set_ylim(0.4, 1.0)
    ax_d.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("results", nargs="+", type=Path)
    p.add_argument("--out", type=Path, default=Path("spatial_generalisation.png"))
    args = p.parse_args()
    print(f"wrote {plot(load(args.results), args.out)}")


if __name__ == "__main__":
    main()
