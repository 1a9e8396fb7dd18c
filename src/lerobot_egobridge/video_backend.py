"""One line, not a traceback, when LeRobot's default video decoder cannot load.

LeRobot picks torchcodec when it imports and falls back to pyav otherwise, logging the whole
loader traceback (~80 lines) each time a dataset opens. A filter on that logger turns it into one
line that names the decoder, the fallback and the fix, said once per process.
"""

from __future__ import annotations

import logging

LOGGER = "lerobot.utils.import_utils"
MESSAGE = (
    "torchcodec cannot be loaded (usually: FFmpeg's shared libraries are missing), so video is decoded with "
    "pyav (about 2x slower); ./dev.sh setup installs them on Debian 12 (libavcodec59 and friends)"
)


class _OneLineFallback(logging.Filter):
    def __init__(self) -> None:
        super().__init__()
        self.said = False

    def filter(self, record: logging.LogRecord) -> bool:
        if "'torchcodec' is installed but cannot be loaded" not in str(record.msg):
            return True
        if self.said:
            return False
        self.said = True
        record.msg, record.args, record.exc_info = MESSAGE, (), None
        return True


def install() -> None:
    """Idempotent: the plugin calls it at import."""
    logger = logging.getLogger(LOGGER)
    if not any(isinstance(f, _OneLineFallback) for f in logger.filters):
        logger.addFilter(_OneLineFallback())
