"""ViperX 300s kinematics against MuJoCo's own body poses on gym-aloha's model."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")  # mujoco picks its GL backend at import; the env tests render

import gym_aloha
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_egobridge.viperx.rig import (
    EE_OFFSET,
    JOINT_LIMITS,
    JOINT_NAMES,
    START_ARM_POSE,
    pose_to_xyz_euler,
    viperx_fk,
    viperx_ik,
    viperx_jacobian,
    xyz_euler_to_pose,
)

ALOHA_XML = Path(gym_aloha.__file__).parent / "assets" / "bimanual_viperx_transfer_cube.xml"


def _body_pose(data: mujoco.MjData, name: str) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = data.body(name).xmat.reshape(3, 3)
    pose[:3, 3] = data.body(name).xpos
    return pose


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1], size=(n, 6))


@pytest.mark.parametrize("side", ["left", "right"])
def test_fk_matches_mujoco_gym_aloha(side: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(ALOHA_XML))
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(f"vx300s_{side}/{n}").id] for n in JOINT_NAMES]
    qs = _random_q(np.random.default_rng(0), 50)
    ours = viperx_fk(qs)  # batched
    for q, pose in zip(qs, ours):
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        base = _body_pose(data, f"vx300s_{side}")
        gripper = _body_pose(data, f"vx300s_{side}/gripper_link")
        ee = gripper @ np.array([[1, 0, 0, EE_OFFSET], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        expected = np.linalg.inv(base) @ ee
        np.testing.assert_allclose(pose[:3, 3], expected[:3, 3], atol=1e-6)
        np.testing.assert_allclose(pose[:3, :3], expected[:3, :3], atol=1e-6)


def test_fk_known_poses() -> None:
    # Zero pose: arm stretched along x; sum of the x offsets, z = 0.079 + 0.04805 + 0.3.
    np.testing.assert_allclose(viperx_fk(np.zeros(6))[:3, 3], [0.536494, 0.0, 0.42705], atol=1e-9)
    np.testing.assert_allclose(viperx_fk(np.zeros(6))[:3, :3], np.eye(3), atol=1e-12)
    # Waist by 90 deg swings the stretched arm onto +y.
    np.testing.assert_allclose(viperx_fk([np.pi / 2, 0, 0, 0, 0, 0])[:3, 3], [0.0, 0.536494, 0.42705], atol=1e-9)
    assert viperx_fk(np.zeros((3, 2, 6))).shape == (3, 2, 4, 4)


def test_jacobian_matches_finite_differences() -> None:
    q = np.array([0.3, -0.5, 0.7, 0.2, -0.4, 0.9])
    jac, pose = viperx_jacobian(q)
    eps = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = eps
        plus, minus = viperx_fk(q + dq), viperx_fk(q - dq)
        np.testing.assert_allclose(jac[:3, j], (plus[:3, 3] - minus[:3, 3]) / (2 * eps), atol=1e-6)
        drot = Rotation.from_matrix(plus[:3, :3] @ minus[:3, :3].T).as_rotvec() / (2 * eps)
        np.testing.assert_allclose(jac[3:, j], drot, atol=1e-6)


def test_ik_reaches_random_reachable_targets() -> None:
    targets = viperx_fk(_random_q(np.random.default_rng(1), 40))
    for target in targets:
        q, ok = viperx_ik(target, START_ARM_POSE)
        reached = viperx_fk(q)
        assert ok
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 2e-3
        assert np.all(q >= JOINT_LIMITS[:, 0]) and np.all(q <= JOINT_LIMITS[:, 1])


def test_ik_tracks_small_moves_from_current_joints() -> None:
    rng = np.random.default_rng(2)
    q = START_ARM_POSE.copy()
    for _ in range(20):
        goal = np.clip(q + rng.normal(0, 0.03, 6), JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        target = viperx_fk(goal)
        q_new, ok = viperx_ik(target, q, restarts=0)
        assert ok
        assert np.linalg.norm(viperx_fk(q_new)[:3, 3] - target[:3, 3]) < 1e-4
        assert np.abs(q_new - q).max() < 0.5  # stayed on the same branch
        q = q_new


def test_ik_reports_unreachable_target() -> None:
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.3]  # 2 m away; the arm reaches about 0.75 m
    _, ok = viperx_ik(target, START_ARM_POSE, restarts=2)
    assert not ok


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i] = r[j, j] = c
    r[j, i], r[i, j] = s, -s
    return r


def test_euler_convention_is_rz_ry_rx() -> None:
    roll, pitch, yaw = 0.3, -0.7, 2.1
    pose = np.eye(4)
    pose[:3, :3] = _rot(2, yaw) @ _rot(1, pitch) @ _rot(0, roll)
    pose[:3, 3] = [0.1, -0.2, 0.3]
    np.testing.assert_allclose(pose_to_xyz_euler(pose), [0.1, -0.2, 0.3, roll, pitch, yaw], atol=1e-12)
    np.testing.assert_allclose(xyz_euler_to_pose([0.1, -0.2, 0.3, roll, pitch, yaw]), pose, atol=1e-12)


def test_euler_round_trip_batched() -> None:
    poses = viperx_fk(_random_q(np.random.default_rng(3), 12)).reshape(3, 4, 4, 4)
    vec = pose_to_xyz_euler(poses)
    assert vec.shape == (3, 4, 6)
    assert np.all(np.abs(vec[..., 4]) <= np.pi / 2 + 1e-12)
    np.testing.assert_allclose(xyz_euler_to_pose(vec), poses, atol=1e-10)
