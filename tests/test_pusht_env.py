"""The Push-T variants: gym-pusht equivalence, mirrored T, triangle friction, colours, env config."""

from __future__ import annotations

import gym_pusht  # noqa: F401  (registers gym_pusht/PushT-v0)
import gymnasium as gym
import numpy as np
import pygame
import pytest
import shapely.affinity as sa
from gym_pusht.envs.pusht import PushTEnv, pymunk_to_shapely

from lerobot_egobridge.pusht import config as pusht_config
from lerobot_egobridge.pusht.env import BACKGROUNDS, TRIANGLE_FRICTION_MULTIPLIER, EgoBridgePushTEnv


@pytest.mark.parametrize("obs_type", ["state", "pixels_agent_pos"])
def test_circle_white_original_reproduces_gym_pusht_step_for_step(obs_type):
    ref = gym.make("gym_pusht/PushT-v0", obs_type=obs_type)
    ours = gym.make(pusht_config.GYM_ID, obs_type=obs_type, pusher="circle", background="white", t_shape="original")
    obs_ref, _ = ref.reset(seed=123)
    obs_ours, _ = ours.reset(seed=123)
    rng = np.random.default_rng(0)
    block = np.array(ref.unwrapped.block.position)
    for _ in range(40):
        # Actions around the block, so that the pusher makes contact and the reward moves.
        action = block + rng.uniform(-80, 80, size=2)
        out_ref, out_ours = ref.step(action), ours.step(action)
        if obs_type == "state":
            np.testing.assert_array_equal(out_ref[0], out_ours[0])
        else:
            np.testing.assert_array_equal(out_ref[0]["pixels"], out_ours[0]["pixels"])
            np.testing.assert_array_equal(out_ref[0]["agent_pos"], out_ours[0]["agent_pos"])
        assert out_ref[1] == out_ours[1]
        assert out_ref[2] == out_ours[2]
        assert out_ref[4]["coverage"] == out_ours[4]["coverage"]
        np.testing.assert_array_equal(out_ref[4]["block_pose"], out_ours[4]["block_pose"])
    assert not np.allclose(ref.unwrapped.block.position, block)  # the block was pushed
    np.testing.assert_array_equal(ref.unwrapped.render(), ours.unwrapped.render())


def _reflect_across_goal_bar(geom, goal_pose):
    """Mirror a shape across the goal's bar line (the goal body's local x axis)."""
    x, y, theta = goal_pose
    local = sa.rotate(sa.translate(geom, -x, -y), -theta, origin=(0, 0), use_radians=True)
    mirrored = sa.scale(local, 1.0, -1.0, origin=(0, 0))
    return sa.translate(sa.rotate(mirrored, theta, origin=(0, 0), use_radians=True), x, y)


def test_mirrored_block_and_goal_are_mirror_images_of_the_original():
    orig = EgoBridgePushTEnv(t_shape="original")
    mirr = EgoBridgePushTEnv(t_shape="mirrored")
    orig.reset(seed=7)
    mirr.reset(seed=7)
    # Block frame: every vertex of the mirrored T is an original vertex with y negated.
    for s_o, s_m in zip(orig._block_shapes, mirr._block_shapes, strict=True):
        v_o = sorted((round(v.x, 6), round(-v.y, 6)) for v in s_o.get_vertices())
        v_m = sorted((round(v.x, 6), round(v.y, 6)) for v in s_m.get_vertices())
        assert v_o == v_m
    # Same mass properties, so the two Ts respond to pushes as mirror images.
    assert orig.block.mass == mirr.block.mass and orig.block.moment == pytest.approx(mirr.block.moment)
    assert orig.block.center_of_gravity.x == mirr.block.center_of_gravity.x
    assert orig.block.center_of_gravity.y == pytest.approx(-mirr.block.center_of_gravity.y)
    # World frame: the mirrored goal region is the original one reflected across the goal's bar line,
    # and it is a different region (the stem points the other way).
    goal_o = pymunk_to_shapely(orig.get_goal_pose_body(orig.goal_pose), orig.block.shapes)
    goal_m = pymunk_to_shapely(mirr.get_goal_pose_body(mirr.goal_pose), mirr.block.shapes)
    reflected = _reflect_across_goal_bar(goal_o, orig.goal_pose)
    assert reflected.symmetric_difference(goal_m).area < 1e-6
    assert goal_o.intersection(goal_m).area / goal_o.area < 0.2
    # Scored against its own goal: the block placed on the goal pose covers it fully.
    mirr.block.angle = mirr.goal_pose[2]
    mirr.block.position = tuple(mirr.goal_pose[:2])
    assert mirr._get_coverage() == pytest.approx(1.0)


def test_triangle_floor_friction_is_point_seven_of_the_circles():
    """gym-pusht's floor removes all of the block's velocity each physics step; the triangle's 70% of it."""
    for pusher, kept in (("circle", 0.0), ("triangle", 1.0 - TRIANGLE_FRICTION_MULTIPLIER)):
        env = EgoBridgePushTEnv(pusher=pusher)
        env.reset(seed=0)
        env.agent.position = (30, 30)  # out of the way
        env.block.velocity = (100.0, -40.0)
        env.block.angular_velocity = 2.0
        env.space.step(env.dt)
        assert env.block.velocity.x == pytest.approx(100.0 * kept, rel=1e-9, abs=1e-12)
        assert env.block.velocity.y == pytest.approx(-40.0 * kept, rel=1e-9, abs=1e-12)
        assert env.block.angular_velocity == pytest.approx(2.0 * kept, rel=1e-9, abs=1e-12)
    assert EgoBridgePushTEnv(pusher="triangle", friction_multiplier=1.0).damping is None


def test_triangle_block_slides_further_after_a_push():
    """pymunk moves a body by v*dt and then damps v, so a block launched at v travels
    v*dt*(1 + k + k^2 + ...) for the kept fraction k: one substep's worth (k=0) on the circle's floor."""
    for pusher, kept in (("circle", 0.0), ("triangle", 0.3)):
        env = EgoBridgePushTEnv(pusher=pusher)
        env.reset(options={"reset_to_state": [30, 30, 256, 300, 0.0]})
        before = np.array(env.block.position)
        env.block.velocity = (0.0, -150.0)
        for _ in range(30):
            env.space.step(env.dt)
        travel = np.linalg.norm(np.array(env.block.position) - before)
        assert travel == pytest.approx(150 * env.dt * (1 - kept**30) / (1 - kept), rel=1e-9)
    # After a real push (pusher then lifted away), the triangle's block keeps going further.
    after_push = {}
    for pusher in ("circle", "triangle"):
        env = EgoBridgePushTEnv(pusher=pusher)
        env.reset(options={"reset_to_state": [256, 420, 256, 300, 0.0]})
        for y in np.linspace(400, 250, 6):  # push the T's stem end upward
            env.step(np.array([256.0, y]))
        env.agent.position = (30, 30)
        before = np.array(env.block.position)
        env.step(np.array([30.0, 30.0]))
        after_push[pusher] = np.linalg.norm(np.array(env.block.position) - before)
    assert after_push["circle"] > 0
    assert after_push["triangle"] > 1.2 * after_push["circle"]


def test_triangle_pusher_shape_and_colours():
    env = EgoBridgePushTEnv(pusher="triangle", obs_type="pixels_agent_pos")
    obs, _ = env.reset(seed=3)
    (shape,) = env.agent.shapes
    assert len(shape.get_vertices()) == 3
    assert shape.area == pytest.approx(3 * np.sqrt(3) / 4 * 23.0**2)
    np.testing.assert_array_equal(obs["agent_pos"], np.array(env.agent.position))
    frame = env.render()
    salmon = np.array(pygame.Color("Salmon")[:3])
    blue = np.array(pygame.Color("RoyalBlue")[:3])
    assert (frame == salmon).all(axis=-1).sum() > 100
    assert not (frame == blue).all(axis=-1).any()
    circle = EgoBridgePushTEnv(pusher="circle")
    circle.reset(seed=3)
    assert (circle.render() == blue).all(axis=-1).sum() > 100


def test_purple_background_pixels():
    purple = np.array(BACKGROUNDS["purple"])
    env = EgoBridgePushTEnv(background="purple", obs_type="pixels")
    obs, _ = env.reset(seed=11)
    assert obs.shape == (96, 96, 3) and obs.dtype == np.uint8
    share = (obs == purple).all(axis=-1).mean()
    assert share > 0.6  # the floor is most of the image
    white_obs, _ = EgoBridgePushTEnv(background="white", obs_type="pixels").reset(seed=11)
    assert not (white_obs == purple).all(axis=-1).any()
    # Only the floor changes: pixels that are not floor in the white image are the same objects.
    floor_white = (white_obs == 255).all(axis=-1)
    floor_purple = (obs == purple).all(axis=-1)
    assert (floor_white == floor_purple).mean() > 0.98


@pytest.mark.parametrize(("kwarg", "value"), [("pusher", "square"), ("background", "red"), ("t_shape", "L")])
def test_unknown_variant_is_rejected(kwarg, value):
    with pytest.raises(ValueError, match=kwarg):
        EgoBridgePushTEnv(**{kwarg: value})


def test_env_config_makes_the_variant_with_lerobot_features():
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg_cls = EnvConfig.get_choice_class("egobridge_pusht")
    cfg = cfg_cls(pusher="triangle", background="purple", t_shape="mirrored")
    assert cfg.gym_id == "lerobot_egobridge/PushT-v0" and cfg.fps == 10 and cfg.episode_length == 300
    feats = env_to_policy_features(cfg)
    assert feats["observation.image"].shape == (3, 96, 96)
    assert feats["observation.state"].shape == (2,)
    assert cfg.features["action"].shape == (2,)
    vec = cfg.create_envs(n_envs=1)[cfg.type][0]
    try:
        obs, _ = vec.reset(seed=[5])
        env = vec.envs[0].unwrapped
        assert (env.pusher, env.background, env.t_shape) == ("triangle", "purple", "mirrored")
        assert vec.call("_max_episode_steps")[0] == 300
        assert list(vec.call("task_description")) == ["triangle/purple/mirrored"]
        batch = preprocess_observation(obs)
        assert batch["observation.image"].shape == (1, 3, 96, 96)
        assert batch["observation.state"].shape == (1, 2)
    finally:
        vec.close()


@pytest.mark.parametrize(
    ("name", "background", "t_shape"),
    [("in_distribution", "white", "original"), ("purple", "purple", "original"), ("purple_mirrored", "purple", "mirrored")],
)
def test_shipped_eval_configs_decode_to_the_papers_three_settings(name, background, t_shape):
    import json
    from pathlib import Path

    import draccus
    from lerobot.envs.configs import EnvConfig

    path = Path(__file__).resolve().parents[1] / "configs" / "env" / f"egobridge_pusht_{name}.json"
    data = json.loads(path.read_text())
    cfg = draccus.decode(EnvConfig, data["env"])
    assert type(cfg).__name__ == "EgoBridgePushtEnvConfig"
    assert (cfg.pusher, cfg.background, cfg.t_shape, cfg.episode_length) == ("triangle", background, t_shape, 300)
    assert data["eval"]["n_episodes"] == 100


@pytest.mark.parametrize("pusher,background,t_shape", [("triangle", "purple", "mirrored"), ("circle", "white", "original")])
def test_frames_are_gym_pusht_frames_of_the_same_screen(pusher, background, t_shape):
    env = EgoBridgePushTEnv(pusher=pusher, background=background, t_shape=t_shape, obs_type="pixels")
    env.reset(seed=5)
    env.step(np.array(env.block.position) + 40)
    screen = env._draw()
    for size in ((96, 96), (84, 64), (512, 512)):
        np.testing.assert_array_equal(env._get_img(screen, *size), PushTEnv._get_img(env, screen, *size))
    noise = pygame.Surface((40, 24))  # not square, every channel its own: rows, columns and colours must not swap
    pygame.surfarray.blit_array(noise, np.random.default_rng(0).integers(0, 256, (40, 24, 3), dtype=np.uint8))
    for size in ((17, 9), (40, 24)):
        np.testing.assert_array_equal(env._get_img(noise, *size), PushTEnv._get_img(env, noise, *size))
