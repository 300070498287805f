"""Ctrl-C and SIGTERM become `KeyboardInterrupt` so every collector's `finally` finalizes its dataset;
inside `critical()` (while an episode is being saved) the signal waits until the save is done."""

import contextlib
import signal
import threading
from collections.abc import Iterator


class GracefulSignals:
    def __init__(self):
        self._depth = 0
        self._pending: int | None = None
        self._previous: dict[int, object] = {}

    def _handle(self, signum, _frame) -> None:
        if self._depth:
            self._pending = signum
            return
        raise KeyboardInterrupt(signal.Signals(signum).name)

    def install(self) -> None:
        """Only the main thread may install handlers; elsewhere this does nothing."""
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self._handle)

    def uninstall(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    @contextlib.contextmanager
    def critical(self) -> Iterator[None]:
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
            if not self._depth and self._pending is not None:
                signum, self._pending = self._pending, None
                raise KeyboardInterrupt(signal.Signals(signum).name)
