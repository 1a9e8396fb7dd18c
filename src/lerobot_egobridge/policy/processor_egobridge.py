"""Pre/post-processing of the egobridge policy: per-embodiment normalisation.

Robot keys are normalised with the robot dataset's stats and ``observation.human.*`` keys with
the human dataset's own stats (paper: z-score per embodiment). Both live in the saved
pipeline, so a checkpoint carries them and ``lerobot-eval`` needs nothing extra.

State dimensions the demos barely move are conditioned before the normaliser is built
(``condition_state_stats``). A scripted ViperX expert holds forearm roll and wrist rotate within
1e-3 rad (std 1e-4); in closed loop a policy's own orientation errors move them by ~0.1-0.2 rad,
which plain z-scores turn into z = 2000. Flooring their std at a tenth of the largest still left
|z| ~ 1.5 in the idle arm, enough to move the active arm's chunk by 4 cm in one traced episode; the
demos never vary them, so the policy has nothing to learn from them and they are frozen (z = 0).
A fine-tune (``lerobot-train --policy.path``) builds this pipeline anew from the new dataset's
stats (``cotrain.train_hook``) rather than load the checkpoint's and override its stats.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.processor import NormalizerProcessorStep
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines
from lerobot.utils.constants import ACTION

from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key


def make_egobridge_pre_post_processors(
    config: EgoBridgeConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[Any, Any]:
    human_obs = {k: ft for k, ft in config.human_features.items() if ft.type is not FeatureType.ACTION}
    input_stats = dataset_stats
    if dataset_stats is not None:
        input_stats = condition_state_stats(
            dataset_stats, {**config.input_features, **human_obs}, config.state_std_floor, config.state_freeze_ratio
        )
    steps = make_default_policy_processor_steps(config, dataset_stats)  # its unnormaliser: plain stats
    normalize = NormalizerProcessorStep(
        features={**config.input_features, **config.output_features, **human_obs},
        norm_map=config.normalization_mapping,
        stats=input_stats,
    )
    input_steps = [steps.rename_observations, steps.add_batch_dim, steps.to_device, normalize]

    action_key = human_key(ACTION)
    if action_key in config.human_features:
        # The human action travels as an observation key (so the preprocessor keeps it); a second
        # normaliser treats it with the ACTION mode and the human action stats.
        shape = config.human_features[action_key].shape
        stats = {action_key: dataset_stats[action_key]} if dataset_stats and action_key in dataset_stats else None
        input_steps.append(
            NormalizerProcessorStep(
                features={action_key: PolicyFeature(FeatureType.STATE, shape)},
                norm_map={FeatureType.STATE: config.normalization_mapping[FeatureType.ACTION.value]},
                stats=stats,
                normalize_observation_keys={action_key},
            )
        )
    return make_policy_processor_pipelines(input_steps=input_steps, output_steps=[steps.unnormalize, steps.to_cpu])


FROZEN_HALF_WIDTH = 1e30  # a frozen interval's half width: LeRobot's 2 (x - lo) / (hi - lo) - 1 is then 0
_INTERVALS = (("min", "max"), ("q01", "q99"), ("q10", "q90"))  # the bounds of MIN_MAX and the quantile modes


def _condition_spread(spread: torch.Tensor, floor: float, freeze: float) -> torch.Tensor:
    """Per-dimension spreads (inf = frozen) conditioned on the largest finite one, m: under ``freeze`` x m
    becomes inf, the others at least ``floor`` x m."""
    finite = spread[torch.isfinite(spread)]
    if finite.numel() == 0:
        return spread
    largest = float(finite.max())
    conditioned = spread.clamp(min=floor * largest)
    conditioned[spread < freeze * largest] = torch.inf
    return conditioned


def condition_state_stats(
    stats: dict[str, dict[str, Any]], features: dict[str, PolicyFeature], floor: float, freeze: float
) -> dict[str, dict[str, Any]]:
    """``stats`` with each STATE feature's per-dimension spread conditioned on the feature's largest, m.

    The spread is the std (MEAN_STD) and the half width of each interval LeRobot's other modes divide
    by (min/max, q01/q99, q10/q90). A dimension whose spread is below ``freeze`` x m is frozen: std = inf,
    an interval of half width ``FROZEN_HALF_WIDTH``, so it normalises to 0 whatever the robot does. Every
    other one is widened to at least ``floor`` x m (an interval about its midpoint); dimensions neither frozen
    nor widened keep their stats exactly. Idempotent (m is taken over the unfrozen spreads), so stats that were
    conditioned once pass through unchanged. The frozen half width needs float32 or wider inputs (LeRobot casts
    the stats to the input's dtype; in float16 1e30 overflows).
    """
    out = dict(stats)
    for key, feature in features.items():
        if feature.type is not FeatureType.STATE or key not in stats:
            continue
        conditioned = dict(stats[key])
        if "std" in conditioned:
            std = torch.as_tensor(conditioned["std"], dtype=torch.float32)
            conditioned["std"] = _condition_spread(std, floor, freeze)
        for lo_key, hi_key in _INTERVALS:
            if lo_key in conditioned and hi_key in conditioned:
                lo = torch.as_tensor(conditioned[lo_key], dtype=torch.float32)
                hi = torch.as_tensor(conditioned[hi_key], dtype=torch.float32)
                spread = (hi - lo) / 2
                spread = torch.where(spread >= FROZEN_HALF_WIDTH, torch.inf, spread)
                half = _condition_spread(spread, floor, freeze)
                changed = half != spread  # the others keep their bounds bit for bit
                half, mid = torch.where(torch.isinf(half), FROZEN_HALF_WIDTH, half), (lo + hi) / 2
                conditioned[lo_key] = torch.where(changed, mid - half, lo)
                conditioned[hi_key] = torch.where(changed, mid + half, hi)
        out[key] = conditioned
    return out
