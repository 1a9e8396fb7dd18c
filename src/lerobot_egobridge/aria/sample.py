"""A synthetic Aria session in the real on-disk formats, with known ground truth.

Head motion and hand paths are closed-form functions of time (below), so a test can
compute the exact expected actions. The device trajectory is written at 1 kHz like MPS,
the hands at 30 Hz offset by 7 ms from the RGB frames (so lifting with the wrong
timestamp's pose shows), and the left hand drops out for 0.4 s (confidence -1 rows).
Between hand samples the ground-truth world hand path is the straight line joining them.

RGB is written as the documented mp4 alternative (projectaria_tools cannot write VRS):
``NAME.mp4`` + ``NAME.frames.csv`` + ``NAME.camera.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import av
import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_egobridge.aria.pose_track import invert, transform_points

FPS = 30
IMAGE_HW = (480, 640)
FOCAL_PX = 266.50860444
# Factory RGB extrinsic of a real Gen1 device (T_device_rgb), then the raw->upright turn.
_T_DEVICE_RGB = np.eye(4)
_T_DEVICE_RGB[:3, :3] = Rotation.from_quat([0.327841, 0.0383932, 0.0337177, 0.94335]).as_matrix()
_T_DEVICE_RGB[:3, 3] = [-0.00455473, -0.0116914, -0.00491879]
_RAW_FROM_UPRIGHT = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
T_DEVICE_CAMERA = _T_DEVICE_RGB @ _RAW_FROM_UPRIGHT


@dataclass(frozen=True)
class AriaSampleSpec:
    n_frames: int = 90
    start_s: float = 10.0
    hand_offset_s: float = 0.007
    left_missing_s: tuple[float, float] = (1.0, 1.4)  # relative to start_s
    pose_hole_s: tuple[float, float] | None = None  # relative to start_s; no poses inside
    seed: int = 0


def head_pose(t_s: np.ndarray) -> np.ndarray:
    """Ground-truth T_world_device (N,4,4) at device times in seconds."""
    t = np.asarray(t_s, dtype=np.float64) - 10.0
    pose = np.zeros((len(t), 4, 4))
    rotvec = np.stack([0.25 * np.sin(0.7 * t), 0.35 * t - 0.2, 0.1 * np.cos(0.5 * t)], axis=1)
    pose[:, :3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:, :3, 3] = np.stack([0.15 * np.sin(0.8 * t), 0.10 * t, 1.55 + 0.03 * np.cos(1.3 * t)], axis=1)
    pose[:, 3, 3] = 1.0
    return pose


def hand_world(t_s: np.ndarray) -> np.ndarray:
    """Ground-truth world hand points (N, 2, 3) [left, right] at the hand sample times.

    Placed in front of the camera so they show in the rendered frames.
    """
    t = np.asarray(t_s, dtype=np.float64) - 10.0
    cam = head_pose(t_s) @ T_DEVICE_CAMERA
    left_cam = np.stack([-0.12 + 0.06 * np.sin(1.1 * t), 0.10 + 0.04 * np.cos(0.9 * t), 0.40 + 0.05 * t], axis=1)
    right_cam = np.stack([0.13 + 0.05 * np.cos(1.3 * t), 0.12 + 0.03 * np.sin(0.6 * t), 0.45 - 0.04 * t], axis=1)
    return transform_points(cam[:, None], np.stack([left_cam, right_cam], axis=1))


def frame_times_ns(spec: AriaSampleSpec) -> np.ndarray:
    """RGB capture times: 30 Hz with ±0.3 ms jitter, like a real device clock."""
    jitter = np.random.default_rng(spec.seed).uniform(-3e5, 3e5, spec.n_frames)
    return (spec.start_s * 1e9 + np.arange(spec.n_frames) * 1e9 / FPS + jitter).astype(np.int64)


def hand_times_ns(spec: AriaSampleSpec) -> np.ndarray:
    n = spec.n_frames + 6
    return (spec.start_s * 1e9 + (spec.hand_offset_s - 3 / FPS) * 1e9 + np.arange(n) * 1e9 / FPS).astype(np.int64)


def pose_times_ns(spec: AriaSampleSpec) -> np.ndarray:
    t = np.arange(int((spec.start_s - 0.5) * 1e3), int((spec.start_s + spec.n_frames / FPS + 0.5) * 1e3)) * 1_000_000
    if spec.pose_hole_s is not None:
        lo, hi = (int((spec.start_s + s) * 1e9) for s in spec.pose_hole_s)
        t = t[(t < lo) | (t > hi)]
    return t


def left_present(spec: AriaSampleSpec, times_ns: np.ndarray) -> np.ndarray:
    rel = times_ns * 1e-9 - spec.start_s
    return ~((rel >= spec.left_missing_s[0]) & (rel < spec.left_missing_s[1]))


def write_trajectory_csv(path: Path, times_ns: np.ndarray) -> None:
    """slam/closed_loop_trajectory.csv of the ground-truth head motion at the given times."""
    pose = head_pose(times_ns * 1e-9)
    quat = Rotation.from_matrix(pose[:, :3, :3]).as_quat()
    cols = ["graph_uid", "tracking_timestamp_us", "utc_timestamp_ns"]
    cols += [f"t{a}_world_device" for a in "xyz"] + [f"q{a}_world_device" for a in "xyzw"]
    cols += [f"device_linear_velocity_{a}_device" for a in "xyz"] + [f"angular_velocity_{a}_device" for a in "xyz"]
    cols += [f"gravity_{a}_world" for a in "xyz"] + ["quality_score"]
    with path.open("w") as f:
        f.write(",".join(cols) + "\n")
        for t, p, q in zip(times_ns, pose[:, :3, 3], quat, strict=True):
            nums = [*p, *q, 0, 0, 0, 0, 0, 0, 0, 0, -9.81, 1.0]
            f.write(f"sample-graph,{t // 1000},-1," + ",".join(f"{v:.10f}" for v in nums) + "\n")


def write_hand_tracking_csv(path: Path, spec: AriaSampleSpec, times_ns: np.ndarray) -> None:
    """hand_tracking_results.csv (v2 layout, 155 columns); every landmark sits at the palm
    except the wrist (landmark 5), 6 cm away."""
    device = transform_points(invert(head_pose(times_ns * 1e-9))[:, None], hand_world(times_ns * 1e-9))
    present = np.stack([left_present(spec, times_ns), np.ones(len(times_ns), bool)], axis=1)
    cols = ["tracking_timestamp_us"]
    for hand in ("left", "right"):
        cols += [f"{hand}_tracking_confidence"] + [f"t{a}_{hand}_landmark_{i}_device" for i in range(21) for a in "xyz"]
    for hand in ("left", "right"):
        cols += [f"t{a}_{hand}_device_wrist" for a in "xyz"] + [f"q{a}_{hand}_device_wrist" for a in "xyzw"]
    for hand in ("left", "right"):
        cols += [f"n{a}_{hand}_{part}_device" for part in ("palm", "wrist") for a in "xyz"]
    with path.open("w") as f:
        f.write(",".join(cols) + "\n")
        for n, t in enumerate(times_ns):
            row: list[float] = [t // 1000]
            wrists, normals = [], []
            for h in range(2):
                palm = device[n, h] if present[n, h] else np.zeros(3)
                marks = np.tile(palm, (21, 1))
                if present[n, h]:
                    marks[5] = palm + [0.0, 0.06, 0.0]
                row += [1.0 if present[n, h] else -1.0, *marks.ravel()]
                wrists += [*marks[5], 0, 0, 0, 1]
                normals += [0, 0, 1, 0, 0, 1] if present[n, h] else [0] * 6
            f.write(
                ",".join(str(int(v)) if i == 0 else f"{v:.10f}" for i, v in enumerate(row + wrists + normals)) + "\n"
            )


def _render(times_ns: np.ndarray, spec: AriaSampleSpec) -> np.ndarray:
    """Frames showing the two hands as discs (left red, right green) over a gradient."""
    h, w = IMAGE_HW
    base = np.zeros((h, w, 3), np.uint8)
    base[..., 2] = np.linspace(60, 200, w, dtype=np.uint8)[None]
    base[..., 1] = np.linspace(40, 120, h, dtype=np.uint8)[:, None]
    cam = transform_points(invert(head_pose(times_ns * 1e-9) @ T_DEVICE_CAMERA)[:, None], hand_world(times_ns * 1e-9))
    frames = np.repeat(base[None], len(times_ns), axis=0)
    present = np.stack([left_present(spec, times_ns), np.ones(len(times_ns), bool)], axis=1)
    for n in range(len(times_ns)):
        for hand, color in ((0, (230, 40, 40)), (1, (40, 230, 40))):
            x, y, z = cam[n, hand]
            if present[n, hand] and z > 0.05:
                u, v = FOCAL_PX * x / z + (w - 1) / 2, FOCAL_PX * y / z + (h - 1) / 2
                cv2.circle(frames[n], (int(round(u)), int(round(v))), int(12 / z), color, -1)
    return frames


def _write_video(path: Path, frames: np.ndarray) -> None:
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=FPS)
        stream.height, stream.width = frames.shape[1:3]
        stream.pix_fmt = "yuv420p"
        for image in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")))
        container.mux(stream.encode())


def write_aria_sample(session_dir: Path, spec: AriaSampleSpec = AriaSampleSpec(), name: str = "sample") -> Path:
    """Write one session folder (``NAME.mp4`` + sidecars + ``mps_NAME_vrs/``); returns it."""
    slam = session_dir / f"mps_{name}_vrs" / "slam"
    hands_dir = session_dir / f"mps_{name}_vrs" / "hand_tracking"
    slam.mkdir(parents=True)
    hands_dir.mkdir(parents=True)
    write_trajectory_csv(slam / "closed_loop_trajectory.csv", pose_times_ns(spec))
    write_hand_tracking_csv(hands_dir / "hand_tracking_results.csv", spec, hand_times_ns(spec))
    frames_ns = frame_times_ns(spec)
    _write_video(session_dir / f"{name}.mp4", _render(frames_ns, spec))
    with (session_dir / f"{name}.frames.csv").open("w") as f:
        f.write("frame_index,capture_timestamp_ns\n" + "".join(f"{i},{t}\n" for i, t in enumerate(frames_ns)))
    camera = {
        "T_device_camera": T_DEVICE_CAMERA.tolist(),
        "width": IMAGE_HW[1],
        "height": IMAGE_HW[0],
        "fx": FOCAL_PX,
        "fy": FOCAL_PX,
        "cx": (IMAGE_HW[1] - 1) / 2,
        "cy": (IMAGE_HW[0] - 1) / 2,
    }
    (session_dir / f"{name}.camera.json").write_text(json.dumps(camera, indent=1))
    return session_dir
