"""Pre/post-processing of the egobridge policy: per-embodiment normalisation.

Robot keys are normalised with the robot dataset's stats and ``observation.human.*`` keys with
the human dataset's own stats (paper: z-score per embodiment). Both live in the saved
pipeline, so a checkpoint carries them and ``lerobot-eval`` needs nothing extra.

A state dimension the demos barely move gets its std raised to ``state_std_floor`` times its
feature's largest std: a scripted ViperX expert holds each wrist joint within 1e-3 rad (std 1e-4),
so the ~0.2 rad a policy's own orientation errors gave it in one traced closed-loop episode arrived
as z = 2000. Not yet covered: fine-tuning with ``lerobot-train --policy.path`` overrides the saved
stats with the new dataset's raw ones (LeRobot's ``preprocessor_overrides``), which drops the floor.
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
    if dataset_stats is not None and config.state_std_floor > 0:
        dataset_stats = floor_state_std(dataset_stats, {**config.input_features, **human_obs}, config.state_std_floor)
    steps = make_default_policy_processor_steps(config, dataset_stats)
    normalize = NormalizerProcessorStep(
        features={**config.input_features, **config.output_features, **human_obs},
        norm_map=config.normalization_mapping,
        stats=dataset_stats,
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


def floor_state_std(
    stats: dict[str, dict[str, Any]], features: dict[str, PolicyFeature], ratio: float
) -> dict[str, dict[str, Any]]:
    """``stats`` with each STATE feature's per-dimension std raised to at least ``ratio`` x its largest."""
    out = dict(stats)
    for key, feature in features.items():
        if feature.type is FeatureType.STATE and "std" in stats.get(key, {}):
            std = torch.as_tensor(stats[key]["std"], dtype=torch.float32)
            out[key] = {**stats[key], "std": std.clamp(min=ratio * float(std.max()))}
    return out
