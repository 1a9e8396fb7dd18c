"""A good run prints no traceback: LeRobot's decoder fallback becomes one line, said once."""

from __future__ import annotations

import logging
import os
import subprocess

from conftest import BIN

from lerobot_egobridge import video_backend


def test_decoder_fallback_traceback_becomes_one_line_said_once(caplog):
    video_backend.install()
    video_backend.install()  # idempotent
    logger = logging.getLogger(video_backend.LOGGER)
    assert sum(isinstance(f, video_backend._OneLineFallback) for f in logger.filters) == 1
    for f in logger.filters:
        if isinstance(f, video_backend._OneLineFallback):
            f.said = False
    traceback = "Traceback (most recent call last):\n  File ...\nOSError: libavutil.so.57\n" * 20
    with caplog.at_level(logging.WARNING, logger=video_backend.LOGGER):
        for _ in range(3):
            logger.warning(f"{traceback}\n'torchcodec' is installed but cannot be loaded (see the error above). "
                           "Falling back to 'pyav' as a default decoder.")  # fmt: skip
        logger.warning("another warning")
    messages = [r.getMessage() for r in caplog.records]
    assert messages == [video_backend.MESSAGE, "another warning"]
    assert "\n" not in video_backend.MESSAGE and "pyav" in video_backend.MESSAGE


def test_a_converter_run_prints_no_traceback(tmp_path):
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    for args in (["make-sample", "viperx", "--out", str(tmp_path / "vx")],
                 ["convert-viperx", "--input", str(tmp_path / "vx" / "hdf5"), "--extrinsics",
                  str(tmp_path / "vx" / "extrinsics.json"), "--out", str(tmp_path / "ds"), "--image-size", "48x64"]):  # fmt: skip
        result = subprocess.run([str(BIN / "lerobot-egobridge"), *args], capture_output=True, text=True, env=env,
                                timeout=600)  # fmt: skip
        assert result.returncode == 0, result.stderr[-3000:]
        assert "Traceback" not in result.stdout + result.stderr
