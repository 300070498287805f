"""Shared by the command-line programs: one `error: ...` line and exit code 2 for problems a user can fix."""

import os
import sys
from collections.abc import Callable

EXIT_ERROR, EXIT_INTERRUPTED = 2, 130


def run(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    from point_lerobot.data.errors import DataError

    try:
        return main(argv)
    except DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("interrupted: everything kept so far is saved", file=sys.stderr)
        return EXIT_INTERRUPTED


def quiet_environment() -> None:
    """Before LeRobot is imported: no torchcodec probe tracebacks, no sound card needed."""
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
