"""Gymnasium env for the bimanual ViperX rig with a ``robot`` or a ``human`` embodiment.

Both embodiments share the rig, table, task objects and the ego camera, and all their
cartesian quantities live in the ego camera frame (OpenCV axes: x right, y down, z
optical), as EgoMimic/EgoBridge express robot and Aria hand data.

robot: observation ``pixels`` {ego, wrist_left, wrist_right} + ``agent_pos`` (14: per arm
6 joint angles in rad and the gripper opening normalised 0 closed .. 1 open, left first).
Actions are 14-d, either joint targets in that same layout (``action_mode="joints"``) or
per arm [xyz (m), roll, pitch, yaw (rad, R = Rz Ry Rx, see kinematics), gripper] of
``ee_gripper_link`` in the ego frame (``"cartesian"``), turned into joint targets by
damped-least-squares IK warm-started at the previous targets (no random restarts, so the
arm never jumps branch; an unreachable target gives the closest pose on the branch).

human: two floating hands; observation ``pixels`` {ego} + ``agent_pos`` (6: palm xyz of
the left then the right hand in the ego frame); action 6-d target palm xyz, same frame,
reached within the step (clipped to a box over the table, ``HAND_WORKSPACE``).
Grasping is implicit, as a camera cannot see a human's grasp command: a free hand whose
pinch point comes within ``HAND_GRASP_RADIUS`` of the cube holds it rigidly; a held cube
that was lifted and is set back down on the table is released, and that hand must move
``HAND_REARM_DISTANCE`` away before it can grasp again.

Physics steps 2 ms, control 50 Hz (10 substeps). ``info["is_success"]``: the cube rests
on the target pad and nothing holds it; the episode then terminates.
"""

from __future__ import annotations

import weakref
from typing import Any

import gymnasium as gym
import mujoco  # noqa: E402, I001  (after viperx.scene, which picks a headless GL backend)
import numpy as np
from gymnasium import spaces

from lerobot_egobridge.viperx.rig import (
    ARMS,
    CAMERAS,
    FPS,
    JOINT_NAMES,
    START_ARM_POSE,
    pose_to_xyz_euler,
    viperx_fk,
    viperx_ik,
    xyz_euler_to_pose,
)
from lerobot_egobridge.viperx.scene import TABLE_Z, SceneSpec, build_model, world_from_ego_cv
from lerobot_egobridge.viperx.tasks import CUBE_HALF, Episode, cube_on_pad, make_task

SUBSTEPS = 10
FINGER_RANGE = (0.021, 0.057)  # left_finger slide range (m); right_finger mirrors it
HAND_START = np.array([[0.26, 0.25, 0.89], [0.26, -0.25, 0.89]])  # robot START EE points
HAND_PINCH = np.array([0.0, 0.0, -0.035])  # pinch point below the palm centre (world)
HAND_GRASP_RADIUS = 0.03
HAND_REARM_DISTANCE = 0.06
HAND_WORKSPACE = (np.array([0.05, -0.7, TABLE_Z + 0.02]), np.array([0.8, 0.7, 1.15]))
EMBODIMENT_CAMERAS = {"robot": CAMERAS, "human": ("ego",)}


def gripper_to_fingers(g: float) -> tuple[float, float]:
    """Normalised opening (0 closed, 1 open) -> (left_finger, right_finger) slide targets (m)."""
    pos = FINGER_RANGE[0] + float(np.clip(g, 0.0, 1.0)) * (FINGER_RANGE[1] - FINGER_RANGE[0])
    return pos, -pos


class ViperXEnv(gym.Env):
    """Bimanual ViperX rig; see the module docstring for spaces and conventions."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": FPS}

    def __init__(
        self,
        task: str = "quadrants",
        embodiment: str = "robot",
        action_mode: str = "cartesian",
        obs_type: str = "pixels_agent_pos",
        observation_height: int = 480,
        observation_width: int = 640,
        quadrants: tuple[int, ...] | list[int] = (0, 1, 2, 3),
        episode_length: int | None = None,
        render_mode: str = "rgb_array",
    ) -> None:
        super().__init__()
        if embodiment not in EMBODIMENT_CAMERAS:
            raise ValueError(f"embodiment must be 'robot' or 'human', got {embodiment!r}")
        if action_mode not in ("cartesian", "joints") or (embodiment == "human" and action_mode != "cartesian"):
            raise ValueError(f"action_mode {action_mode!r} is not available for the {embodiment} embodiment")
        if obs_type not in ("pixels_agent_pos", "state"):
            raise ValueError(f"obs_type must be 'pixels_agent_pos' or 'state', got {obs_type!r}")
        self.task = make_task(task, tuple(quadrants))
        self.embodiment, self.action_mode, self.obs_type = embodiment, action_mode, obs_type
        self.render_mode = render_mode
        self.height, self.width = int(observation_height), int(observation_width)
        self.episode_length = int(episode_length or self.task.episode_length)
        self.cameras = EMBODIMENT_CAMERAS[embodiment]

        self.model = build_model(SceneSpec(embodiment, self.task.xml(), self.height, self.width))
        self.data = mujoco.MjData(self.model)
        self._renderer: mujoco.Renderer | None = None
        self.world_from_ego = world_from_ego_cv()
        self.ego_from_world = np.linalg.inv(self.world_from_ego)
        self._cube_qpos = self.model.jnt_qposadr[self.model.joint("cube").id]
        self._cube_dof = self.model.jnt_dofadr[self.model.joint("cube").id]
        self._pad_geoms = {
            self.model.geom(i).name: i for i in range(self.model.ngeom) if self.model.geom(i).name.startswith("pad_")
        }
        if embodiment == "robot":
            self._setup_robot()
        else:
            self._mocap = [self.model.body_mocapid[self.model.body(f"hand_{s}").id] for s in ARMS]

        state_dim = 14 if embodiment == "robot" else 6
        spaces_dict: dict[str, spaces.Space] = {
            "agent_pos": spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float64)
        }
        if obs_type == "pixels_agent_pos":
            image = spaces.Box(0, 255, shape=(self.height, self.width, 3), dtype=np.uint8)
            spaces_dict["pixels"] = spaces.Dict({cam: image for cam in self.cameras})
        self.observation_space = spaces.Dict(spaces_dict)
        self.action_space = spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float32)
        self.episode: Episode | None = None
        self._steps = 0

    # ----- robot -----
    def _setup_robot(self) -> None:
        m = self.model
        self._arm_qpos = {
            s: np.array([m.jnt_qposadr[m.joint(f"vx300s_{s}/{n}").id] for n in JOINT_NAMES]) for s in ARMS
        }
        self._finger_qpos = {s: m.jnt_qposadr[m.joint(f"vx300s_{s}/left_finger").id] for s in ARMS}
        self._rfinger_qpos = {s: m.jnt_qposadr[m.joint(f"vx300s_{s}/right_finger").id] for s in ARMS}
        self._arm_ctrl = {s: np.array([m.actuator(f"{s}_{n}").id for n in JOINT_NAMES]) for s in ARMS}
        self._finger_ctrl = {s: (m.actuator(f"{s}_left_finger").id, m.actuator(f"{s}_right_finger").id) for s in ARMS}
        self._arm_bodies = {i for i in range(m.nbody) if m.body(i).name.startswith("vx300s_")}
        # Base frames are read from the compiled model, so FK (base frame) and the scene agree exactly.
        data = mujoco.MjData(m)
        mujoco.mj_kinematics(m, data)
        self.world_from_base = {}
        for s in ARMS:
            pose = np.eye(4)
            pose[:3, :3] = data.body(f"vx300s_{s}").xmat.reshape(3, 3)
            pose[:3, 3] = data.body(f"vx300s_{s}").xpos
            self.world_from_base[s] = pose
        self.ego_from_base = {s: self.ego_from_world @ self.world_from_base[s] for s in ARMS}
        self.base_from_ego = {s: np.linalg.inv(self.ego_from_base[s]) for s in ARMS}
        self._joint_target = {s: START_ARM_POSE.copy() for s in ARMS}

    def joint_state(self) -> np.ndarray:
        """14-d: per arm 6 joint angles (rad) + normalised finger opening, left first."""
        parts = []
        for s in ARMS:
            finger = self.data.qpos[self._finger_qpos[s]]
            g = (finger - FINGER_RANGE[0]) / (FINGER_RANGE[1] - FINGER_RANGE[0])
            parts.append(np.r_[self.data.qpos[self._arm_qpos[s]], g])
        return np.concatenate(parts)

    def ee_pose_ego(self, side: str, q: np.ndarray | None = None) -> np.ndarray:
        """4x4 pose of ``ee_gripper_link`` in the ego frame, from joints ``q`` (default: current)."""
        q = self.data.qpos[self._arm_qpos[side]] if q is None else q
        return self.ego_from_base[side] @ viperx_fk(q)

    def cartesian_from_joints(self, joints14: np.ndarray) -> np.ndarray:
        """14-d [xyz, roll, pitch, yaw, gripper] per arm in the ego frame from a 14-d joint vector."""
        parts = []
        for k, s in enumerate(ARMS):
            block = joints14[7 * k : 7 * k + 7]
            parts.append(np.r_[pose_to_xyz_euler(self.ee_pose_ego(s, block[:6])), block[6]])
        return np.concatenate(parts)

    def robot_joint_targets(self, action: np.ndarray) -> np.ndarray:
        """The 14 joint targets (per arm 6 joints + gripper) ``action`` gives from the current
        targets, without applying them: what ``info["action_joints"]`` reports after the step."""
        if self.embodiment != "robot":
            raise ValueError("robot_joint_targets: the human embodiment has no joints")
        joints = np.empty(14)
        for k, s in enumerate(ARMS):
            block = action[7 * k : 7 * k + 7]
            if self.action_mode == "cartesian":
                target = self.base_from_ego[s] @ xyz_euler_to_pose(block[:6])
                joints[7 * k : 7 * k + 6], _ = viperx_ik(target, self._joint_target[s], restarts=0)
            else:
                joints[7 * k : 7 * k + 6] = block[:6]
            joints[7 * k + 6] = np.clip(block[6], 0.0, 1.0)
        return joints

    def _apply_robot_action(self, action: np.ndarray) -> np.ndarray:
        joints = self.robot_joint_targets(action)
        for k, s in enumerate(ARMS):
            self._joint_target[s] = joints[7 * k : 7 * k + 6].copy()
            self.data.ctrl[self._arm_ctrl[s]] = self._joint_target[s]
            self.data.ctrl[list(self._finger_ctrl[s])] = gripper_to_fingers(action[7 * k + 6])
        return joints

    def _cube_touched_by_robot(self) -> bool:
        cube_body = self.model.body("cube").id
        for c in self.data.contact[: self.data.ncon]:
            bodies = {self.model.geom_bodyid[c.geom1], self.model.geom_bodyid[c.geom2]}
            if cube_body in bodies and bodies & self._arm_bodies:
                return True
        return False

    # ----- human -----
    def hand_positions_ego(self) -> np.ndarray:
        """6-d palm xyz of the left then the right hand in the ego frame."""
        world = self.data.mocap_pos[self._mocap]
        return (world @ self.ego_from_world[:3, :3].T + self.ego_from_world[:3, 3]).reshape(-1)

    def _apply_human_action(self, action: np.ndarray) -> None:
        ego = np.asarray(action, dtype=float).reshape(2, 3)
        world = ego @ self.world_from_ego[:3, :3].T + self.world_from_ego[:3, 3]
        self.data.mocap_pos[self._mocap] = np.clip(world, *HAND_WORKSPACE)

    def _update_human_grasp(self) -> None:
        cube = self.data.qpos[self._cube_qpos : self._cube_qpos + 3]
        for k in range(2):
            pinch = self.data.mocap_pos[self._mocap[k]] + HAND_PINCH
            if self._holder == k:
                lifted = cube[2] > TABLE_Z + CUBE_HALF + 0.04
                self._lifted = self._lifted or lifted
                if self._lifted and cube[2] <= TABLE_Z + CUBE_HALF + 0.004:
                    self._holder, self._lifted, self._rearm[k] = -1, False, False
            elif self._holder == -1:
                if not self._rearm[k] and np.linalg.norm(pinch - cube) > HAND_REARM_DISTANCE:
                    self._rearm[k] = True
                if self._rearm[k] and np.linalg.norm(pinch - cube) < HAND_GRASP_RADIUS:
                    self._holder, self._lifted = k, False
                    self._grip_offset = cube - pinch

    def _carry_cube(self) -> None:
        """Teleport the held cube with its hand, never below the table top."""
        pinch = self.data.mocap_pos[self._mocap[self._holder]] + HAND_PINCH
        pos = pinch + self._grip_offset
        pos[2] = max(pos[2], TABLE_Z + CUBE_HALF)
        self.data.qpos[self._cube_qpos : self._cube_qpos + 3] = pos
        self.data.qpos[self._cube_qpos + 3 : self._cube_qpos + 7] = [1.0, 0.0, 0.0, 0.0]
        self.data.qvel[self._cube_dof : self._cube_dof + 6] = 0.0

    # ----- gym API -----
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        self.episode = self.task.sample(self.np_random, options.get("quadrant"))
        mujoco.mj_resetData(self.model, self.data)
        for name, rgba in self.task.pad_colors(self.episode).items():
            self.model.geom_rgba[self._pad_geoms[name]] = np.array(rgba.split(), dtype=float)
        cube = self.data.qpos[self._cube_qpos : self._cube_qpos + 7]
        cube[:] = [*self.episode.cube_xy, TABLE_Z + CUBE_HALF, 1.0, 0.0, 0.0, 0.0]
        if self.embodiment == "robot":
            for s in ARMS:
                self.data.qpos[self._arm_qpos[s]] = START_ARM_POSE
                self.data.qpos[self._finger_qpos[s]] = FINGER_RANGE[1]
                self.data.qpos[self._rfinger_qpos[s]] = -FINGER_RANGE[1]
                self._joint_target[s] = START_ARM_POSE.copy()
            for s in ARMS:
                self.data.ctrl[self._arm_ctrl[s]] = START_ARM_POSE
                self.data.ctrl[list(self._finger_ctrl[s])] = gripper_to_fingers(1.0)
        else:
            self.data.mocap_pos[self._mocap] = HAND_START
            self._holder, self._lifted, self._rearm = -1, False, [True, True]
            self._grip_offset = np.zeros(3)
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        info = {"is_success": False}
        if self.embodiment == "robot":
            info["action_joints"] = np.r_[START_ARM_POSE, 1.0, START_ARM_POSE, 1.0]
        return self._observation(), info

    def step(self, action: np.ndarray):
        if self.episode is None:
            raise RuntimeError("call reset() before step()")
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        info: dict[str, Any] = {}
        if self.embodiment == "robot":
            info["action_joints"] = self._apply_robot_action(action)
            for _ in range(SUBSTEPS):
                mujoco.mj_step(self.model, self.data)
            held = self._cube_touched_by_robot()
        else:
            self._apply_human_action(action)
            for _ in range(SUBSTEPS):
                mujoco.mj_step(self.model, self.data)
                self._update_human_grasp()
                if self._holder >= 0:
                    self._carry_cube()
            held = self._holder >= 0
            if held:
                mujoco.mj_kinematics(self.model, self.data)  # poses of the carried cube, for rendering
        self._steps += 1
        cube = self.data.qpos[self._cube_qpos : self._cube_qpos + 3]
        success = cube_on_pad(cube, self.episode.goal_xy) and not held
        info["is_success"] = success
        truncated = self._steps >= self.episode_length
        return self._observation(), float(success), success, truncated, info

    @property
    def task_description(self) -> str:
        """``<task>/<embodiment>[/q<k>]``: the episode label lerobot-eval passes to policies and
        collect-viperx stores as the dataset task (the target quadrant is visible in the image too)."""
        label = f"{self.task.name}/{self.embodiment}"
        if self.episode is not None and self.episode.quadrant >= 0:
            label += f"/q{self.episode.quadrant}"
        return label

    def cube_position(self) -> np.ndarray:
        """World xyz of the cube (for scripted experts and tests)."""
        return self.data.qpos[self._cube_qpos : self._cube_qpos + 3].copy()

    def _observation(self) -> dict[str, Any]:
        state = self.joint_state() if self.embodiment == "robot" else self.hand_positions_ego()
        obs: dict[str, Any] = {"agent_pos": state}
        if self.obs_type == "pixels_agent_pos":
            obs["pixels"] = {cam: self._render_camera(cam) for cam in self.cameras}
        return obs

    def _render_camera(self, camera: str) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            # Free the GL context before interpreter teardown unloads the GL bindings.
            self._renderer_finalizer = weakref.finalize(self, self._renderer.close)
        self._renderer.update_scene(self.data, camera)
        return self._renderer.render().copy()

    def render(self) -> np.ndarray:
        return self._render_camera("ego")

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer_finalizer()
            self._renderer = None
