"""MuJoCo model of the bimanual ViperX rig (Eve layout) for either embodiment.

Geometry follows formats_viperx.md section 6: world X forward, Y left, Z up; arm bases at
(0, +-0.25, 1.2) rotated 180 deg about X; table top at 0.76 m spanning x 0.15..0.75; the
ego camera placed from EgoMimic's left-arm hand-eye calibration (``ariaJul29``), i.e.
world-from-camera = world-from-left-base @ T_left. The camera frame used for every
cartesian quantity ("ego frame") is the OpenCV one: x right, y down, z optical axis.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "osmesa")  # CPU-only hosts: EGL needs a GPU device here

import gym_aloha  # noqa: E402
import mujoco  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from lerobot_egobridge.viperx.rig import ARMS, EE_OFFSET  # noqa: E402

ASSETS = Path(__file__).parent / "assets"
ALOHA_ASSETS = Path(gym_aloha.__file__).parent / "assets"

BASE_Y = 0.25  # each arm base sits this far left/right of the midline (m)
BASE_Z = 1.20  # base mounting height (m)
TABLE_Z = 0.76  # table-top height (m)
TABLE_X = (0.15, 0.75)
TABLE_HALF_Y = 0.62
EGO_NATIVE_SIZE = (480, 640)  # (height, width) of the Aria image after undistortion
EGO_FOVY_DEG = 84.0
WRIST_FOVY_DEG = 58.0  # RealSense D405

# EgoMimic ariaJul29, left arm: camera pose in the (inverted) left arm's base frame.
_T_LEFT_CAM_ROT = np.array(
    [[-0.0270, -0.7784, 0.6272], [0.9996, -0.0147, 0.0248], [-0.0101, 0.6276, 0.7785]]
)
_T_LEFT_CAM_POS = np.array([0.1222, 0.1767, 0.0042])
# OpenCV camera axes -> MuJoCo camera axes (MuJoCo looks along -z with +y up).
_CV_TO_MJ = np.diag([1.0, -1.0, -1.0])


def _orthonormal(rot: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(rot)
    return u @ vt


def _pose(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = pos
    return out


def world_from_left_base() -> np.ndarray:
    """Nominal pose of the left arm base: at (0, BASE_Y, BASE_Z), rotated 180 deg about X."""
    return _pose(np.diag([1.0, -1.0, -1.0]), np.array([0.0, BASE_Y, BASE_Z]))


def world_from_ego_cv() -> np.ndarray:
    """Ego camera pose in the world, OpenCV axes (the frame cartesian actions use)."""
    return world_from_left_base() @ _pose(_orthonormal(_T_LEFT_CAM_ROT), _T_LEFT_CAM_POS)


def _mj_quat(rot: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return f"{w:.9f} {x:.9f} {y:.9f} {z:.9f}"


def _wrist_camera_quat(tilt: float) -> list[float]:
    """MuJoCo camera orientation in gripper_link: looking along +x, tilted ``tilt`` rad toward -z."""
    look = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])
    up = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    rot = np.stack([np.cross(up, -look), up, -look], axis=1)  # columns: camera x, y, z in parent
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    return [w, x, y, z]


@dataclass(frozen=True)
class SceneSpec:
    """What goes into one compiled model: embodiment, task MJCF and the largest render size."""

    embodiment: str  # "robot" or "human"
    task_xml: str
    max_height: int = EGO_NATIVE_SIZE[0]
    max_width: int = EGO_NATIVE_SIZE[1]


def build_model(spec: SceneSpec) -> mujoco.MjModel:
    """Compile the rig for one embodiment, with the task's bodies inserted into the world."""
    if spec.embodiment not in ("robot", "human"):
        raise ValueError(f"embodiment must be 'robot' or 'human', got {spec.embodiment!r}")
    fill = {"aloha_dir": str(ALOHA_ASSETS), "base_y": f"{BASE_Y}", "base_z": f"{BASE_Z}"}
    if spec.embodiment == "robot":
        bodies = (ASSETS / "viperx_robot_arms.xml").read_text().format(**fill)
        actuators = (ASSETS / "viperx_robot_actuators.xml").read_text()
        aloha_assets = f'<include file="{ALOHA_ASSETS}/vx300s_dependencies.xml"/>'
    else:
        bodies = (ASSETS / "viperx_human_hands.xml").read_text().format(**fill)
        actuators, aloha_assets = "", ""
    ego = world_from_ego_cv()
    table_half_x = (TABLE_X[1] - TABLE_X[0]) / 2
    xml = (ASSETS / "viperx_rig.xml").read_text().format(
        aloha_dir=str(ALOHA_ASSETS),
        aloha_assets=aloha_assets,
        offwidth=max(spec.max_width, EGO_NATIVE_SIZE[1]),
        offheight=max(spec.max_height, EGO_NATIVE_SIZE[0]),
        post_z=(BASE_Z + 0.1) / 2,
        post_half=(BASE_Z + 0.1) / 2,
        bar_z=BASE_Z + 0.015,
        table_x=sum(TABLE_X) / 2,
        table_half_x=table_half_x,
        table_half_y=TABLE_HALF_Y,
        table_center_z=TABLE_Z - 0.02,
        stand_z=(TABLE_Z - 0.04) / 2,
        stand_half=(TABLE_Z - 0.04) / 2,
        ego_pos=" ".join(f"{v:.9f}" for v in ego[:3, 3]),
        ego_quat=_mj_quat(ego[:3, :3] @ _CV_TO_MJ),
        embodiment_bodies=bodies,
        task_bodies=spec.task_xml,
        embodiment_actuators=actuators,
    )
    mj_spec = mujoco.MjSpec.from_string(xml)
    if spec.embodiment == "robot":
        _finish_arms(mj_spec)
    return mj_spec.compile()


def _finish_arms(mj_spec: mujoco.MjSpec) -> None:
    """Gravity compensation, wrist cameras and EE sites, which gym-aloha's trees lack."""
    for body in mj_spec.bodies:
        if body.name.startswith("vx300s_"):
            body.gravcomp = 1.0
    for joint in mj_spec.joints:
        if joint.name.startswith("vx300s_"):
            joint.armature = 0.05
            joint.frictionloss = min(joint.frictionloss, 1.0)
            joint.damping = [2.0 if "finger" not in joint.name else 5.0, 0.0, 0.0]
    for side in ARMS:
        gripper = mj_spec.body(f"vx300s_{side}/gripper_link")
        gripper.add_camera(
            name=f"wrist_{side}", pos=[-0.02, 0.0, 0.075], quat=_wrist_camera_quat(0.45), fovy=WRIST_FOVY_DEG
        )
        gripper.add_site(name=f"ee_{side}", pos=[EE_OFFSET, 0.0, 0.0], size=[0.005, 0.005, 0.005], rgba=[0, 1, 0, 0])


def headless_gl_available() -> bool:
    """Whether this process can render offscreen (MUJOCO_GL=osmesa needs libosmesa6, egl a GPU)."""
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        mujoco.Renderer(model, 8, 8).close()
    except Exception:  # any backend failure means: no rendering here
        return False
    return True
