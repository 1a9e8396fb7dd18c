"""Human action chunks in the pseudo-reference frame of timestep t (paper, "Constructing
human actions"): a_t = [(T_t)^-1 T_{t+i} p_{t+i}], T = camera-to-world pose.

Each hand sample is lifted to world with the device pose at *its own* timestamp (not the
RGB frame's), hand positions between two samples are interpolated in world, and every
value that cannot be had within tolerance is flagged as padding instead of invented.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_egobridge.aria.mps import HandTrack
from lerobot_egobridge.datasets.timeline import bracket
from lerobot_egobridge.aria.pose_track import (
    PoseTrack,
    invert,
    transform_points,
)


@dataclass(frozen=True)
class WorldHands:
    """Hand samples lifted to world: times (N,), points (N,H,3), usable (N,H), world graph id (N,)."""

    times_ns: np.ndarray
    points_world: np.ndarray
    usable: np.ndarray
    graphs: np.ndarray


def lift_hands(hands: HandTrack, hand_idx: list[int], poses: PoseTrack, pose_gap_ns: int) -> WorldHands:
    """Lift each hand sample with the device pose interpolated at that sample's timestamp."""
    t_world_device, pose_ok, graphs = poses.lookup(hands.times_ns, pose_gap_ns)
    pts = hands.points_device[:, hand_idx]
    world = transform_points(t_world_device[:, None], pts)
    usable = hands.present[:, hand_idx] & pose_ok[:, None]
    return WorldHands(hands.times_ns, world, usable, graphs)


def query_hands(hands: WorldHands, query_ns: np.ndarray, hand_gap_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World hand points at query times (M,H,3), availability (M,H) and graph id (M,)."""
    lo, hi, w, valid = bracket(hands.times_ns, query_ns, hand_gap_ns)
    need_lo, need_hi = w < 1.0, w > 0.0
    points = (1.0 - w)[:, None, None] * hands.points_world[lo] + w[:, None, None] * hands.points_world[hi]
    ok = valid[:, None] & (~need_lo[:, None] | hands.usable[lo]) & (~need_hi[:, None] | hands.usable[hi])
    same_graph = ~(need_lo & need_hi) | (hands.graphs[lo] == hands.graphs[hi])
    graph = np.where(need_lo, hands.graphs[lo], hands.graphs[hi])
    return points, ok & same_graph[:, None], graph


@dataclass(frozen=True)
class HumanFrames:
    """Per reference frame: state (T,3H), action (T,K,3H), action_is_pad (T,K), hand_is_pad (T,K,H)."""

    state: np.ndarray
    action: np.ndarray
    action_is_pad: np.ndarray
    hand_is_pad: np.ndarray


def build_human_frames(
    ref_ns: np.ndarray,
    ref_graph: np.ndarray,
    t_world_camera: np.ndarray,
    end_ns: int,
    hands: WorldHands,
    offsets_ns: np.ndarray,
    hand_gap_ns: int,
) -> HumanFrames:
    """Action[i] = hands at t + offsets[i] in camera t; offsets[0] must be 0, so the state
    (hands at t in camera t) is action[0] and hand_is_pad[:, 0] flags a missing state.

    A step is padding when the hand is unavailable, the sample lies after ``end_ns`` (the
    episode's last reference time), or its world frame (graph) differs from frame t's.
    """
    if offsets_ns[0] != 0:
        raise ValueError("the first action offset must be 0 (it is the state)")
    n_ref, n_off, n_hand = len(ref_ns), len(offsets_ns), hands.points_world.shape[1]
    query = ref_ns[:, None] + offsets_ns[None, :]
    world, ok, graph = query_hands(hands, query.reshape(-1), hand_gap_ns)
    hand_pad = ~ok.reshape(n_ref, n_off, n_hand)
    hand_pad |= (graph.reshape(n_ref, n_off) != ref_graph[:, None])[..., None]
    hand_pad |= (query > end_ns)[..., None]
    cam = transform_points(invert(t_world_camera)[:, None, None], world.reshape(n_ref, n_off, n_hand, 3))
    action = np.where(hand_pad[..., None], 0.0, cam).reshape(n_ref, n_off, 3 * n_hand).astype(np.float32)
    return HumanFrames(
        state=action[:, 0].copy(),
        action=action,
        action_is_pad=hand_pad.any(axis=-1),
        hand_is_pad=hand_pad,
    )
