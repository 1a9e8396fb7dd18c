"""What the ViperX readers (MCAP, ALOHA HDF5) hand to the converter: time-stamped joint
streams and camera streams, before any resampling. Also the hand-eye extrinsics file."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.rig import ARMS


@dataclass(frozen=True)
class JointStream:
    """One arm: times (N,) strictly increasing, values (N, 7) in JOINT_DIMS order."""

    times_ns: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class CameraStream:
    times_ns: np.ndarray  # (N,) capture times, strictly increasing
    read: Callable[[int], np.ndarray]  # frame index -> RGB uint8 (H, W, 3)


@dataclass(frozen=True)
class RobotEpisode:
    source: Path
    follower: tuple[JointStream, JointStream]  # [left, right] measured state -> observation.state
    leader: tuple[JointStream, JointStream]  # [left, right] commanded joints -> actions
    cameras: dict[str, CameraStream]  # keys from CAMERAS
    timestamps_known: bool  # False for ALOHA HDF5 (implicit 50 Hz, camera ages unknown)


def check_times(path: Path, what: str, times_ns: np.ndarray, min_step_ns: float = 1e5) -> None:
    """Strictly increasing, and steps too small for ns (i.e. µs given as ns) rejected."""
    if len(times_ns) == 0:
        raise EgoBridgeError(f"{path}: {what} has no samples")
    steps = np.diff(times_ns)
    if (steps <= 0).any():
        raise EgoBridgeError(
            f"{path}: {what} timestamps are not strictly increasing (sample {int(np.argmax(steps <= 0)) + 1})"
        )
    if steps.size and np.median(steps) < min_step_ns:
        raise EgoBridgeError(
            f"{path}: {what} timestamps step {np.median(steps):.0f} ns; expected nanoseconds (microseconds given?)"
        )


def read_extrinsics(path: Path) -> np.ndarray:
    """(2, 4, 4) T per arm [left, right]: the ego camera's pose in that arm's base frame
    (maps camera-frame points to base-frame points; EgoMimic's hand-eye convention).

    JSON ``{"left": 4x4, "right": 4x4}`` or a ``.npy`` array of shape (2, 4, 4).
    """
    if not path.is_file():
        raise EgoBridgeError(f"{path}: extrinsics file not found")
    try:
        if path.suffix == ".npy":
            mats = np.load(path, allow_pickle=False)
        else:
            spec = json.loads(path.read_text())
            mats = np.array([spec["left"], spec["right"]], dtype=np.float64)
    except (ValueError, KeyError, TypeError, OSError) as err:
        raise EgoBridgeError(f"{path}: invalid extrinsics ({type(err).__name__}: {err})") from None
    mats = np.asarray(mats, dtype=np.float64)
    if mats.shape != (2, 4, 4):
        raise EgoBridgeError(f"{path}: extrinsics must be two 4x4 matrices (left, right), got shape {mats.shape}")
    for arm, mat in zip(ARMS, mats, strict=True):
        rot = mat[:3, :3]
        if (
            not np.isfinite(mat).all()
            or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-4)
            or not np.allclose(mat[3], [0, 0, 0, 1])
        ):
            raise EgoBridgeError(f"{path}: {arm} extrinsic is not a rigid transform")
        if np.linalg.det(rot) < 0:
            raise EgoBridgeError(f"{path}: {arm} extrinsic rotation is a reflection (det < 0)")
    return mats
