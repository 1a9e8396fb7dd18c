"""Bimanual ViperX rig: frames, control, experts, determinism, cameras, env config."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")  # before anything imports mujoco

import numpy as np
import pytest

from lerobot_egobridge.evaluation import DEMO_SEED as DEFAULT_SEED
from lerobot_egobridge.viperx.collect import HUMAN_SEED_OFFSET
from lerobot_egobridge.viperx.env import HAND_PINCH, HAND_START, ViperXEnv
from lerobot_egobridge.viperx.experts import Perturbation, run_expert_episode
from lerobot_egobridge.viperx.rig import ARMS as SIDES
from lerobot_egobridge.viperx.rig import START_ARM_POSE, pose_to_xyz_euler, viperx_fk
from lerobot_egobridge.viperx.scene import BASE_Y, BASE_Z, headless_gl_available, world_from_ego_cv
from lerobot_egobridge.viperx.tasks import QUADRANT_CENTERS, RELAY_GOAL

ARIA_F = 266.51  # EgoMimic's ARIA_INTRINSICS at 640x480 (fovy 84 deg)


needs_gl = pytest.mark.skipif(not headless_gl_available(), reason="no headless OpenGL (set MUJOCO_GL=egl or osmesa)")


def _project(ego_xyz: np.ndarray, height: int) -> tuple[float, float]:
    """Pinhole projection (OpenCV axes) at the Aria intrinsics scaled to ``height``."""
    scale = height / 480
    x, y, z = ego_xyz
    return ARIA_F * scale * x / z + 320 * scale, ARIA_F * scale * y / z + 240 * scale


def test_rig_geometry_and_frames() -> None:
    env = ViperXEnv(obs_type="state")
    env.reset(seed=0)
    for k, side in enumerate(SIDES):
        base = env.world_from_base[side]
        np.testing.assert_allclose(base[:3, 3], [0.0, BASE_Y * (1 - 2 * k), BASE_Z], atol=1e-5)
        np.testing.assert_allclose(base[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-5)  # inverted
        # FK through the env's frames equals MuJoCo's own EE site.
        site = env.data.site(f"ee_{side}")
        ego_site = env.ego_from_world @ np.r_[site.xpos, 1.0]
        np.testing.assert_allclose(env.ee_pose_ego(side)[:3, 3], ego_site[:3], atol=1e-6)
    # The ego camera is where MuJoCo renders from (MuJoCo looks along -z, +y up).
    cam = env.model.camera("ego").id
    np.testing.assert_allclose(env.data.cam_xpos[cam], world_from_ego_cv()[:3, 3], atol=1e-9)
    mj_rot = env.data.cam_xmat[cam].reshape(3, 3)
    np.testing.assert_allclose(mj_rot @ np.diag([1.0, -1.0, -1.0]), world_from_ego_cv()[:3, :3], atol=1e-6)
    assert env.model.cam_fovy[cam] == pytest.approx(84.0)
    # Placed from EgoMimic's left calibration: the left EE at START projects where the
    # real calibration says it does, pixel (165, 313) in the 640x480 Aria image.
    u, v = _project(env.ee_pose_ego("left")[:3, 3], 480)
    assert abs(u - 165) < 2 and abs(v - 313) < 2
    assert env.model.opt.timestep == pytest.approx(0.002)


def test_joint_actions_hold_and_track() -> None:
    env = ViperXEnv(obs_type="state", action_mode="joints")
    obs, _ = env.reset(seed=0)
    target = np.r_[START_ARM_POSE + [0.3, 0.1, -0.1, 0.2, 0.2, -0.3], 0.5, START_ARM_POSE, 1.0]
    for _ in range(75):
        obs, *_ = env.step(target)
    np.testing.assert_allclose(obs["agent_pos"][7:13], START_ARM_POSE, atol=5e-3)  # right arm held
    np.testing.assert_allclose(obs["agent_pos"][:6], target[:6], atol=2e-2)
    assert obs["agent_pos"][6] == pytest.approx(0.5, abs=0.05)


def test_cartesian_actions_reach_ego_frame_targets() -> None:
    env = ViperXEnv(obs_type="state")
    env.reset(seed=0)
    left = START_ARM_POSE + [0.2, 0.3, -0.2, 0.0, 0.3, 0.1]
    right = START_ARM_POSE + [-0.2, 0.2, 0.0, 0.1, 0.1, 0.0]
    goal_joints = np.r_[left, 1.0, right, 1.0]
    action = env.cartesian_from_joints(goal_joints)
    # The action is [xyz, rpy, gripper] of FK(goal) in the ego frame.
    np.testing.assert_allclose(
        action[:6], pose_to_xyz_euler(env.ego_from_base["left"] @ viperx_fk(goal_joints[:6])), atol=1e-12
    )
    for _ in range(100):
        obs, _, _, _, info = env.step(action)
    for k, side in enumerate(SIDES):
        reached = env.ee_pose_ego(side)[:3, 3]
        assert np.linalg.norm(reached - action[7 * k : 7 * k + 3]) < 5e-3
        np.testing.assert_allclose(
            viperx_fk(info["action_joints"][7 * k : 7 * k + 6])[:3, 3],
            viperx_fk(goal_joints[7 * k : 7 * k + 6])[:3, 3],
            atol=2e-4,
        )


def test_human_hands_follow_ego_frame_actions() -> None:
    env = ViperXEnv(embodiment="human", obs_type="state")
    obs, _ = env.reset(seed=0)
    world_start = np.c_[HAND_START, np.ones(2)] @ env.ego_from_world.T
    np.testing.assert_allclose(obs["agent_pos"], world_start[:, :3].reshape(-1), atol=1e-9)
    # Bring the left pinch point onto the cube: the cube is grasped and lifted with the hand.
    cube = env.cube_position()
    above = cube - HAND_PINCH + [0.0, 0.0, 0.1]
    grasp = cube - HAND_PINCH
    to_ego = lambda w: env.ego_from_world[:3, :3] @ w + env.ego_from_world[:3, 3]  # noqa: E731
    for target in (above, grasp):
        obs, *_ = env.step(np.r_[to_ego(target), obs["agent_pos"][3:]])
    np.testing.assert_allclose(env.cube_position(), cube, atol=1e-3)  # grasped where it rested
    held_at = env.cube_position()
    obs, *_ = env.step(np.r_[to_ego(above), obs["agent_pos"][3:]])
    np.testing.assert_allclose(obs["agent_pos"][:3], to_ego(above), atol=1e-9)
    # Rigidly carried (up to the sub-millimetre contact settling it had when grasped).
    np.testing.assert_allclose(env.cube_position(), held_at + [0.0, 0.0, 0.1], atol=2e-4)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(14))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(6, np.nan))


@pytest.mark.parametrize(
    ("task", "embodiment", "seed", "quadrant"),
    [
        ("quadrants", "robot", 0, 0),
        ("quadrants", "robot", 1, 3),
        ("quadrants", "human", 2, 1),
        ("quadrants", "human", 3, 2),
        ("relay", "robot", 0, None),
        ("relay", "human", 1, None),
    ],
)
def test_expert_succeeds(task: str, embodiment: str, seed: int, quadrant: int | None) -> None:
    env = ViperXEnv(task=task, embodiment=embodiment, obs_type="state")
    options = {"quadrant": quadrant} if quadrant is not None else None
    assert run_expert_episode(env, seed, options)
    goal = QUADRANT_CENTERS[quadrant] if quadrant is not None else RELAY_GOAL
    assert np.all(np.abs(env.cube_position()[:2] - goal) < 0.05)


@pytest.mark.parametrize(("task", "embodiment"), [("quadrants", "robot"), ("quadrants", "human"),
                                                  ("relay", "robot"), ("relay", "human")])
def test_expert_succeeds_on_at_least_18_of_20_demo_seeds(task: str, embodiment: str) -> None:
    """The demos collect-viperx writes by default: robot seeds from DEFAULT_SEED, human ones HUMAN_SEED_OFFSET
    above, quadrants cycling 0..3."""
    env = ViperXEnv(task=task, embodiment=embodiment, obs_type="state")
    first = DEFAULT_SEED + (HUMAN_SEED_OFFSET if embodiment == "human" else 0)
    wins = [
        run_expert_episode(env, first + k, {"quadrant": k % 4} if task == "quadrants" else None) for k in range(20)
    ]
    assert sum(wins) >= 18, [first + k for k, won in enumerate(wins) if not won]


def test_quadrant_restriction_and_seeding() -> None:
    env = ViperXEnv(obs_type="state", quadrants=(0, 1, 2))
    drawn = set()
    for seed in range(30):
        env.reset(seed=seed)
        drawn.add(env.episode.quadrant)
    assert drawn == {0, 1, 2}
    env.reset(seed=0, options={"quadrant": 3})  # an explicit quadrant overrides the set (evaluation)
    assert env.episode.quadrant == 3
    env.reset(seed=5)
    first = env.episode.cube_xy.copy()
    env.reset(seed=5)
    np.testing.assert_array_equal(env.episode.cube_xy, first)
    env.reset(seed=6)
    assert not np.array_equal(env.episode.cube_xy, first)
    with pytest.raises(ValueError, match="quadrants"):
        ViperXEnv(quadrants=(4,))


@needs_gl
def test_rollouts_are_deterministic_per_seed() -> None:
    def rollout() -> list[np.ndarray]:
        env = ViperXEnv(observation_height=24, observation_width=32)
        out: list[np.ndarray] = []
        env.reset(seed=7)
        from lerobot_egobridge.viperx.experts import ViperXExpert

        expert = ViperXExpert(env)
        expert.reset()
        for _ in range(60):
            obs, *_ = env.step(expert.act())
        out += [obs["agent_pos"], *obs["pixels"].values()]
        env.close()
        return out

    for a, b in zip(rollout(), rollout(), strict=True):
        np.testing.assert_array_equal(a, b)


@needs_gl
@pytest.mark.parametrize("embodiment", ["robot", "human"])
def test_cameras_see_the_scene(embodiment: str) -> None:
    height, width = 96, 128
    env = ViperXEnv(embodiment=embodiment, observation_height=height, observation_width=width)
    obs, _ = env.reset(seed=0, options={"quadrant": 2})
    assert set(obs["pixels"]) == ({"ego", "wrist_left", "wrist_right"} if embodiment == "robot" else {"ego"})
    for image in obs["pixels"].values():
        assert image.shape == (height, width, 3) and image.dtype == np.uint8
        assert image.std() > 10  # not blank
    if embodiment == "robot":
        assert not np.array_equal(obs["pixels"]["wrist_left"], obs["pixels"]["wrist_right"])
    # The target pad (green) is rendered where the Aria intrinsics project its centre.
    pad = np.r_[QUADRANT_CENTERS[2], 0.761, 1.0]
    u, v = _project((env.ego_from_world @ pad)[:3], height)
    r, g, b = obs["pixels"]["ego"][int(round(v)), int(round(u))].astype(int)
    assert g > r + 40 and g > b + 40
    env.close()


def test_env_config_builds_lerobot_envs() -> None:
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import preprocess_observation

    import lerobot_egobridge  # noqa: F401  (registers egobridge_viperx)

    cfg = EnvConfig.get_choice_class("egobridge_viperx")(
        obs_type="state" if not headless_gl_available() else "pixels_agent_pos",
        observation_height=24,
        observation_width=32,
        quadrants=[3],
    )
    vec = make_env(cfg, n_envs=2, use_async_envs=False)["egobridge_viperx"][0]
    obs, _ = vec.reset(seed=[1, 2])
    assert vec.call("_max_episode_steps") == (300, 300)
    np.testing.assert_allclose(obs["agent_pos"][:, :6], np.tile(START_ARM_POSE, (2, 1)), atol=1e-9)
    batch = preprocess_observation(obs)
    assert batch["observation.state"].shape == (2, 14)
    if "pixels" in obs:
        for cam in ("ego", "wrist_left", "wrist_right"):
            assert batch[f"observation.images.{cam}"].shape == (2, 3, 24, 32)
    _, _, _, _, info = vec.step(np.stack([np.zeros(14, dtype=np.float32)] * 2))
    assert "is_success" in info
    vec.close()


def test_env_config_episode_length_is_the_episodes_length_past_the_tasks_own() -> None:
    """--env.episode_length longer than the task's 300 steps: the env itself must not truncate at 300
    (which would start a new scene mid-rollout under the vector env's autoreset)."""
    from lerobot.envs.factory import make_env

    from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig

    cfg = EgoBridgeViperXEnvConfig(obs_type="state", quadrants=[0], episode_length=320)
    vec = make_env(cfg, n_envs=1, use_async_envs=False)["egobridge_viperx"][0]
    vec.reset(seed=[7])
    action = np.zeros((1, 14), dtype=np.float32)  # any finite action: only the clock is checked
    ends = []
    for t in range(1, 321):
        _, _, terminated, truncated, _ = vec.step(action)
        ends += [t] if terminated[0] or truncated[0] else []
    assert ends == [320]
    vec.close()


@pytest.mark.parametrize("name", ["egobridge_viperx.json", "egobridge_viperx_relay.json"])
def test_env_presets_load(name: str) -> None:
    from pathlib import Path

    import draccus
    from lerobot.envs.configs import EnvConfig

    import lerobot_egobridge  # noqa: F401

    path = Path(__file__).resolve().parents[1] / "configs" / "env" / name
    cfg = draccus.parse(EnvConfig, config_path=str(path), args=[])
    assert cfg.type == "egobridge_viperx"
    kwargs = cfg.gym_kwargs
    assert kwargs["embodiment"] == "robot" and kwargs["action_mode"] == "cartesian"
    assert kwargs["max_episode_steps"] == (300 if "Quadrants" in cfg.task else 600)


def _dtw_path(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Textbook DTW on frame distances, with backtracking: the (i, j) index pairs it aligns."""
    cost = np.linalg.norm(a[:, None] - b[None], axis=-1)
    acc = np.full((len(a) + 1, len(b) + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    i, j, path = len(a), len(b), []
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        step = int(np.argmin([acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1]]))
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return np.array(path[::-1])


def _acting_hand_xyz(embodiment: str, seed: int, quadrant: int, **style) -> np.ndarray:
    """The xyz actions (ego frame) of the arm or hand that carries the cube, one row per step."""
    env = ViperXEnv(embodiment=embodiment, obs_type="state")
    actions = []
    assert run_expert_episode(env, seed, {"quadrant": quadrant}, on_step=lambda o, a, i: actions.append(a), **style)
    left = env.episode.goal_xy[1] > 0
    width = 7 if embodiment == "robot" else 3  # per arm: robot [xyz, rpy, gripper], human [xyz]
    return np.array(actions)[:, 0:3] if left else np.array(actions)[:, width : width + 3]


def test_human_demos_keep_their_own_time_and_robot_lockstep_would_not() -> None:
    """DTW pairing is there for a timing gap: human demos (their own seeds) must not line up step for step with
    the robot's. Control: the human expert in the robot's lockstep (style=None, same seed) stays on i == j."""
    lockstep, own = [], []
    for k in range(8):
        quadrant, seed = k % 4, DEFAULT_SEED + k
        robot = _acting_hand_xyz("robot", seed, quadrant)
        for human_seed in (seed, seed + 20_000):  # the scene alone (another seed) does not move the path
            same_time = _dtw_path(robot, _acting_hand_xyz("human", human_seed, quadrant, style=None))
            lockstep.append(np.mean(np.abs(same_time[:, 0] - same_time[:, 1])))
        own_time = _dtw_path(robot, _acting_hand_xyz("human", seed + 20_000, quadrant))
        own.append(np.mean(np.abs(own_time[:, 0] - own_time[:, 1])))
    assert max(lockstep) < 6.0, lockstep  # steps off the diagonal, on average along the path
    assert np.median(own) > 3 * np.median(lockstep) and min(own) > np.median(lockstep), (own, lockstep)


def test_human_pace_is_faster_and_reproducible_per_seed() -> None:
    lengths = {}
    for embodiment in ("robot", "human"):
        lengths[embodiment] = [len(_acting_hand_xyz(embodiment, DEFAULT_SEED + k, k % 4)) for k in range(8)]
    ratio = np.array(lengths["robot"]) / np.array(lengths["human"])
    assert 1.1 < np.median(ratio) < 2.1, ratio  # HumanStyle.speed 1.3-2x, minus pauses and the early finish
    np.testing.assert_array_equal(_acting_hand_xyz("human", DEFAULT_SEED, 0), _acting_hand_xyz("human", DEFAULT_SEED, 0))


def test_perturbed_robot_demos_leave_the_path_keep_the_experts_labels_and_still_succeed() -> None:
    """DART-style demos: the env executes the expert's grasp points plus an offset, the recorded action is
    the expert's own (its plan is open-loop, so the same as in the unperturbed episode of that seed) and so
    are the recorded joints, the acting arm really is elsewhere, its wrist is not twisted to get there, and
    the expert still delivers the cube."""
    env = ViperXEnv(obs_type="state")

    def rollout(seed: int, options: dict, perturb: Perturbation | None):
        actions, joints, state = [], [], []
        record = lambda o, a, i: (actions.append(a), joints.append(i["action_joints"]), state.append(o["agent_pos"]))  # noqa: E731
        won = run_expert_episode(env, seed, options, on_step=record, perturb=perturb)
        arm = 0 if env.episode.goal_xy[1] > 0 else 1  # the left arm picks for targets on the left
        return won, arm, np.array(actions), np.array(joints), np.array(state)

    wins, drift, twist = [], [], []
    for k in range(10):
        seed, options = DEFAULT_SEED + k, {"quadrant": k % 3}
        _, _, clean_actions, _, clean_state = rollout(seed, options, None)
        won, arm, actions, joints, state = rollout(seed, options, Perturbation(std=0.02))
        wins.append(won)
        n = min(len(actions), len(clean_actions))
        np.testing.assert_array_equal(actions[:n], clean_actions[:n])
        labelled = np.array([env.cartesian_from_joints(j) for j in joints])  # the recorded joints reach the action
        np.testing.assert_allclose(labelled[:, [0, 1, 2, 7, 8, 9]], actions[:, [0, 1, 2, 7, 8, 9]], atol=1e-3)
        xyz = lambda q: np.array([env.cartesian_from_joints(j)[7 * arm : 7 * arm + 3] for j in q])  # noqa: E731
        drift.append(np.linalg.norm(xyz(state[:n]) - xyz(clean_state[:n]), axis=-1).max())
        twist.append(np.abs(state[:, [3, 5, 10, 12]]).max())  # forearm roll, wrist rotate: ~0 on the plan
    assert sum(wins) >= 9, wins
    assert min(drift) > 0.01, drift  # m: the acting arm was pushed off the clean run's path in every episode
    assert max(twist) < 0.05, twist  # rad
    with pytest.raises(ValueError, match="robot"):
        run_expert_episode(ViperXEnv(obs_type="state", embodiment="human"), 0, perturb=Perturbation())
    with pytest.raises(ValueError, match="tau"):
        Perturbation(tau=0.0)
