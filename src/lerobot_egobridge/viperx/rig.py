"""The bimanual ViperX 300s rig: every name and size of it (defined here once), the dataset
schema of both embodiments, and the kinematics (forward kinematics, damped-least-squares IK and
the one pose <-> [xyz, euler] convention the whole plugin uses).

The chain follows the Interbotix URDF and gym-aloha's MJCF (both agree, every joint
origin has an identity rotation): each link translates by a fixed offset in its parent
frame, then rotates about its joint axis. The end effector is the URDF
``ee_gripper_link``, 0.1072 m along ``gripper_link``'s x axis (EgoMimic's FK point);
gym-aloha's calibration sites sit further out (0.15 m) and are not used.

Euler convention (used by every cartesian action in this plugin): ``[roll, pitch, yaw]``
with ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, i.e. intrinsic Z-Y'-X'' ("yaw-pitch-roll",
as in the paper), which equals extrinsic x-y-z / ROS ``rpy`` (scipy ``"xyz"`` lowercase).
Pitch lies in [-pi/2, pi/2]; roll and yaw in (-pi, pi].
"""

from __future__ import annotations

import numpy as np

# Rig.
FPS = 50  # control rate of the teleop stack and of the simulated rig (Hz)
ARMS: tuple[str, str] = ("left", "right")
CAMERAS: tuple[str, ...] = ("ego", "wrist_left", "wrist_right")  # robot cameras; the human has only "ego"
JOINT_NAMES: tuple[str, ...] = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate")
# Per arm: the 6 joint angles (rad) then the gripper normalised to 0 = closed, 1 = open.
JOINT_DIMS: tuple[str, ...] = (*JOINT_NAMES, "gripper")
# Per arm cartesian action: ee_gripper_link in the ego-camera frame.
CARTESIAN_DIMS: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw", "gripper")
HAND_DIMS: tuple[str, ...] = ("x", "y", "z")


def _per_arm(dims: tuple[str, ...]) -> list[str]:
    return [f"{arm}_{d}" for arm in ARMS for d in dims]


def robot_features(image_hw: tuple[int, int], camera_age: bool = False) -> dict[str, dict]:
    """LeRobotDataset features of robot episodes, simulated or converted: three cameras (video),
    ``observation.state`` (14 joints), ``action`` (14 cartesian), ``action.joints`` (14 joint
    targets) and, for real recordings, ``camera_age_s`` (how old each shown frame is)."""
    video = {"dtype": "video", "shape": (*image_hw, 3), "names": ["height", "width", "channels"]}
    features = {
        **{f"observation.images.{cam}": dict(video) for cam in CAMERAS},
        "observation.state": {"dtype": "float32", "shape": (14,), "names": _per_arm(JOINT_DIMS)},
        "action": {"dtype": "float32", "shape": (14,), "names": _per_arm(CARTESIAN_DIMS)},
        "action.joints": {"dtype": "float32", "shape": (14,), "names": _per_arm(JOINT_DIMS)},
    }
    if camera_age:
        features["camera_age_s"] = {"dtype": "float32", "shape": (len(CAMERAS),), "names": list(CAMERAS)}
    return features


def human_features(image_hw: tuple[int, int]) -> dict[str, dict]:
    """LeRobotDataset features of simulated human episodes: the ego camera, hand xyz as state and
    commanded hand xyz as action (left then right, ego frame)."""
    video = {"dtype": "video", "shape": (*image_hw, 3), "names": ["height", "width", "channels"]}
    return {
        "observation.images.ego": video,
        "observation.state": {"dtype": "float32", "shape": (6,), "names": _per_arm(HAND_DIMS)},
        "action": {"dtype": "float32", "shape": (6,), "names": _per_arm(HAND_DIMS)},
    }


# Kinematics.
# Offset of each joint's child link from its parent link (m), and the joint axis.
_OFFSETS = np.array(
    [
        [0.0, 0.0, 0.079],
        [0.0, 0.0, 0.04805],
        [0.05955, 0.0, 0.3],
        [0.2, 0.0, 0.0],
        [0.1, 0.0, 0.0],
        [0.069744, 0.0, 0.0],
    ]
)
_AXES = np.array([[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], dtype=float)
EE_OFFSET = 0.1072  # gripper_link -> ee_gripper_link along x (m)
JOINT_LIMITS = np.array(
    [
        [-3.14158, 3.14158],
        [-1.85005, 1.25664],
        [-1.76278, 1.6057],
        [-3.14158, 3.14158],
        [-1.8675, 2.23402],
        [-3.14158, 3.14158],
    ]
)
START_ARM_POSE = np.array([0.0, -0.96, 1.16, 0.0, -0.3, 0.0])


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation about a fixed unit axis (x, y or z) by angle (...)."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.zeros(angle.shape + (3, 3))
    i = int(np.argmax(axis))
    j, k = (i + 1) % 3, (i + 2) % 3
    rot[..., i, i] = 1.0
    rot[..., j, j] = c
    rot[..., k, k] = c
    rot[..., k, j] = s
    rot[..., j, k] = -s
    return rot


def _chain(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint origins (..., 6, 3), joint axes in the base frame (..., 6, 3) and the EE pose (..., 4, 4)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 6:
        raise ValueError(f"viperx joint vector must end in 6 values, got shape {q.shape}")
    batch = q.shape[:-1]
    rot = np.broadcast_to(np.eye(3), batch + (3, 3)).copy()
    pos = np.zeros(batch + (3,))
    origins = np.zeros(batch + (6, 3))
    axes = np.zeros(batch + (6, 3))
    for n in range(6):
        pos = pos + rot @ _OFFSETS[n]
        origins[..., n, :] = pos
        axes[..., n, :] = rot @ _AXES[n]
        rot = rot @ _axis_rotation(_AXES[n], q[..., n])
    pose = np.zeros(batch + (4, 4))
    pose[..., :3, :3] = rot
    pose[..., :3, 3] = pos + rot[..., :, 0] * EE_OFFSET
    pose[..., 3, 3] = 1.0
    return origins, axes, pose


def viperx_fk(q: np.ndarray) -> np.ndarray:
    """Pose (..., 4, 4) of ``ee_gripper_link`` in the arm's base frame for joint angles (..., 6) in rad."""
    return _chain(q)[2]


def viperx_jacobian(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Geometric Jacobian (..., 6, 6) of the EE (rows: linear velocity, then angular) and the EE pose."""
    origins, axes, pose = _chain(q)
    lever = pose[..., None, :3, 3] - origins
    jac = np.concatenate([np.cross(axes, lever), axes], axis=-1)  # (..., 6 joints, 6)
    return np.swapaxes(jac, -1, -2), pose


def _pose_error(target: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """6-vector [position error, rotation-vector error] from pose to target, in the base frame."""
    dpos = target[:3, 3] - pose[:3, 3]
    from scipy.spatial.transform import Rotation  # here, not at import: the env config (plugin start-up) reads rig names

    drot = Rotation.from_matrix(target[:3, :3] @ pose[:3, :3].T).as_rotvec()
    return np.concatenate([dpos, drot])


_CONTINUOUS = np.array([0, 3, 5])  # waist, forearm_roll, wrist_rotate: full turns, so wrap rather than clamp


def _wrap_and_clamp(q: np.ndarray) -> np.ndarray:
    q = q.copy()
    q[_CONTINUOUS] = (q[_CONTINUOUS] + np.pi) % (2 * np.pi) - np.pi
    return np.clip(q, JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])


def viperx_ik(
    target_pose: np.ndarray,
    q0: np.ndarray,
    *,
    rot_weight: float = 0.3,
    pos_tol: float = 1e-4,
    rot_tol: float = 1e-3,
    max_iters: int = 100,
    restarts: int = 20,
    seed: int = 0,
) -> tuple[np.ndarray, bool]:
    """Joint angles reaching ``target_pose`` (4x4, base frame) by damped least squares.

    Levenberg-Marquardt style: the damping shrinks after a step that lowers the weighted
    pose error and grows (step rejected) otherwise, so it behaves like Gauss-Newton far
    from singularities and stays bounded near them. It starts from ``q0`` (the current
    joints, so consecutive solutions stay close); if that stalls in a local minimum it
    retries from up to ``restarts`` random configurations whose waist faces the target.
    ``rot_weight`` (m/rad) trades orientation against position error. Continuous joints
    wrap, the others are clamped to their limits. Returns the best joints found and
    whether both tolerances (m, rad) were met.
    """
    target = np.asarray(target_pose, dtype=float)
    weights = np.array([1.0, 1.0, 1.0, rot_weight, rot_weight, rot_weight])
    rng = np.random.default_rng(seed)
    facing = np.arctan2(target[1, 3], target[0, 3])
    q = _wrap_and_clamp(np.asarray(q0, dtype=float))
    best_q, best_cost = q, np.inf
    for attempt in range(restarts + 1):
        if attempt > 0:
            q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
            q[0] = facing + np.pi * (attempt % 2) + rng.normal(0.0, 0.1)
            q = _wrap_and_clamp(q)
        jac, pose = viperx_jacobian(q)
        err = _pose_error(target, pose)
        cost = float(np.sum((weights * err) ** 2))
        damping = 0.05
        for _ in range(max_iters):
            if np.linalg.norm(err[:3]) < pos_tol and np.linalg.norm(err[3:]) < rot_tol:
                return q, True
            wjac = weights[:, None] * jac
            step = wjac.T @ np.linalg.solve(wjac @ wjac.T + damping**2 * np.eye(6), weights * err)
            q_new = _wrap_and_clamp(q + step)
            jac_new, pose_new = viperx_jacobian(q_new)
            err_new = _pose_error(target, pose_new)
            cost_new = float(np.sum((weights * err_new) ** 2))
            if cost_new < cost:
                q, jac, err, cost = q_new, jac_new, err_new, cost_new
                damping = max(damping * 0.5, 1e-4)
            else:
                damping *= 4.0
                if damping > 10.0:
                    break
        if cost < best_cost:
            best_q, best_cost = q, cost
    return best_q, False


def pose_to_xyz_euler(pose: np.ndarray) -> np.ndarray:
    """(..., 4, 4) pose -> (..., 6) [x, y, z, roll, pitch, yaw] with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pose = np.asarray(pose, dtype=float)
    flat = pose.reshape(-1, 4, 4)
    from scipy.spatial.transform import Rotation

    euler = Rotation.from_matrix(flat[:, :3, :3]).as_euler("xyz")
    return np.concatenate([flat[:, :3, 3], euler], axis=-1).reshape(pose.shape[:-2] + (6,))


def xyz_euler_to_pose(vec: np.ndarray) -> np.ndarray:
    """(..., 6) [x, y, z, roll, pitch, yaw] -> (..., 4, 4) pose; inverse of :func:`pose_to_xyz_euler`."""
    vec = np.asarray(vec, dtype=float)
    flat = vec.reshape(-1, 6)
    pose = np.zeros((flat.shape[0], 4, 4))
    from scipy.spatial.transform import Rotation

    pose[:, :3, :3] = Rotation.from_euler("xyz", flat[:, 3:]).as_matrix()
    pose[:, :3, 3] = flat[:, :3]
    pose[:, 3, 3] = 1.0
    return pose.reshape(vec.shape[:-1] + (4, 4))
