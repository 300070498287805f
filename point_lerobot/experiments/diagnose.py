"""`diagnose DIR`: the position probe and MINE on every finished point_bc cell of DIR, at the checkpoint
validation chose (the model the table reports) and at the last one (the most training under the
penalty). One line per (cell, step) goes to DIR/diagnostics.jsonl the moment it is measured, so a rerun
measures only what is missing, and it can run beside a grid that is still training other cells.

Every cell of a task is shown the same frames: the scripted expert on the first EPISODES validation
layouts. Positions are those the cell's camera shows (the robot's frame for the egocentric view)."""

from pathlib import Path

import numpy as np
from tqdm import tqdm

from point_lerobot.experiments import results
from point_lerobot.experiments.catalog import POINT_BC
from point_lerobot.experiments.cell import saved_checkpoints, say
from point_lerobot.seeds import VALIDATION

DIAGNOSTICS = "diagnostics.jsonl"
MINE_OBJECT = "target"
"""MINE's X, as in the paper: every target's position."""


def todo(out: Path) -> list[tuple[dict, int, Path, list[str]]]:
    """(a results row of the cell, step, its checkpoint, what the step is: `chosen`, `last` or both) still
    to measure."""
    done = {(r["cell"], r["step"]) for r in results.read(out, DIAGNOSTICS)}
    cells = {r["cell"]: r for r in results.read(out) if r.get("policy", POINT_BC) == POINT_BC}
    pending = []
    for cell, row in cells.items():
        found = saved_checkpoints(out / "cells" / cell / "train")
        if not found:
            continue  # the cell's folder is gone (another machine): nothing to measure here
        kinds: dict[int, list[str]] = {row["checkpoint_step"]: ["chosen"]}
        kinds.setdefault(max(found), []).append("last")
        for step, kind in kinds.items():
            if (cell, step) not in done and step in found:
                pending.append((row, step, found[step], kind))
    return pending


def measure(checkpoint: Path, row: dict, episodes: int, mine_steps: int, device: str) -> dict:
    from point_lerobot.analysis.checkpoint import load_policy
    from point_lerobot.analysis.mine import estimate_mi
    from point_lerobot.analysis.position_probe import position_probe
    from point_lerobot.analysis.rollouts import collect_frames, select_positions

    policy, preprocessor = load_policy(checkpoint, device)
    seeds = list(range(VALIDATION.start, VALIDATION.start + episodes))
    frames = collect_frames(policy, preprocessor, row["task"], seeds, row["view"], progress=False)
    probe = position_probe(frames)
    camera = next(iter(frames.features))
    positions = select_positions(frames.camera_positions(camera), MINE_OBJECT)
    mine = estimate_mi(positions, frames.features[camera], frames.episodes, steps=mine_steps)
    return {
        "frame_of": frames.frame_of(camera),
        "r2": {name: v["mean"] for name, v in probe["r2"][camera].items()},
        "r2_arena": {name: v["mean"] for name, v in probe["r2_arena"].get(camera, {}).items()} or None,
        "mine_object": MINE_OBJECT,
        "mine_bits": round(mine["bits"], 4),
        "mine_bits_sem": round(mine["bits_sem"], 4),
        "mine_folds": mine["folds"],
        "bc_accuracy": round(frames.bc_accuracy, 4),
        "frames": frames.num_frames,
    }


def diagnose(out: Path, episodes: int = 100, mine_steps: int = 3000, device: str = "cpu") -> int:
    """-> the number of lines written."""
    import torch

    pending = todo(out)
    if not pending:
        say(f"nothing to diagnose in {out}: every finished point_bc cell is measured")
        return 0
    torch.set_num_threads(1)
    for row, step, checkpoint, kind in tqdm(pending, desc="diagnose", unit="checkpoint"):
        figures = measure(checkpoint, row, episodes, mine_steps, device)
        keys = ("grid", "cell", "task", "regularizer", "label", "overrides", "seed", "view", "disc_acc")
        line = {k: row.get(k) for k in keys} | {"step": step, "checkpoints": kind, "episodes": episodes}
        results.append(out, line | figures, DIAGNOSTICS)
        r2 = ", ".join(f"{k} {v:.2f}" for k, v in figures["r2"].items() if v is not None)
        mine = f"{figures['mine_bits']:.2f} ± {figures['mine_bits_sem']:.2f}"
        say(f"{row['cell']} step {step} ({', '.join(kind)}): R^2 {r2}; MINE {mine} bits")
    return len(pending)


def mean_over_seeds(lines: list[dict]) -> dict[tuple, dict]:
    """(task, view, label, chosen or last) -> mean R^2 per object, MINE bits, BC accuracy and the seeds."""
    grouped: dict[tuple, list[dict]] = {}
    for line in lines:
        for kind in line["checkpoints"]:
            grouped.setdefault((line["task"], line["view"], line["label"], kind), []).append(line)
    summary = {}
    for key, group in grouped.items():
        objects = {name for g in group for name in g["r2"]}
        summary[key] = {
            "r2": {o: _mean([g["r2"].get(o) for g in group]) for o in sorted(objects)},
            "mine_bits": _mean([g["mine_bits"] for g in group]),
            "bc_accuracy": _mean([g["bc_accuracy"] for g in group]),
            "seeds": sorted(g["seed"] for g in group),
        }
    return summary


def _mean(values: list[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None
