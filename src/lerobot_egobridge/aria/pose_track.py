"""Time-stamped rigid poses and tolerance-checked interpolation.

MPS and projectaria_tools' CLOSEST queries clamp to the first/last sample with no gap
limit; here a query is answered only when it lies between two samples of the same world
frame (graph) that are at most ``max_gap_ns`` apart, or exactly on a sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_egobridge.datasets.timeline import bracket


@dataclass(frozen=True)
class PoseTrack:
    """T_world_device(t): times (N,) int64 ns, translations (N,3), quaternions xyzw (N,4), graph ids (N,)."""

    times_ns: np.ndarray
    translations: np.ndarray
    quats_xyzw: np.ndarray
    graphs: np.ndarray

    def lookup(self, query_ns: np.ndarray, max_gap_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated poses (M,4,4) (lerp + slerp), validity (M,) and graph id (M,; -1 if invalid)."""
        lo, hi, w, valid = bracket(self.times_ns, query_ns, max_gap_ns)
        valid = valid & (self.graphs[lo] == self.graphs[hi])
        r_lo = Rotation.from_quat(self.quats_xyzw[lo])
        r_hi = Rotation.from_quat(self.quats_xyzw[hi])
        delta = (r_lo.inv() * r_hi).as_rotvec()
        rot = (r_lo * Rotation.from_rotvec(delta * w[:, None])).as_matrix()
        pose = np.zeros((len(lo), 4, 4))
        pose[:, :3, :3] = rot
        pose[:, :3, 3] = (1 - w)[:, None] * self.translations[lo] + w[:, None] * self.translations[hi]
        pose[:, 3, 3] = 1.0
        return pose, valid, np.where(valid, self.graphs[lo], -1)


def transform_points(poses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply (..., 4, 4) poses to (..., 3) points."""
    return np.einsum("...ij,...j->...i", poses[..., :3, :3], points) + poses[..., :3, 3]


def invert(poses: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid transforms."""
    rot_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    out = np.zeros_like(poses)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, poses[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out
