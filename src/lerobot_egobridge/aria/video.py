"""Alternative Aria RGB input for users without a VRS writer (and for make-sample):
``NAME.mp4`` (already undistorted, linear and upright) + ``NAME.frames.csv`` (one
``capture_timestamp_ns`` per video frame, device clock) + ``NAME.camera.json``
(``T_device_camera`` 4x4 of that upright camera, ``width``, ``height``).

projectaria_tools can read VRS but not write it, so this is the documented way to feed
re-encoded or synthetic recordings to the same converter.
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import cv2
import numpy as np

from lerobot_egobridge.aria.csv_table import read_csv, require_columns
from lerobot_egobridge.errors import EgoBridgeError


def frames_csv_path(video: Path) -> Path:
    return video.with_suffix(".frames.csv")


def camera_json_path(video: Path) -> Path:
    return video.with_suffix(".camera.json")


def _read_camera(path: Path) -> tuple[np.ndarray, int, int]:
    if not path.is_file():
        raise EgoBridgeError(f"{path}: camera file not found (needed beside the mp4)")
    try:
        spec = json.loads(path.read_text())
        pose = np.asarray(spec["T_device_camera"], dtype=np.float64)
        width, height = int(spec["width"]), int(spec["height"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise EgoBridgeError(f"{path}: invalid camera file ({type(err).__name__}: {err})") from None
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise EgoBridgeError(f"{path}: T_device_camera must be a finite 4x4 matrix, got shape {pose.shape}")
    rot = pose[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-5) or not np.allclose(pose[3], [0, 0, 0, 1]):
        raise EgoBridgeError(f"{path}: T_device_camera is not a rigid transform")
    return pose, width, height


class VideoRgbSource:
    """Sequential access to the frames of an upright linear mp4, resized to ``image_hw``."""

    def __init__(self, path: Path, image_hw: tuple[int, int]) -> None:
        self.path = path
        self.T_device_camera, width, height = _read_camera(camera_json_path(path))
        csv_path = frames_csv_path(path)
        table = read_csv(csv_path)
        require_columns(csv_path, table, ["capture_timestamp_ns"])
        stamps = np.asarray(table["capture_timestamp_ns"].to_numpy(), dtype=np.float64)
        if not np.isfinite(stamps).all():
            raise EgoBridgeError(f"{csv_path}: 'capture_timestamp_ns' has empty or non-numeric cells")
        self.timestamps_ns = stamps.astype(np.int64)
        steps = np.diff(self.timestamps_ns)
        if (steps <= 0).any():
            raise EgoBridgeError(
                f"{csv_path}: 'capture_timestamp_ns' is not strictly increasing at row {int(np.argmax(steps <= 0)) + 3}"
            )
        if steps.size and np.median(steps) < 1e5:
            raise EgoBridgeError(f"{csv_path}: 'capture_timestamp_ns' steps are {np.median(steps):.0f}; expected nanoseconds")
        self.nominal_rate_hz = 1e9 / float(np.median(steps)) if steps.size else 30.0
        try:
            self._container = av.open(str(path))
            stream = self._container.streams.video[0]
            n_video = sum(1 for packet in self._container.demux(stream) if packet.size)
        except (av.FFmpegError, IndexError, OSError) as err:
            raise EgoBridgeError(f"{path}: not a readable video ({type(err).__name__})") from None
        if (stream.codec_context.width, stream.codec_context.height) != (width, height):
            raise EgoBridgeError(
                f"{path}: video is {stream.codec_context.width}x{stream.codec_context.height} but the camera file says {width}x{height}"
            )
        if n_video != len(self.timestamps_ns):
            raise EgoBridgeError(
                f"{path}: {n_video} video frames but {csv_path.name} lists {len(self.timestamps_ns)} timestamps"
            )
        out_h, out_w = image_hw
        if abs(out_w / out_h - width / height) > 0.01:
            raise EgoBridgeError(f"{path}: video aspect {width}x{height} does not match --image-size {out_h}x{out_w}")
        self._size = (out_w, out_h)
        self._container.seek(0)
        self._frames = self._container.decode(video=0)
        self._last: np.ndarray | None = None
        self._last_index = -1

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` (non-decreasing indices between calls), RGB uint8 (H, W, 3)."""
        if index < self._last_index:
            raise ValueError("VideoRgbSource reads forward only")
        try:
            while self._last_index < index:
                self._last = next(self._frames).to_ndarray(format="rgb24")
                self._last_index += 1
        except (StopIteration, av.FFmpegError):
            raise EgoBridgeError(f"{self.path}: frame {index} does not decode (truncated file?)") from None
        if self._last.shape[1::-1] == self._size:
            return self._last
        return cv2.resize(self._last, self._size, interpolation=cv2.INTER_AREA)

    def close(self) -> None:
        self._container.close()
