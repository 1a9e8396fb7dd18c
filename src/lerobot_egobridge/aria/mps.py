"""Readers for the MPS CSVs the Aria converter needs (formats_aria.md §3).

Plain pandas readers rather than projectaria_tools' so that the converter also runs
without the optional ``[aria]`` extra and so every malformed file gives a one-line
error naming it (the upstream readers skip or zero-fill bad rows); the tests check
these readers against projectaria_tools on the real sample files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_egobridge.aria.csv_table import (
    float_columns,
    read_csv,
    require_columns,
    timestamps_us_to_ns,
)
from lerobot_egobridge.aria.pose_track import PoseTrack
from lerobot_egobridge.errors import EgoBridgeError

HANDS: tuple[str, str] = ("left", "right")
PALM_LANDMARK = 20  # hand_tracking_results landmark id of the palm centre
WRIST_LANDMARK = 5
# A median step above these means the µs column holds something else (ns, ms...).
_MAX_POSE_STEP_S = 0.5  # closed loop is ~1 kHz
_MAX_HAND_STEP_S = 1.0  # hands follow the SLAM cameras, 10-30 Hz


def read_closed_loop_trajectory(path: Path) -> PoseTrack:
    """slam/closed_loop_trajectory.csv -> T_world_device track (extra columns ignored)."""
    frame = read_csv(path)
    times = timestamps_us_to_ns(path, frame, "tracking_timestamp_us", _MAX_POSE_STEP_S)
    trans = float_columns(path, frame, [f"t{a}_world_device" for a in "xyz"])
    quats = float_columns(path, frame, [f"q{a}_world_device" for a in "xyzw"])
    norms = np.linalg.norm(quats, axis=1)
    bad = np.abs(norms - 1.0) > 1e-3
    if bad.any():
        raise EgoBridgeError(f"{path}: row {int(np.argmax(bad)) + 2} quaternion is not unit length (|q|={norms[bad][0]:.4g})")
    require_columns(path, frame, ["graph_uid"])
    _, graphs = np.unique(frame["graph_uid"].astype(str).to_numpy(), return_inverse=True)
    return PoseTrack(times, trans, quats / norms[:, None], graphs.astype(np.int64))


@dataclass(frozen=True)
class HandTrack:
    """Hand points in the device frame: times (N,) ns, points (N,2,3) m [left,right], present (N,2)."""

    times_ns: np.ndarray
    points_device: np.ndarray
    present: np.ndarray
    source: Path


def _hand_track(path: Path, columns: dict[str, list[str]], min_confidence: float) -> HandTrack:
    frame = read_csv(path)
    times = timestamps_us_to_ns(path, frame, "tracking_timestamp_us", _MAX_HAND_STEP_S)
    points = np.zeros((len(times), 2, 3))
    present = np.zeros((len(times), 2), dtype=bool)
    for h, hand in enumerate(HANDS):
        conf = float_columns(path, frame, [f"{hand}_tracking_confidence"])[:, 0]
        # MPS writes -1 (and zero positions) for a missing hand; readers treat conf <= 0 as None.
        present[:, h] = conf > max(min_confidence, 0.0)
        points[:, h] = float_columns(path, frame, columns[hand])
    return HandTrack(times, points, present, path)


def read_hand_tracking_results(path: Path, point: str = "palm", min_confidence: float = 0.0) -> HandTrack:
    """hand_tracking/hand_tracking_results.csv (landmarks); ``point`` = palm (landmark 20) or wrist (5)."""
    lm = PALM_LANDMARK if point == "palm" else WRIST_LANDMARK
    cols = {hand: [f"t{a}_{hand}_landmark_{lm}_device" for a in "xyz"] for hand in HANDS}
    return _hand_track(path, cols, min_confidence)


def read_wrist_and_palm_poses(path: Path, point: str = "palm", min_confidence: float = 0.0) -> HandTrack:
    """hand_tracking/wrist_and_palm_poses.csv, v1 (15 columns) or v2 (adds normals, unused here)."""
    cols = {hand: [f"t{a}_{hand}_{point}_device" for a in "xyz"] for hand in HANDS}
    return _hand_track(path, cols, min_confidence)


def read_hands(hand_dir: Path, point: str = "palm", min_confidence: float = 0.0) -> HandTrack:
    """The newer hand_tracking_results.csv when present, else wrist_and_palm_poses.csv."""
    if not hand_dir.is_dir():
        raise EgoBridgeError(f"{hand_dir}: MPS hand_tracking folder not found")
    results = hand_dir / "hand_tracking_results.csv"
    if results.is_file():
        return read_hand_tracking_results(results, point, min_confidence)
    poses = hand_dir / "wrist_and_palm_poses.csv"
    if poses.is_file():
        return read_wrist_and_palm_poses(poses, point, min_confidence)
    raise EgoBridgeError(f"{hand_dir}: neither hand_tracking_results.csv nor wrist_and_palm_poses.csv found")
