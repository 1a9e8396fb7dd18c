"""The paper's evaluation protocol: seeds and summary numbers."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_egobridge.evaluation import ProtocolResult, protocol_seeds


def test_protocol_seeds_are_the_documented_draw_distinct_and_in_range():
    seeds = protocol_seeds()
    expected = np.random.default_rng(42).choice(np.arange(101, 10000), size=100, replace=False)
    assert seeds == expected.tolist()
    assert len(set(seeds)) == 100
    assert min(seeds) >= 101 and max(seeds) <= 9999
    assert protocol_seeds() == seeds  # deterministic across calls
    assert protocol_seeds(5) == protocol_seeds(5)
    assert protocol_seeds(generator_seed=0) != seeds


def test_protocol_seeds_reject_impossible_counts():
    with pytest.raises(ValueError, match="n must be"):
        protocol_seeds(0)
    with pytest.raises(ValueError, match="n must be"):
        protocol_seeds(9900)


def test_summary_is_mean_of_max_reward_and_share_above_point_nine():
    result = ProtocolResult(
        seeds=[1, 2, 3, 4],
        max_rewards=[1.0, 0.95, 0.9, 0.2],
        successes_95=[True, False, False, False],
    )
    assert result.mean_reward == pytest.approx((1.0 + 0.95 + 0.9 + 0.2) / 4)
    assert result.success_rate == pytest.approx(0.5)  # 0.9 itself is not > 0.9
    assert result.success_95 == pytest.approx(0.25)
    assert result.to_dict()["episodes"]["seeds"] == [1, 2, 3, 4]


def test_intervals_cover_the_estimate_and_shrink_with_more_episodes():
    from lerobot_egobridge.evaluation import bootstrap_ci, wilson_interval

    rng = np.random.default_rng(0)
    small, large = rng.uniform(size=20), rng.uniform(size=500)
    lo, hi = bootstrap_ci(small)
    assert lo < small.mean() < hi
    lo2, hi2 = bootstrap_ci(large)
    assert hi2 - lo2 < (hi - lo) / 3
    assert bootstrap_ci([0.5] * 10) == [0.5, 0.5]
    # Wilson: 0/8 still allows ~32%, the reason 8 episodes cannot tell 33% from 0%.
    assert wilson_interval(0, 8)[0] == 0.0 and 0.3 < wilson_interval(0, 8)[1] < 0.35
    assert wilson_interval(0, 50)[1] < 0.08
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0  # exact, not 7e-18 off
    lo3, hi3 = wilson_interval(17, 50)
    assert lo3 < 17 / 50 < hi3


def test_hold_still_never_moves_the_pusher():
    from lerobot_egobridge.pusht.protocol import HoldStill, run_actor_episodes

    result = run_actor_episodes({"pusher": "triangle"}, protocol_seeds(3), HoldStill, max_steps=20, progress=False)
    assert result.steps == [20, 20, 20] and result.success_rate == 0.0
    assert 0.0 <= result.mean_reward < 0.3
    summary = result.summary()
    assert summary["mean_reward_ci"][0] <= summary["mean_reward"] <= summary["mean_reward_ci"][1]
