"""`lerobot train policy=point_bc env=magical steps=2000`: the short form users asked for.

LeRobot 0.6.1 parses draccus flags only (`--policy.type=point_bc`); this front door translates
`key=value` words into those flags, prints the long command it runs, and hands over to LeRobot's script.
"""

import os
import shutil
import sys
from pathlib import Path

CHOICE_KEYS = ("policy", "env", "robot", "teleop")
"""Config fields that are draccus choice registries: `policy=act` means `--policy.type=act`."""
COMMANDS = ("train", "eval", "record", "replay", "teleoperate", "rollout", "info", "edit-dataset")
USAGE = f"""usage: lerobot COMMAND [key=value ...] [--flag=value ...]

Runs lerobot-COMMAND with each `key=value` word translated into LeRobot's draccus flag:
  policy=point_bc      -> --policy.type=point_bc   (also env=, robot=, teleop=)
  env.task=MR-T1-v0    -> --env.task=MR-T1-v0
  steps=2000           -> --steps=2000
  dataset.root=DIR     -> --dataset.root=DIR, plus --dataset.repo_id=local/<DIR name> when none is given
Words that already start with `--` pass through unchanged. The translated command is printed first.

commands: {", ".join(COMMANDS)}
example:  lerobot train policy=point_bc dataset.root=data/mr_t1 env=magical env.task=MR-T1-v0 steps=2000
"""


def translate(words: list[str]) -> list[str]:
    """key=value words -> draccus flags, in order."""
    flags: list[str] = []
    for word in words:
        if word.startswith("-"):
            flags.append(word)
            continue
        key, sep, value = word.partition("=")
        if not sep or not key:
            raise ValueError(f"expected key=value or --flag=value, got {word!r}")
        flags.append(f"--{key}.type={value}" if key in CHOICE_KEYS else f"--{key}={value}")
    keys = {f.split("=", 1)[0] for f in flags}
    root = next((f.split("=", 1)[1] for f in flags if f.startswith("--dataset.root=")), None)
    if root is not None and "--dataset.repo_id" not in keys:
        flags.append(f"--dataset.repo_id=local/{Path(root).name}")
    return flags


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE, end="")
        sys.exit(0 if argv else 2)
    command, words = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"error: unknown command {command!r}; commands: {', '.join(COMMANDS)}", file=sys.stderr)
        sys.exit(2)
    try:
        flags = translate(words)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    script = Path(sys.executable).with_name(f"lerobot-{command}")
    program = str(script) if script.exists() else shutil.which(f"lerobot-{command}")
    if program is None:
        print(f"error: lerobot-{command} is not installed next to {sys.executable}", file=sys.stderr)
        sys.exit(2)
    print(" ".join([f"lerobot-{command}", *flags]), file=sys.stderr, flush=True)
    # OpenMP threads spin-wait by default; on a small shared CPU that made training steps 20x slower.
    os.environ.setdefault("OMP_NUM_THREADS", str(os.cpu_count() or 1))
    os.execv(program, [program, *flags])
