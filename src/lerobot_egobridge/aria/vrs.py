"""Aria RGB frames from a VRS file through projectaria_tools (the optional ``[aria]`` extra):
decode, undistort the fisheye (FISHEYE624) image to a linear camera, rotate it upright.

The output camera is the upright linear one: raw-camera point (x, y, z) maps to (-y, x, z)
(formats_aria.md §4), so ``T_device_camera`` here is the factory RGB extrinsic composed
with that 90° turn, and hand points expressed in it line up with the stored image.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from lerobot_egobridge.errors import EgoBridgeError

RGB_LABEL = "camera-rgb"
# EgoMimic's linear focal length for the 480x640 upright image; scaled with the image height.
FOCAL_AT_480 = 266.50860444
# Upright-camera point (x, y, z) is raw-camera point (y, -x, z): the image turned 90 deg clockwise.
RAW_FROM_UPRIGHT = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)


class VrsRgbSource:
    """Random access to undistorted, upright RGB frames of one VRS recording."""

    def __init__(self, path: Path, image_hw: tuple[int, int], focal_px: float | None = None) -> None:
        try:
            from projectaria_tools.core import data_provider
            from projectaria_tools.core.sensor_data import TimeDomain
        except ImportError:
            raise EgoBridgeError(
                f"{path}: reading VRS needs projectaria_tools: pip install 'lerobot_policy_egobridge[aria]'"
            ) from None
        self.path = path
        if path.stat().st_size == 0:
            raise EgoBridgeError(f"{path}: empty VRS file")
        provider = data_provider.create_vrs_data_provider(str(path))
        if provider is None:
            raise EgoBridgeError(f"{path}: not a readable VRS file")
        stream = provider.get_stream_id_from_label(RGB_LABEL)
        if stream is None:
            raise EgoBridgeError(f"{path}: no {RGB_LABEL} stream")
        self._provider, self._stream = provider, stream
        self.timestamps_ns = np.asarray(provider.get_timestamps_ns(stream, TimeDomain.DEVICE_TIME), dtype=np.int64)
        if self.timestamps_ns.size == 0:
            raise EgoBridgeError(f"{path}: {RGB_LABEL} stream has no frames")
        if (np.diff(self.timestamps_ns) <= 0).any():
            raise EgoBridgeError(f"{path}: {RGB_LABEL} timestamps are not strictly increasing")
        self.nominal_rate_hz = float(provider.get_nominal_rate_hz(stream))
        self._src = provider.get_device_calibration().get_camera_calib(RGB_LABEL)
        if self._src is None:
            raise EgoBridgeError(f"{path}: no {RGB_LABEL} calibration in the device calibration")
        height, width = image_hw
        self.focal_px = focal_px if focal_px is not None else FOCAL_AT_480 * height / 480.0
        self.T_device_camera = self._src.get_transform_device_camera().to_matrix() @ RAW_FROM_UPRIGHT
        self._map_x, self._map_y = self._remap_tables(height, width)
        self.raw_calib = self._src

    def _remap_tables(self, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Source pixel of every output pixel, computed once with the fisheye model.

        projectaria_tools' ``distort_by_calibration`` recomputes this per frame (~10x the
        cost of the cv2.remap it replaces); pixels outside the fisheye's valid area stay black.
        """
        v, u = np.mgrid[0:height, 0:width].astype(np.float64)
        x = (u - (width - 1) / 2) / self.focal_px
        y = (v - (height - 1) / 2) / self.focal_px
        rays_raw = np.stack([y, -x, np.ones_like(x)], axis=-1).reshape(-1, 3)  # upright (x,y,z) -> raw (y,-x,z)
        table = np.full((len(rays_raw), 2), -1.0, dtype=np.float32)
        for n, ray in enumerate(rays_raw):
            pixel = self._src.project(ray)
            if pixel is not None:
                table[n] = pixel
        return table[:, 0].reshape(height, width), table[:, 1].reshape(height, width)

    def undistort(self, raw: np.ndarray) -> np.ndarray:
        """Raw sideways fisheye RGB -> upright linear (H, W, 3) uint8."""
        return cv2.remap(raw, self._map_x, self._map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def read_raw(self, index: int) -> np.ndarray:
        """Frame ``index`` as stored: sideways fisheye RGB uint8."""
        try:
            image, _ = self._provider.get_image_data_by_index(self._stream, int(index))
            raw = image.to_numpy_array()
        except RuntimeError:
            raw = None
        if raw is None or raw.ndim != 3 or raw.size == 0:
            raise EgoBridgeError(f"{self.path}: {RGB_LABEL} frame {index} does not decode (truncated file?)")
        return raw

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` undistorted and upright, (H, W, 3) uint8."""
        return self.undistort(self.read_raw(index))

    def close(self) -> None:
        self._provider = None
