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

A policy trained on perfect demos has never seen a pose off the expert's path, so in closed loop
a centimetre of drift sends it further off (DART, Laskey et al. 2017). ``run_expert_episode`` can
therefore push the robot off its path while recording (``perturb``): the env executes the
expert's grasp points moved by a wandering offset, the dataset keeps the expert's own action,
which leads back to the path, and the images and joints show where the arm really is.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from lerobot_egobridge.viperx.env import HAND_PINCH, HAND_START, ViperXEnv
from lerobot_egobridge.viperx.rig import ARMS, FPS, START_ARM_POSE, pose_to_xyz_euler, viperx_fk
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

    def targets(self) -> list[tuple[np.ndarray, float, float]]:
        """Each arm's next (grasp point in world xyz, tool tilt, gripper), left first; advances the plan."""
        if self._side is not None and self._t >= len(self._plan):
            self._next_stage()
        out = []
        for s in ARMS:
            (point, tilt), grip = self._rest[s], 1.0
            if s == self._side:
                point, grip, tilt = self._plan[self._t, :3], self._plan[self._t, 3], self._plan[self._t, 4]
            out.append((point, float(tilt), float(grip)))
        self._t += 1
        return out

    def action(self, targets: list[tuple[np.ndarray, float, float]]) -> np.ndarray:
        """The env action (ego frame) that puts each arm's grasp point at its target, the tool tilted
        ``tilt`` in the arm's own vertical plane."""
        parts = []
        for s, (point, tilt, grip) in zip(ARMS, targets, strict=True):
            if self.human:
                palm = point - HAND_PINCH
                parts.append(self.env.ego_from_world[:3, :3] @ palm + self.env.ego_from_world[:3, 3])
                continue
            pose = np.eye(4)
            pose[:3, :3] = self._tool_rotation(s, point, tilt)
            pose[:3, 3] = point - GRASP_DEPTH * pose[:3, 0]
            parts.append(np.r_[pose_to_xyz_euler(self.env.ego_from_world @ pose), grip])
        return np.concatenate(parts).astype(np.float32)

    def act(self) -> np.ndarray:
        """Next action in the env's action space (ego frame)."""
        return self.action(self.targets())


@dataclass(frozen=True)
class Perturbation:
    """An Ornstein-Uhlenbeck offset on each robot arm's grasp point: stationary std ``std`` (m) per
    world axis, correlation time ``tau`` (s), starting at 0; the tool keeps the plan's tilt in the
    arm's plane at the moved point (an xyz offset at a fixed orientation swings forearm roll and wrist
    rotate by up to 1 rad near the wrist singularity). The offset fades out linearly over the last
    ``fade`` (m) of height above the grasp and is off while the gripper is not fully open, so the arms
    are pushed about in transit and at the hover point (the idle one at its rest height too) but reach
    the cube on the expert's path (a centimetre off at the grasp already misses the 4 cm cube), and
    carry it steadily (shaken, it slips out). Drawn from its own generator seeded by the episode seed,
    so the scene is the unperturbed episode's."""

    std: float = 0.01
    tau: float = 0.3
    fade: float = HOVER

    def __post_init__(self) -> None:
        if not (np.isfinite(self.std) and self.std >= 0 and self.tau > 0 and self.fade > 0):
            raise ValueError(f"Perturbation needs a finite std >= 0 and tau, fade > 0, got {self}")

    def gain(self, height: float, gripper: float) -> float:
        """How much of the offset applies to a grasp point planned at ``height`` (m, world z) with
        ``gripper`` (1 open .. 0 closed)."""
        if gripper < 1.0:
            return 0.0
        return float(np.clip((height - REST_Z) / self.fade, 0.0, 1.0))

    def offsets(self, seed: int, steps: int, fps: int) -> np.ndarray:
        """(steps, 2, 3) offsets in world metres, left arm first."""
        rng = np.random.default_rng([seed, 0x5EED])
        rho = float(np.exp(-1.0 / (fps * self.tau)))
        out = np.zeros((steps, len(ARMS), 3))
        for t in range(1, steps):
            out[t] = rho * out[t - 1] + self.std * np.sqrt(1 - rho**2) * rng.standard_normal((len(ARMS), 3))
        return out


def run_expert_episode(
    env: ViperXEnv,
    seed: int,
    options: dict | None = None,
    on_step=None,
    style: HumanStyle | None = HumanStyle(),
    perturb: Perturbation | None = None,
) -> bool:
    """Roll the expert out once; ``on_step(obs, action, info)`` sees each (obs_t, action_t). With
    ``perturb`` (robot only) the env executes the pushed targets while ``action`` and
    ``info["action_joints"]`` stay the expert's own (the joints IK gives for them from where the arm
    is), so a demo shows the way back to the path. Returns success."""
    if perturb is not None and env.embodiment != "robot":
        raise ValueError("perturb: only the robot's demos are perturbed (the human's vary by HumanStyle)")
    obs, info = env.reset(seed=seed, options=options)
    expert = ViperXExpert(env, style)
    expert.reset()
    offsets = perturb.offsets(seed, env.episode_length, FPS) if perturb is not None else None
    for t in itertools.count():
        targets = expert.targets()
        action = expert.action(targets)
        if offsets is None:
            next_obs, _, terminated, truncated, info = env.step(action)
        else:
            pushed = [(point + perturb.gain(point[2], grip) * offsets[t, k], tilt, grip)
                      for k, (point, tilt, grip) in enumerate(targets)]  # fmt: skip
            joints = env.robot_joint_targets(action)
            next_obs, _, terminated, truncated, info = env.step(expert.action(pushed))
            info = {**info, "action_joints": joints}
        if on_step is not None:
            on_step(obs, action, info)
        obs = next_obs
        if terminated or truncated:
            return bool(info["is_success"])
