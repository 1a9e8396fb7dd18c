"""ALOHA / ACT / Eve episode HDF5 (formats_viperx.md §2.1) -> RobotEpisode.

``/observations/qpos`` (T,14) is the follower state, ``/action`` (T,14) the leader
command, both already 50 Hz and normalised; images under ``/observations/images/<cam>``,
raw (T,H,W,3) or, with root attr ``compress``, zero-padded JPEG rows. The file has no
timestamps: samples are placed on the implicit 20 ms grid.
"""

from __future__ import annotations

import re

from pathlib import Path

import cv2
import h5py
import numpy as np

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.recordings.episode import (
    CameraStream,
    JointStream,
    RobotEpisode,
)

HDF5_CAMERAS: dict[str, tuple[str, ...]] = {
    "ego": ("cam_high", "top"),
    "wrist_left": ("cam_left_wrist",),
    "wrist_right": ("cam_right_wrist",),
}
PERIOD_NS = 20_000_000


def _array(path: Path, f: h5py.File, key: str) -> np.ndarray:
    if key not in f:
        raise EgoBridgeError(f"{path}: missing dataset '{key}'")
    data = f[key][()]
    if data.ndim != 2 or data.shape[1] != 14:
        raise EgoBridgeError(f"{path}: '{key}' must be (T, 14), got {data.shape}")
    if not np.isfinite(data).all():
        raise EgoBridgeError(f"{path}: '{key}' row {int(np.argmax(~np.isfinite(data).all(axis=1)))} is not finite")
    return data.astype(np.float64)


def _camera_reader(path: Path, dataset: h5py.Dataset, compressed: bool):
    def read(index: int) -> np.ndarray:
        try:
            row = dataset[index]
        except (OSError, ValueError) as err:
            raise EgoBridgeError(f"{path}: cannot read {dataset.name}[{index}] ({err})") from None
        if not compressed:
            return row
        image = cv2.imdecode(np.asarray(row, dtype=np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise EgoBridgeError(f"{path}: {dataset.name}[{index}] is not a decodable JPEG")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    return read


def read_hdf5_episode(path: Path) -> RobotEpisode:
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        if m := re.search(r"truncated file: eof = (\d+).*stored_eof = (\d+)", str(err)):
            raise EgoBridgeError(
                f"{path}: HDF5 file cut short ({m[1]} of {m[2]} bytes); the HDF5 library refuses a truncated "
                "file, so no part of it can be converted"
            ) from None
        raise EgoBridgeError(f"{path}: not a readable HDF5 file ({str(err).splitlines()[0]})") from None
    try:
        qpos = _array(path, f, "observations/qpos")
        action = _array(path, f, "action")
    except (OSError, KeyError) as err:
        raise EgoBridgeError(f"{path}: damaged HDF5 ({type(err).__name__}: {err})") from None
    if len(qpos) != len(action):
        raise EgoBridgeError(f"{path}: observations/qpos has {len(qpos)} rows but action has {len(action)}")
    compressed = bool(f.attrs.get("compress", False))
    times = np.arange(len(qpos), dtype=np.int64) * PERIOD_NS
    cameras = {}
    for key, names in HDF5_CAMERAS.items():
        name = next((n for n in names if f"observations/images/{n}" in f), None)
        if name is None:
            raise EgoBridgeError(f"{path}: missing camera 'observations/images/{names[0]}'")
        dataset = f[f"observations/images/{name}"]
        if dataset.shape[0] != len(qpos):
            raise EgoBridgeError(f"{path}: {dataset.name} has {dataset.shape[0]} frames but qpos has {len(qpos)} rows")
        if not compressed and (dataset.ndim != 4 or dataset.shape[-1] != 3 or dataset.dtype != np.uint8):
            raise EgoBridgeError(f"{path}: {dataset.name} must be (T, H, W, 3) uint8, got {dataset.shape} {dataset.dtype}")
        cameras[key] = CameraStream(times, _camera_reader(path, dataset, compressed))
    follower = (JointStream(times, qpos[:, :7]), JointStream(times, qpos[:, 7:]))
    leader = (JointStream(times, action[:, :7]), JointStream(times, action[:, 7:]))
    return RobotEpisode(path, follower, leader, cameras, timestamps_known=False)
