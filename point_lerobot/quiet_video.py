"""Keeps torchcodec's load failure to one line. Without FFmpeg 4-8 shared libraries LeRobot 0.6.1 logs
torchcodec's whole error (about 110 lines of `OSError` tracebacks) each time it picks a video decoder, twice
per `lerobot-train`, and then decodes video with PyAV; PNG datasets need no decoder at all."""

import logging

LEROBOT_LOGGER = "lerobot.utils.import_utils"  # where `get_safe_default_video_backend` logs the failure
FALLBACK_WARNING = "'torchcodec' is installed but cannot be loaded"
ONE_LINE = (
    "torchcodec cannot load (no FFmpeg 4-8 shared libraries found), so LeRobot decodes video with PyAV; "
    "image (PNG) datasets need no decoder"
)


class TorchcodecFallbackFilter(logging.Filter):
    """Replaces LeRobot's torchcodec fallback warning by `ONE_LINE`, once per process; every other record
    passes unchanged. The fallback itself (PyAV) is LeRobot's and stays as it is."""

    def __init__(self) -> None:
        super().__init__()
        self.said = False

    def filter(self, record: logging.LogRecord) -> bool:
        if FALLBACK_WARNING not in str(record.msg):
            return True
        if self.said:
            return False
        self.said = True
        record.msg, record.args, record.exc_info = ONE_LINE, (), None
        return True


def quiet_torchcodec() -> None:
    """Install the filter on LeRobot's logger (idempotent). Logger filters outlive LeRobot's
    `init_logging`, which replaces the root handlers only, so importing the plugin early is enough."""
    logger = logging.getLogger(LEROBOT_LOGGER)
    if not any(isinstance(f, TorchcodecFallbackFilter) for f in logger.filters):
        logger.addFilter(TorchcodecFallbackFilter())
