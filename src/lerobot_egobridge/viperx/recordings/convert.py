"""ViperX bimanual episodes -> LeRobotDataset on the 50 Hz control grid.

Per tick: ``observation.state`` (14) = follower joints (interpolated), ``action.joints``
(14) = leader (commanded) joints, ``action`` (14) = per arm [x, y, z, roll, pitch, yaw,
gripper] of T_arm^-1 · FK(q_cmd) in the ego-camera frame (paper: a = (T_R^aria)^-1 FK(a_raw);
euler R = Rz(yaw) Ry(pitch) Rx(roll), unwrapped over each episode), three cameras
(latest frame at or before the tick) and ``camera_age_s`` (3,) = how old each shown frame is.
Ticks where a joint stream has a hole or a camera is older than the limit end the episode.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from lerobot_egobridge.datasets.timeline import bracket, runs
from lerobot_egobridge.datasets.writer import save_episode
from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.recordings.episode import (
    JointStream,
    RobotEpisode,
    JOINT_TOLERANCE_RAD,
    LEADER_TOLERANCE_RAD,
    check_joint_limits,
    read_extrinsics,
)
from lerobot_egobridge.viperx.rig import ARMS, CAMERAS, FPS, pose_to_xyz_euler, robot_features, viperx_fk

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ViperxOptions:
    format: str = "mcap"
    image_hw: tuple[int, int] = (480, 640)
    max_joint_gap_ms: float = 100.0
    max_camera_age_ms: float = 150.0
    task: str | None = None


def _resample(
    arms: tuple[JointStream, JointStream], ticks: np.ndarray, max_gap_ns: int
) -> tuple[np.ndarray, np.ndarray]:
    """Both arms linearly interpolated at the ticks -> (T, 14) and validity (T,)."""
    values, ok = [], np.ones(len(ticks), bool)
    for arm in arms:
        lo, hi, w, valid = bracket(arm.times_ns, ticks, max_gap_ns)
        values.append((1 - w)[:, None] * arm.values[lo] + w[:, None] * arm.values[hi])
        ok &= valid
    return np.concatenate(values, axis=1), ok


def cartesian_actions(q_cmd: np.ndarray, extrinsics: np.ndarray) -> np.ndarray:
    """(T, 14) commanded joints -> (T, 14) [xyz, euler, gripper] per arm in the camera frame."""
    out = []
    for a in range(2):
        arm = q_cmd[:, 7 * a : 7 * a + 7]
        pose = np.linalg.inv(extrinsics[a]) @ viperx_fk(arm[:, :6])
        vec = pose_to_xyz_euler(pose)
        vec[:, 3:] = np.unwrap(vec[:, 3:], axis=0)
        out.append(np.concatenate([vec, arm[:, 6:7]], axis=1))
    return np.concatenate(out, axis=1)


@dataclass
class RobotPlan:
    episodes: list[tuple[int, int]]
    state: np.ndarray
    action: np.ndarray
    joints: np.ndarray
    frame_index: dict[str, np.ndarray]
    age_s: np.ndarray
    dropped_ticks: int


def plan_episode(episode: RobotEpisode, extrinsics: np.ndarray, opts: ViperxOptions) -> RobotPlan:
    path = episode.source
    starts = [s.times_ns[0] for s in (*episode.follower, *episode.leader)]
    ends = [s.times_ns[-1] for s in (*episode.follower, *episode.leader)]
    start = max(*starts, *(c.times_ns[0] for c in episode.cameras.values()))
    end = min(ends)
    if end < start:
        raise EgoBridgeError(f"{path}: joint and camera streams do not overlap in time")
    for role, streams, tolerance in (("follower", episode.follower, JOINT_TOLERANCE_RAD),
                                     ("leader", episode.leader, LEADER_TOLERANCE_RAD)):  # fmt: skip
        for arm, stream in zip(ARMS, streams, strict=True):
            check_joint_limits(path, f"{role} {arm} joints", stream, tolerance)
    period = 1e9 / FPS
    ticks = start + np.round(period * np.arange(int((end - start) // period) + 1)).astype(np.int64)
    gap = int(opts.max_joint_gap_ms * 1e6)
    state, ok_state = _resample(episode.follower, ticks, gap)
    joints, ok_cmd = _resample(episode.leader, ticks, gap)
    keep = ok_state & ok_cmd
    frame_index, ages = {}, []
    for cam in CAMERAS:
        stream = episode.cameras[cam]
        idx = np.searchsorted(stream.times_ns, ticks, side="right") - 1
        age = (ticks - stream.times_ns[np.maximum(idx, 0)]) * 1e-9
        keep &= (idx >= 0) & (age <= opts.max_camera_age_ms * 1e-3)
        frame_index[cam] = idx
        ages.append(age if episode.timestamps_known else np.zeros(len(ticks)))
    episodes = runs(keep)
    if not episodes:
        raise EgoBridgeError(
            f"{path}: no 50 Hz tick has joints within {opts.max_joint_gap_ms} ms and every camera within {opts.max_camera_age_ms} ms"
        )
    action = np.zeros_like(joints)
    for s, e in episodes:
        action[s:e] = cartesian_actions(joints[s:e], extrinsics)
    return RobotPlan(episodes, state, action, joints, frame_index, np.stack(ages, axis=1), int((~keep).sum()))


def _fit(image: np.ndarray, image_hw: tuple[int, int], path: Path, cam: str) -> np.ndarray:
    if image.shape[:2] == image_hw:
        return image
    h, w = image.shape[:2]
    if abs(w / h - image_hw[1] / image_hw[0]) > 0.01:
        raise EgoBridgeError(f"{path}: camera {cam} is {w}x{h}, aspect differs from --image-size {image_hw[0]}x{image_hw[1]}")
    return cv2.resize(image, image_hw[::-1], interpolation=cv2.INTER_AREA)


def convert_episode(job: tuple[Path, np.ndarray], dataset, show_progress: bool, opts: ViperxOptions) -> dict:
    """Append one input file's episodes to an open LeRobotDataset; returns a summary."""
    path, extrinsics = job
    if opts.format == "mcap":
        from lerobot_egobridge.viperx.recordings.mcap import read_mcap_episode

        episode = read_mcap_episode(path)
    else:
        from lerobot_egobridge.viperx.recordings.hdf5 import read_hdf5_episode

        episode = read_hdf5_episode(path)
    plan = plan_episode(episode, extrinsics, opts)
    task = opts.task or path.stem
    total = sum(e - s for s, e in plan.episodes)
    if episode.truncated:
        _log.warning(f"{path}: cut off mid-write (no intact end of file); converting the {total / FPS:.1f} s that were recorded intact")
    cache: dict[str, tuple[int, np.ndarray]] = {}
    with tqdm(total=total, desc=path.name, unit="frame", disable=not show_progress) as bar:
        for s, e in plan.episodes:
            for k in range(s, e):
                frame = {
                    "observation.state": plan.state[k].astype(np.float32),
                    "action": plan.action[k].astype(np.float32),
                    "action.joints": plan.joints[k].astype(np.float32),
                    "camera_age_s": plan.age_s[k].astype(np.float32),
                    "task": task,
                }
                for cam in CAMERAS:
                    idx = int(plan.frame_index[cam][k])
                    if cache.get(cam, (-1,))[0] != idx:  # slower cameras repeat frames
                        cache[cam] = (idx, _fit(episode.cameras[cam].read(idx), opts.image_hw, path, cam))
                    frame[f"observation.images.{cam}"] = cache[cam][1]
                dataset.add_frame(frame)
                bar.update()
            save_episode(dataset)
    return {
        "input": str(path),
        "frames": total,
        "episodes": len(plan.episodes),
        "dropped_ticks": plan.dropped_ticks,
        "max_camera_age_s": np.round(plan.age_s.max(axis=0), 4).tolist(),
        "truncated": episode.truncated,
    }


SUFFIXES = {"mcap": (".mcap",), "hdf5": (".hdf5", ".h5")}


def infer_format(path: Path) -> str:
    """The recording format of a file, or of the episode files in a folder (one format only)."""
    if not path.exists():
        raise EgoBridgeError(f"{path}: input not found")
    names = [path] if path.is_file() else sorted(path.iterdir())
    found = {fmt for p in names for fmt, suffixes in SUFFIXES.items() if p.suffix in suffixes}
    if len(found) != 1:
        what = "both .mcap and .hdf5 files" if found else "no .mcap/.hdf5/.h5 files"
        raise EgoBridgeError(f"{path}: {what}; pass --format mcap or --format hdf5")
    return found.pop()


def find_recordings(path: Path, fmt: str) -> list[Path]:
    """One episode file, or the episode files of a folder in name order."""
    suffixes = SUFFIXES[fmt]
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise EgoBridgeError(f"{path}: input not found")
    files = sorted(p for p in path.iterdir() if p.suffix in suffixes)
    if not files:
        raise EgoBridgeError(f"{path}: no {'/'.join(suffixes)} files in the folder")
    return files


def convert_recordings(
    source: Path,
    extrinsics_path: Path,
    opts: ViperxOptions,
    out: Path,
    repo_id: str,
    *,
    workers: int = 1,
    overwrite: bool = False,
    resume: bool = False,
) -> dict:
    """ViperX episode files -> one LeRobotDataset at ``out`` (all or nothing); returns its record."""
    import functools

    from lerobot_egobridge.datasets.parts import DatasetSpec, convert_to_dataset

    extrinsics = read_extrinsics(extrinsics_path)
    files = find_recordings(source, opts.format)
    jobs = [(f, extrinsics) for f in files]
    spec = DatasetSpec(repo_id, FPS, robot_features(opts.image_hw, camera_age=True), "viperx_bimanual")
    record = {
        "converter": "convert-viperx",
        "options": dict(vars(opts)),
        "extrinsics": {"file": str(extrinsics_path.resolve()), "T_base_camera": extrinsics.tolist()},
    }
    convert_one = functools.partial(convert_episode, opts=opts)
    return convert_to_dataset(
        out, jobs, convert_one, spec, record, "episodes", workers=workers, overwrite=overwrite, resume=resume
    )
