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
