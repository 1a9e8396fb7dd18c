"""Aria human sessions (RGB + MPS trajectory + hand tracking) -> LeRobotDataset.

Per 30 Hz frame: ``observation.images.ego`` (undistorted, upright), ``observation.state``
(hand points in the camera frame of that image), ``action`` (10 future hand points, 3
frames apart, in that same camera frame), ``action_is_pad`` (10,) and ``hand_is_pad``
(10, hands). Frames without a device pose within tolerance end the episode; a session
whose pose coverage has holes becomes several episodes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from lerobot_egobridge.aria.hand_actions import (
    HumanFrames,
    build_human_frames,
    lift_hands,
)
from lerobot_egobridge.aria.mps import (
    HANDS,
    read_closed_loop_trajectory,
    read_hands,
)
from lerobot_egobridge.datasets.timeline import runs
from lerobot_egobridge.datasets.writer import save_episode
from lerobot_egobridge.errors import EgoBridgeError

if TYPE_CHECKING:
    from lerobot_egobridge.aria.video import VideoRgbSource
    from lerobot_egobridge.aria.vrs import VrsRgbSource

HAND_SETS: dict[str, tuple[int, ...]] = {"left": (0,), "right": (1,), "both": (0, 1)}


@dataclass(frozen=True)
class AriaOptions:
    """Conversion settings; the defaults are the paper's (30 Hz, 10 samples 3 frames apart)."""

    hands: str = "both"
    image_hw: tuple[int, int] = (480, 640)
    fps: int = 30
    horizon: int = 10
    step: int = 3  # frames between action samples
    pose_gap_ms: float = 20.0  # closed-loop poses are ~1 kHz
    hand_gap_ms: float = 100.0  # projectaria_tools' own interpolation limit for hands
    hand_point: str = "palm"
    min_confidence: float = 0.0
    focal_px: float | None = None
    task: str | None = None


@dataclass(frozen=True)
class AriaSession:
    """One recording: the RGB source (``.vrs`` or ``.mp4``) and its ``mps_<stem>_vrs`` folder."""

    root: Path
    rgb: Path
    mps: Path

    @property
    def name(self) -> str:
        return self.root.name


def find_session(root: Path) -> AriaSession:
    if not root.is_dir():
        raise EgoBridgeError(f"{root}: session folder not found")
    recordings = sorted(root.glob("*.vrs")) or sorted(root.glob("*.mp4"))
    if not recordings:
        raise EgoBridgeError(f"{root}: no .vrs recording (or .mp4 + .frames.csv + .camera.json) in the session folder")
    if len(recordings) > 1:
        raise EgoBridgeError(
            f"{root}: several recordings ({', '.join(r.name for r in recordings)}); use one folder per recording"
        )
    rgb = recordings[0]
    mps = root / f"mps_{rgb.name.split('.')[0]}_vrs"
    if not mps.is_dir():
        raise EgoBridgeError(f"{mps}: MPS folder not found (expected beside {rgb.name})")
    return AriaSession(root, rgb, mps)


def open_rgb(path: Path, image_hw: tuple[int, int], focal_px: float | None) -> VrsRgbSource | VideoRgbSource:
    """VRS through projectaria_tools, else the documented mp4 + sidecars alternative."""
    if path.suffix == ".vrs":
        from lerobot_egobridge.aria.vrs import VrsRgbSource

        return VrsRgbSource(path, image_hw, focal_px)
    from lerobot_egobridge.aria.video import VideoRgbSource

    return VideoRgbSource(path, image_hw)


def aria_features(hand_set: str, image_hw: tuple[int, int], horizon: int) -> dict:
    hands = [HANDS[h] for h in HAND_SETS[hand_set]]
    dims = [f"{hand}_{axis}" for hand in hands for axis in "xyz"]
    return {
        "observation.images.ego": {"dtype": "video", "shape": (*image_hw, 3), "names": ["height", "width", "channels"]},
        "observation.state": {"dtype": "float32", "shape": (len(dims),), "names": dims},
        "action": {"dtype": "float32", "shape": (horizon, len(dims)), "names": None},
        "action_is_pad": {"dtype": "bool", "shape": (horizon,), "names": None},
        "hand_is_pad": {"dtype": "bool", "shape": (horizon, len(hands)), "names": None},
    }


def _grid(timestamps_ns: np.ndarray, fps: int, source_rate_hz: float) -> np.ndarray:
    """Nearest source frame for every tick of an ``fps`` grid; a tick with no frame within
    0.6 source periods (a dropped frame) gets index -1."""
    period = 1e9 / fps
    n_ticks = int((timestamps_ns[-1] - timestamps_ns[0] + period / 2) // period) + 1  # jitter may end early
    ticks = timestamps_ns[0] + np.round(period * np.arange(n_ticks)).astype(np.int64)
    hi = np.clip(np.searchsorted(timestamps_ns, ticks), 0, len(timestamps_ns) - 1)
    lo = np.maximum(hi - 1, 0)
    nearest = np.where(np.abs(timestamps_ns[lo] - ticks) <= np.abs(timestamps_ns[hi] - ticks), lo, hi)
    ok = np.abs(timestamps_ns[nearest] - ticks) <= 0.6e9 / source_rate_hz
    return np.where(ok, nearest, -1)


def _span(path: Path, times_ns: np.ndarray) -> str:
    return f"{path.name} covers {times_ns[0] * 1e-9:.3f}-{times_ns[-1] * 1e-9:.3f} s"


@dataclass
class SessionPlan:
    """Everything but the pixels: which source frame each kept tick shows and its labels."""

    frame_index: list[np.ndarray] = field(default_factory=list)  # per episode
    frames: list[HumanFrames] = field(default_factory=list)
    dropped_ticks: int = 0


def plan_session(session: AriaSession, opts: AriaOptions, source: VrsRgbSource | VideoRgbSource) -> SessionPlan:
    slam = session.mps / "slam"
    if not slam.is_dir() and (session.mps / "trajectory").is_dir():
        slam = session.mps / "trajectory"  # pre-2023 MPS folder name
    traj_path = slam / "closed_loop_trajectory.csv"
    poses = read_closed_loop_trajectory(traj_path)
    hands = read_hands(session.mps / "hand_tracking", opts.hand_point, opts.min_confidence)
    ts = source.timestamps_ns
    for path, times in ((traj_path, poses.times_ns), (hands.source, hands.times_ns)):
        if times[-1] < ts[0] or times[0] > ts[-1]:
            raise EgoBridgeError(f"{path}: no overlap with the RGB frames ({_span(path, times)}, {_span(session.rgb, ts)})")
    frame_idx = _grid(ts, opts.fps, source.nominal_rate_hz)
    ref_ns = ts[np.maximum(frame_idx, 0)]
    pose_gap = int(opts.pose_gap_ms * 1e6)
    t_world_device, pose_ok, graphs = poses.lookup(ref_ns, pose_gap)
    keep = (frame_idx >= 0) & pose_ok
    episodes = runs(keep, graphs)
    if not episodes:
        raise EgoBridgeError(
            f"{traj_path}: no RGB frame of {session.rgb.name} has a device pose within {opts.pose_gap_ms} ms"
        )
    hand_idx = list(HAND_SETS[opts.hands])
    world_hands = lift_hands(hands, hand_idx, poses, pose_gap)
    t_world_camera = t_world_device @ source.T_device_camera
    offsets = np.arange(opts.horizon, dtype=np.int64) * int(round(opts.step * 1e9 / opts.fps))
    plan = SessionPlan(dropped_ticks=int((~keep).sum()))
    for start, stop in episodes:
        sl = slice(start, stop)
        plan.frame_index.append(frame_idx[sl])
        plan.frames.append(
            build_human_frames(
                ref_ns[sl],
                graphs[sl],
                t_world_camera[sl],
                int(ref_ns[stop - 1]),
                world_hands,
                offsets,
                int(opts.hand_gap_ms * 1e6),
            )
        )
    return plan


def convert_session(session: AriaSession, dataset, show_progress: bool, opts: AriaOptions) -> dict:
    """Append one session's episodes to an open LeRobotDataset; returns a summary."""
    source = open_rgb(session.rgb, opts.image_hw, opts.focal_px)
    try:
        plan = plan_session(session, opts, source)
        task = opts.task or session.name
        total = sum(len(f) for f in plan.frame_index)
        with tqdm(total=total, desc=session.name, unit="frame", disable=not show_progress) as bar:
            for frame_index, frames in zip(plan.frame_index, plan.frames, strict=True):
                for k, idx in enumerate(frame_index):
                    dataset.add_frame(
                        {
                            "observation.images.ego": source.read(int(idx)),
                            "observation.state": frames.state[k],
                            "action": frames.action[k],
                            "action_is_pad": frames.action_is_pad[k],
                            "hand_is_pad": frames.hand_is_pad[k],
                            "task": task,
                        }
                    )
                    bar.update()
                save_episode(dataset)
    finally:
        source.close()
    valid = np.concatenate([~f.hand_is_pad[:, 0] for f in plan.frames])
    return {
        "session": str(session.root),
        "frames": total,
        "episodes": len(plan.frames),
        "dropped_ticks": plan.dropped_ticks,
        "hand_valid_fraction": valid.mean(axis=0).round(4).tolist(),
        "T_device_camera": np.asarray(source.T_device_camera).round(9).tolist(),
    }


def convert_sessions(
    roots: list[Path],
    opts: AriaOptions,
    out: Path,
    repo_id: str,
    *,
    workers: int = 1,
    overwrite: bool = False,
    resume: bool = False,
) -> dict:
    """Aria session folders -> one LeRobotDataset at ``out`` (all or nothing); returns its record."""
    import functools

    from lerobot_egobridge.datasets.parts import DatasetSpec, convert_to_dataset

    sessions = [find_session(path) for path in roots]
    spec = DatasetSpec(repo_id, opts.fps, aria_features(opts.hands, opts.image_hw, opts.horizon), "aria_human")
    record = {"converter": "convert-aria", "options": dict(vars(opts))}
    convert_one = functools.partial(convert_session, opts=opts)
    return convert_to_dataset(
        out, sessions, convert_one, spec, record, "sessions", workers=workers, overwrite=overwrite, resume=resume
    )
