"""One cell from start to results, the same function on every backend: train (or resume from the last
checkpoint), choose the checkpoint (last, or best on validation layouts), evaluate each setting on
held-out test layouts, and append each results line as soon as it is known."""

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from point_lerobot import seeds
from point_lerobot.envs.episode_log import read_episode_log
from point_lerobot.experiments import catalog, commands, results
from point_lerobot.experiments.grid import Cell, Dataset, EvalSetting
from point_lerobot.train_flags import fast_train_flags

SETPRIV = shutil.which("setpriv")
"""util-linux: commands get SIGTERM when the process that started them dies (a killed driver leaves no
training running behind it)."""


class CellError(RuntimeError):
    """A cell's command failed; the message names the cell and the log to read."""


def say(message: str) -> None:
    """One progress line, clear of the progress bar (tqdm.write), forwarded by Ray from its workers."""
    from tqdm import tqdm

    tqdm.write(f"[{datetime.now():%H:%M:%S}] {message}")
    sys.stdout.flush()


def command_env(threads: int) -> dict[str, str]:
    return {"HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": str(threads), "TOKENIZERS_PARALLELISM": "false"}


_running: set[subprocess.Popen] = set()
_running_lock = threading.Lock()
_stopping = threading.Event()


def stop_commands() -> None:
    """SIGTERM to every command the cells are running, and none started after (until `allow_commands`):
    an interrupted run's worker threads wait on their commands, which would otherwise run on to the end."""
    _stopping.set()
    with _running_lock:
        for process in _running:
            process.terminate()


def allow_commands() -> None:
    _stopping.clear()


def run_command(cmd: list[str], log: Path, threads: int, what: str, append: bool = False) -> float:
    """Runs one command with its output in `log`; -> wall seconds. Raises CellError on failure."""
    env = os.environ | command_env(threads) | {"SDL_AUDIODRIVER": "dummy", "SDL_VIDEODRIVER": "dummy"}
    prefix = [SETPRIV, "--pdeathsig", "TERM", "--"] if SETPRIV else []
    start = time.perf_counter()
    with open(log, "a" if append else "w") as f:
        f.write(f"$ {' '.join(cmd)}\n")
        f.flush()
        with _running_lock:
            if _stopping.is_set():
                raise CellError(f"{what}: not started, the run was interrupted")
            process = subprocess.Popen(prefix + cmd, stdout=f, stderr=subprocess.STDOUT, env=env)
            _running.add(process)
        try:
            returncode = process.wait()
        finally:
            with _running_lock:
                _running.discard(process)
    if returncode:
        raise CellError(f"{what}: {Path(cmd[0]).name} failed (exit {returncode}); see {log}")
    return time.perf_counter() - start


def dataset_paths(out: Path, dataset: Dataset) -> tuple[Path, Path]:
    """(dataset root, JSON list of its recorded layout seeds: written when the collection is complete)."""
    root = out / "data" / dataset.key
    return root, root.with_name(root.name + ".seeds.json")


def collect(out: Path, dataset: Dataset, threads: int) -> Path:
    """Collects a dataset unless it is complete; a collection cut off starts again from scratch."""
    from point_lerobot.data.recorder import recorded_seeds

    root, seeds_file = dataset_paths(out, dataset)
    if seeds_file.is_file():
        return root
    shutil.rmtree(root, ignore_errors=True)
    root.parent.mkdir(parents=True, exist_ok=True)
    log = root.with_name(root.name + ".log")
    say(f"collecting {dataset.key}")
    run_command(commands.collect_command(dataset, root, threads), log, threads, f"dataset {dataset.key}")
    recorded = recorded_seeds(root, commands.REPO_ID_PREFIX + root.name)
    if len(recorded) != dataset.demos:
        raise CellError(f"dataset {dataset.key}: {len(recorded)} episodes recorded, {dataset.demos} wanted")
    seeds_file.write_text(json.dumps(recorded))
    return root


def resolve_device(device: str) -> tuple[str, str]:
    """(device for --policy.device, a name for the results): "auto" is cuda when torch sees a GPU."""
    import torch

    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda":
        return device, torch.cuda.get_device_name(0)
    return device, cpu_name()


def cpu_name() -> str:
    """The CPU model and core count, for result lines and benchmark figures."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return f"cpu: {line.split(':', 1)[1].strip()}, {os.cpu_count()} cores"
    except OSError:
        pass
    return f"cpu: {os.cpu_count()} cores"


def saved_checkpoints(train_dir: Path) -> dict[int, Path]:
    """Step -> `pretrained_model` folder of each checkpoint lerobot-train saved in `train_dir`, by step."""
    folder = train_dir / "checkpoints"
    if not folder.is_dir():
        return {}
    found = {}
    for path in folder.iterdir():
        if path.name.isdigit() and (path / "pretrained_model").is_dir():
            found[int(path.name)] = path / "pretrained_model"
    return dict(sorted(found.items()))


class CellRun:
    """The folder `DIR/cells/<id>/` of one cell and what was decided in it."""

    def __init__(self, out: Path, cell: Cell, threads: int):
        self.out, self.cell, self.threads = out, cell, threads
        self.dir = out / "cells" / cell.id
        self.train_dir = self.dir / "train"
        self.root, self.seeds_file = dataset_paths(out, cell.dataset)
        self.lines: list[str | list[str]] = []

    def write_commands(self) -> None:
        text = commands.shell_script(command_env(self.threads), self.lines)
        (self.dir / "commands.sh").write_text(text)

    def note(self, line: str | list[str]) -> None:
        self.lines.append(line)
        self.write_commands()

    def run(self) -> list[dict]:
        """Everything the cell still lacks; -> the results lines written by this call (the caller prints
        the end line: Ray may drop a worker's last lines when the run ends)."""
        cell = self.cell
        self.dir.mkdir(parents=True, exist_ok=True)
        earlier = [r for r in results.read(self.out) if r.get("cell") == cell.id]
        done = {r["setting"] for r in earlier}
        todo = [s for s in cell.evals if s.name not in done]
        if not todo:
            return []
        say(f"start {cell.id}")
        devices = resolve_device(cell.train.device)
        device = devices[0]
        self.note(f"dataset (shared by every cell that trains on it; skip when {self.root} exists)")
        self.note(commands.collect_command(cell.dataset, self.root, self.threads))
        train_s, resumed = self.train(device)
        step, checkpoint = self.choose_checkpoint(device)
        train_log = (self.dir / "train.log").read_text()
        accuracy, disc_accuracy = results.training_accuracies(train_log)
        disc_curve = results.disc_acc_curve(train_log, cell.train.steps, cell.train.log_freq)
        validation = self.validation_curve()
        self.check_same_model(earlier, step, accuracy, validation)
        written = []
        for setting in todo:
            metrics, eval_s = self.evaluate(checkpoint, device, setting)
            row = self.row(setting, metrics, step, accuracy, disc_accuracy, train_s, eval_s, *devices)
            row["train_resumed"] = resumed  # then train_s is the last segment's time only
            row["validation"] = validation  # what chose the checkpoint: the only scores a choice may read
            row["disc_acc_curve"] = disc_curve
            results.append(self.out, row)
            written.append(row)
        return written

    def check_same_model(
        self, earlier: list[dict], step: int, accuracy: float | None, validation: dict | None
    ) -> None:
        """A cell's later evaluations must be of the model its recorded rows came from. When its folder was
        lost and it was trained again (deterministic on one machine), the training accuracy, the chosen
        step and the validation scores must come back to the digit; otherwise its rows would mix models."""
        if not earlier:
            return
        new = {"checkpoint_step": step, "train_acc": accuracy, "validation": validation}
        old = {key: earlier[-1][key] for key in new if key in earlier[-1]}
        if any(old[k] != new[k] for k in old):
            differs = ", ".join(f"{k} {old[k]!r} -> {new[k]!r}" for k in old if old[k] != new[k])
            raise CellError(
                f"cell {self.cell.id}: its model is not the one its recorded rows in "
                f"{self.out / results.RESULTS} came from ({differs}); its new evaluations would mix two "
                "models: move those rows out of that file to run the cell whole again"
            )

    def train(self, device: str) -> tuple[float, bool]:
        """-> (seconds of the training run that finished, whether it resumed a cut-off one)."""
        fresh = commands.train_command(self.cell, self.root, self.train_dir, device)
        self.note("training")
        self.note(fresh)
        marker = self.dir / "train_done.json"
        if marker.is_file():
            done = json.loads(marker.read_text())
            return done["train_s"], done.get("resumed", False)
        log = self.dir / "train.log"
        last = self.train_dir / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
        resumed = last.is_file()
        if resumed:
            cmd = commands.resume_command(self.train_dir)
            self.note("cut off before; resumed from its last checkpoint with:")
            self.note(cmd)
            say(f"resuming {self.cell.id} from {last.parent.parent.name}")
            seconds = run_command(cmd, log, self.threads, f"cell {self.cell.id}", append=True)
        else:
            shutil.rmtree(self.train_dir, ignore_errors=True)
            seconds = run_command(fresh, log, self.threads, f"cell {self.cell.id}")
        marker.write_text(json.dumps({"train_s": round(seconds, 1), "resumed": resumed}))
        return round(seconds, 1), resumed

    def eligible_steps(self, steps: list[int]) -> list[int]:
        """The checkpoints a `best-val` choice may take: for POINT, only those saved after its warm-up, which
        are plain BC (a POINT cell's step-1000 checkpoint is its vanilla twin's, weight for weight); the
        last one where none is."""
        cell = self.cell
        if cell.policy != catalog.POINT_BC or cell.regularizer.name != "point":
            return steps
        warmup = cell.overrides.get(
            "point_warmup_steps", catalog.policy_defaults(catalog.POINT_BC)["point_warmup_steps"]
        )
        return [s for s in steps if s > warmup] or steps[-1:]

    def choose_checkpoint(self, device: str) -> tuple[int, Path]:
        """The last checkpoint, or the best of the eligible ones on validation layouts (mean score, then
        progress, then the later step); never chosen on test layouts. Validation scores are kept in
        checkpoint.json, so a rerun re-applies the rule to them without playing them again."""
        found = saved_checkpoints(self.train_dir)
        if self.cell.train.checkpoint == "last":
            step = max(found)
            return step, found[step]
        chosen = self.dir / "checkpoint.json"
        n = self.cell.eval.validation_episodes
        if chosen.is_file():
            scores = {int(step): m for step, m in json.loads(chosen.read_text())["validation"].items()}
        else:
            scores = {}
            for step, path in found.items():
                setting = EvalSetting(f"val_{step}", "validation", n)
                scores[step], _ = self.evaluate(path, device, setting)
        eligible = self.eligible_steps(sorted(scores))
        best = max(eligible, key=lambda s: (scores[s]["mean_score"], scores[s]["mean_progress"], s))
        record = {"step": best, "eligible": eligible, "validation": {str(s): m for s, m in scores.items()}}
        if not chosen.is_file() or json.loads(chosen.read_text()) != record:
            chosen.write_text(json.dumps(record, indent=1))
            self.note(f"checkpoint chosen on {n} validation layouts: step {best} (of {eligible})")
        return best, found[best]

    def validation_curve(self) -> dict[str, dict] | None:
        """Step -> mean score and success on the validation layouts, for `best-val` cells; None for `last`.
        Settings (view, stack, lambda, ...) are chosen on these, never on test layouts."""
        chosen = self.dir / "checkpoint.json"
        if not chosen.is_file():
            return None
        scores = json.loads(chosen.read_text())["validation"]
        keep = ("mean_score", "success", "n_episodes")
        return {step: {k: m[k] for k in keep} for step, m in scores.items()}

    def evaluate(self, checkpoint: Path, device: str, setting: EvalSetting) -> tuple[dict, float]:
        folder = self.dir / ("val" if setting.layouts == "validation" else "eval") / setting.name
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        layouts = self.seeds_file if setting.layouts == "training" else None
        first = seeds.VALIDATION.start if setting.layouts == "validation" else seeds.TEST.start
        cmd = commands.eval_command(self.cell, checkpoint, device, setting, folder, layouts, first)
        self.note(f"evaluation: {setting.name}")
        self.note(cmd)
        seconds = run_command(cmd, folder / "eval.log", self.threads, f"cell {self.cell.id}")
        episodes = read_episode_log(folder / "episodes.jsonl")
        played = sorted(e["seed"] for e in episodes)
        if setting.layouts == "training":
            expected = list(range(seeds.LEROBOT_EVAL_SEED, seeds.LEROBOT_EVAL_SEED + setting.episodes))
        else:
            expected = list(range(first, first + setting.episodes))
            allowed = seeds.VALIDATION if setting.layouts == "validation" else seeds.TEST
            dataset_seeds = json.loads(self.seeds_file.read_text())
            seeds.assert_held_out(played, dataset_seeds, allowed, f"cell {self.cell.id} {setting.name}")
        if played != expected:
            raise CellError(
                f"cell {self.cell.id} {setting.name}: the episode log holds seeds {played[:3]}... "
                f"({len(played)} episodes), {setting.episodes} from {expected[0]} were wanted; see {folder}"
            )
        n = len(episodes)
        metrics = {
            "n_episodes": n,
            "successes": sum(bool(e["is_success"]) for e in episodes),
            "success": round(sum(bool(e["is_success"]) for e in episodes) / n, 4),
            "mean_score": round(sum(e["score"] for e in episodes) / n, 4),
            "mean_progress": round(sum(e["progress"] for e in episodes) / n, 4),
        }
        return metrics, round(seconds, 1)

    def row(
        self,
        setting: EvalSetting,
        metrics: dict,
        step: int,
        accuracy: float | None,
        disc_accuracy: float | None,
        train_s: float,
        eval_s: float,
        device: str,
        device_name: str,
    ) -> dict:
        c, d = self.cell, self.cell.dataset
        return {
            "grid": c.grid,
            "cell": c.id,
            "task": d.task,
            "policy": c.policy,
            "regularizer": c.regularizer.name if c.policy == catalog.POINT_BC else None,
            "label": c.regularizer.tag,
            "overrides": c.overrides,
            "seed": c.seed,
            "demos": d.demos,
            "noise": d.noise,
            "data_seed": d.seed,
            "view": d.view,
            "image_size": d.image_size,
            "steps": c.train.steps,
            "batch_size": c.train.batch_size,
            # what ran: the grid's `amp` asks for bf16 only where this machine runs it natively
            "amp": c.train.amp and "--policy.use_amp=true" in fast_train_flags(device),
            "setting": setting.name,
            "layouts": setting.layouts,
            "n_distractors": c.task.n_distractors if setting.n_distractors is None else setting.n_distractors,
            **metrics,
            "train_acc": accuracy,
            "disc_acc": disc_accuracy,
            "checkpoint": c.train.checkpoint,
            "checkpoint_step": step,
            "train_s": train_s,
            "eval_s": eval_s,
            "device": device,
            "device_name": device_name,
            "finished_at": datetime.now().isoformat(timespec="seconds"),
        }


def summary(rows: list[dict]) -> str:
    if not rows:
        return "already done"
    return ", ".join(f"{r['setting']} success {r['success']:.2f} score {r['mean_score']:.2f}" for r in rows)


def run_cell(out: Path, cell: Cell, threads: int) -> tuple[list[dict], float]:
    """The backends' task: runs what the cell still lacks, -> (its new results lines, wall seconds)."""
    start = time.perf_counter()
    return CellRun(out, cell, threads).run(), time.perf_counter() - start
