"""What the ViperX readers (MCAP, ALOHA HDF5) hand to the converter: time-stamped joint
streams and camera streams, before any resampling. Also the hand-eye extrinsics file."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.rig import ARMS, JOINT_DIMS, JOINT_LIMITS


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
    truncated: bool = False  # cut off mid-write: only the intact prefix was read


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


JOINT_TOLERANCE_RAD = 0.1  # encoder noise and calibration offsets beyond the model's limits
# The leader arms of ALOHA-style rigs are WidowX 250s, whose range reaches past the ViperX's (the
# elbow to about -2.15 rad): their joints are checked for unit errors only, not the follower's range.
LEADER_TOLERANCE_RAD = 0.6
GRIPPER_RANGE = (-0.5, 1.5)  # normalised 0 = closed, 1 = open; a grasp may squeeze past "closed"


def check_joint_limits(path: Path, what: str, stream: JointStream, tolerance: float = JOINT_TOLERANCE_RAD) -> None:
    """Every sample within the ViperX 300's joint limits (the rig's model) plus ``tolerance`` and
    the gripper within its normalised range: a value far outside means a unit or encoder error
    and a wrong action."""
    lo = np.append(JOINT_LIMITS[:, 0] - tolerance, GRIPPER_RANGE[0])
    hi = np.append(JOINT_LIMITS[:, 1] + tolerance, GRIPPER_RANGE[1])
    bad = (stream.values < lo) | (stream.values > hi)
    if not bad.any():
        return
    row, dim = (int(v) for v in np.argwhere(bad)[0])
    value, name = float(stream.values[row, dim]), JOINT_DIMS[dim]
    if dim == len(JOINT_DIMS) - 1:
        raise EgoBridgeError(
            f"{path}: {what} row {row}: gripper {value:.4g} is outside its range [0, 1] by more than half of it "
            "(check the gripper calibration)"
        )
    column = stream.values[:, dim]
    hint = ""
    if np.abs(column).max() > 2 * np.pi and np.all((np.radians(column) >= lo[dim]) & (np.radians(column) <= hi[dim])):
        hint = " (the values look like degrees)"
    elif column.min() >= 0 and column.max() <= 4095:
        hint = " (the values look like raw encoder ticks, 0-4095)"
    raise EgoBridgeError(
        f"{path}: {what} row {row}: {name} = {value:.4g} rad is outside the ViperX 300 limit "
        f"[{JOINT_LIMITS[dim, 0]:.3f}, {JOINT_LIMITS[dim, 1]:.3f}]{hint}"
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
