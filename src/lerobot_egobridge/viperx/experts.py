"""Scripted experts for the ViperX rig, one per embodiment, for every task.

Both plan the same pick-and-place keyframes in the world (above the cube, down, grasp,
up, over the pad, down, release, up, back to rest) from where the cube is when each
stage starts (the relay has two stages: left arm to the handover pad, right arm to the
goal), interpolate them with a smooth (cosine) profile, and emit actions in the env's
ego-frame action space. The robot grasps with the tool tilted ``GRASP_TILT`` from
vertical toward the direction away from its base (a vertical tool cannot reach the near
table within the ViperX wrist limits), blending in from and back to the START_ARM_POSE
tilt; the human hand simply brings its pinch point to the cube (grasp is implicit).

People do not move like the robot expert, and DTW pairing exists for that gap, so the human
expert moves at its own pace (``HumanStyle``): each demo 1.3-2x faster than the robot's
timings, with pauses of its own and hover points that wander by a few centimetres, all drawn
from the env's episode seed (reproducible per seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_egobridge.viperx.env import HAND_PINCH, HAND_START, ViperXEnv
from lerobot_egobridge.viperx.rig import ARMS, START_ARM_POSE, pose_to_xyz_euler, viperx_fk
from lerobot_egobridge.viperx.scene import TABLE_Z
from lerobot_egobridge.viperx.tasks import CUBE_HALF, RELAY_HANDOVER

GRASP_TILT = np.radians(45.0)
GRASP_DEPTH = 0.045  # from ee_gripper_link to the point between the finger pads, along the tool (m)
HOVER = 0.10  # approach / retreat height above the grasp point (m)
REST_Z = TABLE_Z + CUBE_HALF
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class HumanStyle:
    """How a human demo departs from the robot's timing and path (drawn once per episode)."""

    speed: tuple[float, float] = (1.3, 2.0)  # x the robot expert's speed, uniform per demo
    pause_probability: float = 0.3  # per keyframe, a hold in place after reaching it
    pause_steps: tuple[int, int] = (5, 25)
    hover_jitter: float = 0.02  # std (m) of the hover points' offset, per axis


@dataclass
class Keyframe:
    """After ``steps``, reach ``point`` (world; the grasp point, i.e. the cube centre when
    holding) with ``gripper`` opening and the tool ``tilt`` rad from straight down."""

    steps: int
    point: np.ndarray
    gripper: float
    tilt: float = GRASP_TILT


def _pick_place(rest: np.ndarray, rest_tilt: float, cube: np.ndarray, goal: np.ndarray, human: bool) -> list[Keyframe]:
    """Keyframes carrying a cube from ``cube`` to ``goal`` (world xyz of the cube centre) and back to ``rest``."""
    above_cube, above_goal = cube + HOVER * _UP, goal + HOVER * _UP
    settle = 20 if human else 15
    return [
        Keyframe(45, above_cube, 1.0),
        Keyframe(25, cube + (0.0 if human else 0.005) * _UP, 1.0),
        Keyframe(settle, cube, 0.0),
        Keyframe(25, above_cube, 0.0),
        Keyframe(50, above_goal, 0.0),
        Keyframe(25, goal + (0.0 if human else 0.006) * _UP, 0.0),
        Keyframe(15, goal + (-0.01 if human else 0.006) * _UP, 1.0),
        Keyframe(20, above_goal + 0.05 * _UP, 1.0),
        Keyframe(20, rest, 1.0, rest_tilt),
    ]


def _humanise(frames: list[Keyframe], style: HumanStyle, rng: np.random.Generator) -> list[Keyframe]:
    """The same keyframes at a person's pace: faster overall, some held, hover points moved.
    Grasp and release points stay put (the hand must still reach the cube and the goal)."""
    speed = rng.uniform(*style.speed)
    hover = {0, 3, 4, 7}  # above the cube, lifted, above the goal, retreated (see _pick_place)
    out = []
    for i, kf in enumerate(frames):
        point = kf.point + (rng.normal(0.0, style.hover_jitter, 3) * [1, 1, 0.5] if i in hover else 0.0)
        out.append(Keyframe(max(3, round(kf.steps / speed)), point, kf.gripper, kf.tilt))
        if rng.random() < style.pause_probability:
            out.append(Keyframe(int(rng.integers(*style.pause_steps, endpoint=True)), point, kf.gripper, kf.tilt))
    return out


def _interpolate(rest: np.ndarray, rest_tilt: float, frames: list[Keyframe]) -> np.ndarray:
    """Per-step [x, y, z, gripper, tilt] (T, 5) along the keyframes, cosine-eased, starting open at rest."""
    steps = []
    prev = np.r_[rest, 1.0, rest_tilt]
    for kf in frames:
        nxt = np.r_[kf.point, kf.gripper, kf.tilt]
        s = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, kf.steps + 1) / kf.steps)
        steps.append(prev + s[:, None] * (nxt - prev))
        prev = nxt
    return np.concatenate(steps)


class ViperXExpert:
    """Scripted expert: one pick-and-place stage per arm use, each planned open-loop from the
    cube's position when the stage starts. Call :meth:`reset` after ``env.reset``, then
    :meth:`act` every step."""

    def __init__(self, env: ViperXEnv, style: HumanStyle | None = HumanStyle()) -> None:
        if env.action_mode != "cartesian":
            raise ValueError("the scripted expert drives the cartesian action space")
        self.env = env
        self.human = env.embodiment == "human"
        self.style = style if self.human else None  # None: the human moves in the robot's lockstep

    def _rest_pose(self, side: str) -> tuple[np.ndarray, float]:
        """Grasp point and tool tilt each arm starts from (and returns to): those of
        START_ARM_POSE for the robot, so the first action continues the current pose."""
        if self.human:
            return HAND_START[ARMS.index(side)] + HAND_PINCH, GRASP_TILT
        start = self.env.world_from_base[side] @ viperx_fk(START_ARM_POSE)
        tilt = float(np.arccos(np.clip(-start[2, 0], -1.0, 1.0)))
        return start[:3, 3] + GRASP_DEPTH * self._tool_rotation(side, start[:3, 3], tilt)[:, 0], tilt

    def _tool_rotation(self, side: str, point: np.ndarray, tilt: float) -> np.ndarray:
        """Tool frame tilted ``tilt`` from straight down toward the direction away from the arm's base."""
        away = point[:2] - self.env.world_from_base[side][:2, 3]
        d = np.r_[away / max(np.linalg.norm(away), 1e-6), 0.0]
        x = np.cos(tilt) * -_UP + np.sin(tilt) * d
        y = np.cross(d, _UP)
        return np.stack([x, y, np.cross(x, y)], axis=1)

    def reset(self) -> None:
        ep = self.env.episode
        if ep is None:
            raise RuntimeError("reset the env before the expert")
        goal = np.r_[ep.goal_xy, REST_Z]
        if self.env.task.name == "relay":
            self._stages = [("left", np.r_[RELAY_HANDOVER, REST_Z]), ("right", goal)]
        else:
            self._stages = [("left" if ep.goal_xy[1] > 0 else "right", goal)]
        self._rest = {s: self._rest_pose(s) for s in ARMS}
        self._stage = -1
        self._next_stage()

    def _next_stage(self) -> None:
        """Plan the next pick-and-place from where the cube actually is now (it may have slipped)."""
        self._stage += 1
        self._t = 0
        if self._stage >= len(self._stages):
            self._side, self._plan = None, None
            return
        side, goal = self._stages[self._stage]
        cube = self.env.cube_position()
        cube[2] = REST_Z
        rest, rest_tilt = self._rest[side]
        self._side = side
        frames = _pick_place(rest, rest_tilt, cube, goal, self.human)
        if self.style is not None:
            frames = _humanise(frames, self.style, self.env.np_random)  # drawn after the episode: same scene
        self._plan = _interpolate(rest, rest_tilt, frames)

    def act(self) -> np.ndarray:
        """Next action in the env's action space (ego frame)."""
        if self._side is not None and self._t >= len(self._plan):
            self._next_stage()
        parts = []
        for s in ARMS:
            (point, tilt), grip = self._rest[s], 1.0
            if s == self._side:
                point, grip, tilt = self._plan[self._t, :3], self._plan[self._t, 3], self._plan[self._t, 4]
            if self.human:
                palm = point - HAND_PINCH
                parts.append(self.env.ego_from_world[:3, :3] @ palm + self.env.ego_from_world[:3, 3])
                continue
            pose = np.eye(4)
            pose[:3, :3] = self._tool_rotation(s, point, tilt)
            pose[:3, 3] = point - GRASP_DEPTH * pose[:3, 0]
            parts.append(np.r_[pose_to_xyz_euler(self.env.ego_from_world @ pose), grip])
        self._t += 1
        return np.concatenate(parts).astype(np.float32)


def run_expert_episode(
    env: ViperXEnv, seed: int, options: dict | None = None, on_step=None, style: HumanStyle | None = HumanStyle()
) -> bool:
    """Roll the expert out once; ``on_step(obs, action, info)`` sees each (obs_t, action_t). Returns success."""
    obs, info = env.reset(seed=seed, options=options)
    expert = ViperXExpert(env, style)
    expert.reset()
    while True:
        action = expert.act()
        next_obs, _, terminated, truncated, info = env.step(action)
        if on_step is not None:
            on_step(obs, action, info)
        obs = next_obs
        if terminated or truncated:
            return bool(info["is_success"])
