"""ViperX episode MCAP (ROS 2 profile, CDR; formats_viperx.md §4.3) -> RobotEpisode.

Topics are matched by pattern so common namings resolve: ``/follower_{left,right}/joint_states``
(or ``puppet_``) is the state, ``/leader_{left,right}/joint_states`` (or ``master_``) the
command, cameras ``*cam_high*``/``*camera_high*`` (ego), ``*left_wrist*``/``*wrist_left*``,
``*right_wrist*``/``*wrist_right*`` as sensor_msgs CompressedImage (JPEG/PNG) or Image
(rgb8/bgr8). Joints are taken by name; grippers are normalised with the constants in the
file's ``gripper`` metadata record, else the defaults below.
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import cv2
import numpy as np

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.recordings.episode import (
    CameraStream,
    JointStream,
    RobotEpisode,
    check_times,
)
from lerobot_egobridge.viperx.rig import ARMS, JOINT_NAMES

# (close, open): follower finger position (m, Trossen ALOHA), leader servo angle (rad, Eve).
DEFAULT_GRIPPER = {"follower_close": 0.0440, "follower_open": 0.0579, "leader_close": -0.4, "leader_open": 0.03}
_JOINT_TOPIC = re.compile(r"(?P<role>follower|puppet|leader|master)_?(?P<arm>left|right).*joint_states")
_CAMERA_TOPIC = {
    "ego": re.compile(r"cam(era)?_high"),
    "wrist_left": re.compile(r"(left_wrist|wrist_left)"),
    "wrist_right": re.compile(r"(right_wrist|wrist_right)"),
}


def _stamp(message, log_time_ns: int) -> int:
    """Sensor time from header.stamp; a zero stamp (Eve's Aria node sets none) -> log time."""
    stamp = getattr(getattr(message, "header", None), "stamp", None)
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec) if stamp is not None else 0
    return ns or log_time_ns


def _decode_image(path: Path, topic: str, message) -> np.ndarray:
    data = np.frombuffer(bytes(message.data), dtype=np.uint8)
    if hasattr(message, "format"):  # CompressedImage
        image = cv2.imdecode(data, cv2.IMREAD_COLOR)
        if image is None:
            raise EgoBridgeError(f"{path}: {topic} holds an undecodable {message.format} image")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    if message.encoding not in ("rgb8", "bgr8") or data.size != message.height * message.width * 3:
        raise EgoBridgeError(
            f"{path}: {topic} image encoding {message.encoding} ({message.width}x{message.height}) is not rgb8/bgr8"
        )
    image = data.reshape(message.height, message.width, 3)
    return image if message.encoding == "rgb8" else image[..., ::-1].copy()


def _joint_values(path: Path, topic: str, message, role: str, gripper: dict[str, float]) -> np.ndarray:
    names = list(message.name)
    position = list(message.position)
    want = [*JOINT_NAMES, "gripper" if role == "leader" else "left_finger"]
    missing = [n for n in want if n not in names]
    if missing:
        raise EgoBridgeError(f"{path}: {topic} JointState lacks joint '{missing[0]}'")
    raw = np.array([position[names.index(n)] for n in want], dtype=np.float64)
    close, open_ = gripper[f"{role}_close"], gripper[f"{role}_open"]
    raw[6] = (raw[6] - close) / (open_ - close)
    return raw


def _read_gripper_calibration(reader, gripper: dict[str, float]) -> None:
    """Update ``gripper`` from the bag's ``gripper`` metadata record, as far as the bag reads."""
    for record in reader.iter_metadata():
        if record.name == "gripper":
            gripper.update({k: float(v) for k, v in record.metadata.items() if k in DEFAULT_GRIPPER})


def _ends_with_magic(path: Path) -> bool:
    """A complete MCAP file ends with the same 8-byte magic it starts with, after its footer."""
    with path.open("rb") as f:
        head = f.read(8)
        f.seek(max(0, path.stat().st_size - 8))
        return len(head) == 8 and f.read(8) == head


def _first_gripper_record(path: Path) -> dict[str, float] | None:
    """The gripper calibration of a cut-off bag (written at its start), read up to the tear."""
    from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
    from mcap.reader import NonSeekingReader

    found: dict[str, float] = {}
    with contextlib.suppress(EndOfFile, RecordLengthLimitExceeded), path.open("rb") as stream:
        for record in NonSeekingReader(stream).iter_metadata():
            if record.name == "gripper":
                found = {k: float(v) for k, v in record.metadata.items() if k in DEFAULT_GRIPPER}
                break
    return found or None


def read_mcap_episode(path: Path) -> RobotEpisode:
    """Read an episode bag. A bag cut off mid-write (no footer: power loss, a full disk) is read as
    far as its records are intact; ``RobotEpisode.truncated`` says so, and the converter warns."""
    from mcap.exceptions import EndOfFile, McapError, RecordLengthLimitExceeded
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_ros2.decoder import DecoderFactory

    joints: dict[tuple[str, str], list[tuple[int, np.ndarray]]] = {}
    images: dict[str, list[tuple[int, object]]] = {key: [] for key in _CAMERA_TOPIC}
    image_topics: dict[str, str] = {}

    def sink(topic: str, message, decoded, gripper: dict[str, float]) -> None:
        if m := _JOINT_TOPIC.search(topic):
            role = "leader" if m["role"] in ("leader", "master") else "follower"
            values = _joint_values(path, topic, decoded, role, gripper)
            joints.setdefault((role, m["arm"]), []).append((_stamp(decoded, message.log_time), values))
            return
        for key, pattern in _CAMERA_TOPIC.items():
            if pattern.search(topic) and hasattr(decoded, "data"):
                if image_topics.setdefault(key, topic) != topic:
                    raise EgoBridgeError(f"{path}: two topics map to camera {key}: {image_topics[key]}, {topic}")
                images[key].append((_stamp(decoded, message.log_time), decoded))
                return

    readable = (McapError, EOFError, ValueError, OSError, KeyError, IndexError, AssertionError)
    truncated = not _ends_with_magic(path)
    try:
        with path.open("rb") as stream:
            # A bag without its end (cut off mid-write) has no footer or summary: read its records
            # in order, keeping every intact one; only the torn last record may fail.
            reader = (NonSeekingReader if truncated else make_reader)(stream, decoder_factories=[DecoderFactory()])
            gripper = dict(DEFAULT_GRIPPER)
            if not truncated:
                _read_gripper_calibration(reader, gripper)
            elif (calibration := _first_gripper_record(path)) is not None:
                gripper.update(calibration)
            for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                sink(channel.topic, message, decoded, gripper)
    except EgoBridgeError:
        raise
    except (EndOfFile, RecordLengthLimitExceeded) as err:
        if not truncated or not joints:
            raise EgoBridgeError(f"{path}: not a readable MCAP episode ({type(err).__name__}: {str(err)[:120]})") from None
    except readable as err:
        raise EgoBridgeError(f"{path}: not a readable MCAP episode ({type(err).__name__}: {str(err)[:120]})") from None
    if truncated and not joints:
        raise EgoBridgeError(f"{path}: cut off before any joint message; nothing to convert")

    streams: dict[str, tuple[JointStream, JointStream]] = {}
    for role in ("follower", "leader"):
        per_arm = []
        for arm in ARMS:
            samples = joints.get((role, arm))
            if not samples:
                raise EgoBridgeError(f"{path}: no /{role}_{arm}/joint_states messages")
            times = np.array([t for t, _ in samples], dtype=np.int64)
            check_times(path, f"/{role}_{arm}/joint_states", times)
            per_arm.append(JointStream(times, np.stack([v for _, v in samples])))
        streams[role] = (per_arm[0], per_arm[1])
    cameras = {}
    for key, samples in images.items():
        if not samples:
            raise EgoBridgeError(
                f"{path}: no images for camera {key} (topics seen: {', '.join(sorted(image_topics.values())) or 'none'})"
            )
        times = np.array([t for t, _ in samples], dtype=np.int64)
        check_times(path, image_topics[key], times)
        messages = [m for _, m in samples]
        topic = image_topics[key]
        cameras[key] = CameraStream(times, lambda i, msgs=messages, t=topic: _decode_image(path, t, msgs[i]))
    return RobotEpisode(path, streams["follower"], streams["leader"], cameras, timestamps_known=True, truncated=truncated)

