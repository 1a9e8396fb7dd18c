"""The scripted expert solves each (pusher, T) case; the 100-seed rate is in benchmarks/bench_pusht_expert.py."""

from __future__ import annotations

import pytest

from lerobot_egobridge.evaluation import protocol_seeds
from lerobot_egobridge.pusht.env import EgoBridgePushTEnv
from lerobot_egobridge.pusht.expert import PushTExpert
from lerobot_egobridge.pusht.protocol import run_actor_episodes


@pytest.mark.parametrize("pusher", ["circle", "triangle"])
@pytest.mark.parametrize("t_shape", ["original", "mirrored"])
def test_expert_solves_the_first_protocol_seeds(pusher, t_shape):
    result = run_actor_episodes({"pusher": pusher, "t_shape": t_shape}, protocol_seeds(3), PushTExpert, progress=False)
    assert sum(result.successes_95) >= 2, result.to_dict()
    assert all(r > 0.9 for r in result.max_rewards), result.to_dict()
    assert all(s <= 300 for s in result.steps)


def test_expert_plans_on_a_copy_and_leaves_the_real_env_alone():
    env = EgoBridgePushTEnv(pusher="triangle", obs_type="state")
    env.reset(seed=4242)
    expert = PushTExpert(env)
    before = (tuple(env.block.position), env.block.angle, tuple(env.agent.position))
    action = expert.act()
    assert (tuple(env.block.position), env.block.angle, tuple(env.agent.position)) == before
    assert expert.sim is not env and expert.sim.space is not env.space
    assert action.shape == (2,) and (0 <= action).all() and (action <= 512).all()


def test_keypoint_cost_is_zero_on_the_goal_and_grows_with_offset():
    env = EgoBridgePushTEnv(t_shape="mirrored")
    env.reset(seed=1)
    expert = PushTExpert(env)
    goal = env.goal_pose.copy()
    assert expert.cost(goal) == pytest.approx(0.0, abs=1e-9)
    shifted = goal + [3.0, 4.0, 0.0]
    assert expert.cost(shifted) == pytest.approx(25.0)  # every keypoint moves by 5 px
