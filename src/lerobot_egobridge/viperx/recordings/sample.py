"""Synthetic ViperX bimanual episodes in the real formats, with known ground truth:
ROS 2 MCAP (follower/leader JointState at 100 Hz on their own clocks, JPEG cameras at 30
and 60 Hz, the ego camera with a zero header stamp as Eve's Aria node publishes it) and
ALOHA HDF5 (50 Hz, JPEG-compressed images). Joint paths are closed-form functions of time;
the leader runs 60 ms ahead of the follower.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import h5py
import numpy as np

from lerobot_egobridge.viperx.rig import START_ARM_POSE

DURATION_S = 2.0
START_NS = 1_000_000_000
LEAD_S = 0.06
GRIPPER = {"follower_close": 0.0440, "follower_open": 0.0579, "leader_close": -0.4, "leader_open": 0.03}
IMAGE_HW = (480, 640)
JOINT_NAMES_9 = [
    "waist",
    "shoulder",
    "elbow",
    "forearm_roll",
    "wrist_angle",
    "wrist_rotate",
    "gripper",
    "left_finger",
    "right_finger",
]
# EgoMimic's published ariaJul29 hand-eye calibration (rotation rows, translation), re-orthonormalised.
_ARIA_JUL29 = {
    "left": (
        [[-0.0270, -0.7784, 0.6272], [0.9996, -0.0147, 0.0248], [-0.0101, 0.6276, 0.7785]],
        [0.1222, 0.1767, 0.0042],
    ),
    "right": (
        [[0.0728, -0.8176, 0.5712], [0.9973, 0.0584, -0.0435], [0.0022, 0.5728, 0.8197]],
        [0.1204, -0.3169, -0.0374],
    ),
}


def extrinsics() -> np.ndarray:
    """(2, 4, 4) camera pose in each arm's base frame [left, right]."""
    mats = np.zeros((2, 4, 4))
    for a, (rot, trans) in enumerate(_ARIA_JUL29.values()):
        u, _, vt = np.linalg.svd(np.array(rot))
        mats[a, :3, :3] = u @ vt
        mats[a, :3, 3] = trans
        mats[a, 3, 3] = 1.0
    return mats


def follower_q(t_s: np.ndarray) -> np.ndarray:
    """Ground-truth follower state (N, 14): per arm 6 joints (rad) + gripper in 0..1."""
    t = np.asarray(t_s, dtype=np.float64)[:, None]
    out = []
    for sign in (1.0, -1.0):
        amp = np.array([0.3, 0.15, 0.2, 0.25, 0.2, 0.4]) * sign
        joints = START_ARM_POSE + amp * np.sin(1.3 * t + np.arange(6) * 0.5)
        grip = 0.5 + 0.4 * np.sin(2.0 * t + (0.0 if sign > 0 else 1.0))
        out.append(np.concatenate([joints, grip], axis=1))
    return np.concatenate(out, axis=1)


def leader_q(t_s: np.ndarray) -> np.ndarray:
    """Ground-truth command (N, 14): the follower's path, LEAD_S ahead."""
    return follower_q(np.asarray(t_s) + LEAD_S)


def _frame(camera: int, t_s: float) -> np.ndarray:
    h, w = IMAGE_HW
    image = np.zeros((h, w, 3), np.uint8)
    image[..., camera] = np.linspace(40, 220, w, dtype=np.uint8)[None]
    x = int((t_s / DURATION_S) * (w - 40)) + 20
    cv2.circle(image, (x, h // 2), 18, (255, 255, 255), -1)
    return image


def _jpeg(image: np.ndarray) -> bytes:
    return cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()


_HEADER = "=" * 80 + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
_JOINT_STATE = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n" + _HEADER
)
_COMPRESSED = "std_msgs/Header header\nstring format\nuint8[] data\n" + _HEADER


def joint_times_ns(role: str, arm: str) -> np.ndarray:
    offset = {"follower": 3_000_000, "leader": 7_000_000}[role] + (1_000_000 if arm == "right" else 0)
    return START_NS + offset + np.arange(int(DURATION_S * 100) + 1) * 10_000_000


def camera_times_ns(camera: str) -> np.ndarray:
    rate = 30 if camera == "ego" else 60
    return START_NS + 5_000_000 + (np.arange(int(DURATION_S * rate)) * 1e9 / rate).astype(np.int64)


def _joint_message(role: str, arm: int, t_ns: int) -> dict:
    q = (follower_q if role == "follower" else leader_q)(np.array([(t_ns - START_NS) * 1e-9]))[0, 7 * arm : 7 * arm + 7]
    close, open_ = GRIPPER[f"{role}_close"], GRIPPER[f"{role}_open"]
    raw = close + q[6] * (open_ - close)
    # Follower: the finger position (m) is the measured gripper; leader: the servo angle (rad).
    gripper, finger = (0.8, raw) if role == "follower" else (raw, 0.03)
    stamp = {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}
    return {
        "header": {"stamp": stamp, "frame_id": ""},
        "name": JOINT_NAMES_9,
        "position": [*q[:6].tolist(), gripper, finger, -finger],
        "velocity": [],
        "effort": [],
    }


CAMERA_TOPICS = {
    "ego": "/cam_high/compressed",
    "wrist_left": "/cam_left_wrist/camera/color/image_rect_raw/compressed",
    "wrist_right": "/cam_right_wrist/camera/color/image_rect_raw/compressed",
}


def write_mcap_episode(path: Path) -> None:
    from mcap_ros2.writer import Writer

    with path.open("wb") as stream, Writer(stream) as writer:
        joint_schema = writer.register_msgdef("sensor_msgs/msg/JointState", _JOINT_STATE)
        image_schema = writer.register_msgdef("sensor_msgs/msg/CompressedImage", _COMPRESSED)
        writer.add_metadata("gripper", {k: repr(v) for k, v in GRIPPER.items()})
        writer.add_metadata("episode", {"fps": "50", "robot": "eve_vx300s", "source": "lerobot-egobridge make-sample"})
        events = []
        for role in ("follower", "leader"):
            for a, arm in enumerate(("left", "right")):
                for t in joint_times_ns(role, arm):
                    events.append(
                        (int(t), f"/{role}_{arm}/joint_states", joint_schema, _joint_message(role, a, int(t)))
                    )
        for c, (cam, topic) in enumerate(CAMERA_TOPICS.items()):
            for t in camera_times_ns(cam):
                # Eve's Aria node leaves header.stamp at zero; readers must fall back to log time.
                stamp = (
                    {"sec": 0, "nanosec": 0} if cam == "ego" else {"sec": int(t // 10**9), "nanosec": int(t % 10**9)}
                )
                msg = {
                    "header": {"stamp": stamp, "frame_id": cam},
                    "format": "jpeg",
                    "data": _jpeg(_frame(c, (t - START_NS) * 1e-9)),
                }
                events.append((int(t), topic, image_schema, msg))
        for t, topic, schema, msg in sorted(events, key=lambda e: e[0]):
            writer.write_message(topic, schema, msg, log_time=t, publish_time=t)


def write_hdf5_episode(path: Path, n_steps: int = 100, compress: bool = True) -> None:
    t = np.arange(n_steps) * 0.02
    with h5py.File(path, "w") as f:
        f.attrs["sim"] = False
        f.attrs["compress"] = compress
        f.create_dataset("observations/qpos", data=follower_q(t).astype(np.float32))
        f.create_dataset("observations/qvel", data=np.zeros((n_steps, 14), np.float32))
        f.create_dataset("observations/effort", data=np.zeros((n_steps, 14), np.float32))
        f.create_dataset("action", data=leader_q(t).astype(np.float32))
        for c, cam in enumerate(("cam_high", "cam_left_wrist", "cam_right_wrist")):
            frames = [_frame(c, float(s)) for s in t]
            if compress:
                rows = [np.frombuffer(_jpeg(im), np.uint8) for im in frames]
                padded = np.zeros((n_steps, max(len(r) for r in rows)), np.uint8)
                for i, r in enumerate(rows):
                    padded[i, : len(r)] = r
                f.create_dataset(f"observations/images/{cam}", data=padded)
            else:
                f.create_dataset(f"observations/images/{cam}", data=np.stack(frames), chunks=(1, *IMAGE_HW, 3))


def write_viperx_samples(root: Path, count: int) -> None:
    """``root/mcap/episode_<i>.mcap``, ``root/hdf5/episode_<i>.hdf5`` and ``root/extrinsics.json``."""
    (root / "mcap").mkdir(parents=True)
    (root / "hdf5").mkdir()
    for i in range(count):
        write_mcap_episode(root / "mcap" / f"episode_{i}.mcap")
        write_hdf5_episode(root / "hdf5" / f"episode_{i}.hdf5")
    mats = extrinsics()
    (root / "extrinsics.json").write_text(json.dumps({"left": mats[0].tolist(), "right": mats[1].tolist()}, indent=1))
