"""The one hook into stock ``lerobot-train``: what egobridge needs built differently from LeRobot.

LeRobot 0.6.1 trains on a single dataset. ``train()`` looks up ``make_train_eval_datasets``,
``EpisodeAwareSampler`` and ``make_pre_post_processors`` in its module's globals at call time, and
LeRobot imports plugins after that module is loaded, so we swap those names there. The replacements
return exactly what LeRobot would have built except for egobridge runs: with a human dataset (a
CoTrainingDataset and its sampler), with ``cache_frames`` (the frames held in memory), and when
fine-tuning (the processors built anew).
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import lerobot

from lerobot_egobridge.cotrain.lerobot_pin import SUPPORTED_LEROBOT
from lerobot_egobridge.errors import CoTrainingError
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, pick_ego_camera

if TYPE_CHECKING:
    from lerobot_egobridge.cotrain.dataset import CoTrainingDataset
    from lerobot_egobridge.cotrain.frame_cache import CachedItems

TRAIN_MODULE = "lerobot.scripts.lerobot_train"
HOOKED = ("make_train_eval_datasets", "EpisodeAwareSampler", "make_pre_post_processors")  # names swapped there
_PATCHED_FLAG = "_egobridge_cotraining_hook"

# (co-training dataset, batch size) made by the last dataset call, waiting for its sampler (one train() per process).
_pending: tuple[CoTrainingDataset, int] | None = None
# (frame cache, dataset name) made by the dataset call, filled once the sampler is made: train() builds the
# policy, its processors and its optimizer in between, so a bad setting fails before minutes of decoding.
_unfilled: list[tuple[CachedItems, str]] = []


def _train_modules() -> list[ModuleType]:
    """lerobot_train as imported by the console script, and as ``__main__`` under ``python -m``/accelerate."""
    found = []
    for name in (TRAIN_MODULE, "__main__"):
        module = sys.modules.get(name)
        spec = getattr(module, "__spec__", None)
        if module is not None and (name == TRAIN_MODULE or (spec is not None and spec.name == TRAIN_MODULE)):
            found.append(module)
    return found


def install() -> bool:
    """Patch every loaded lerobot_train module; returns whether one was found. Idempotent."""
    modules = _train_modules()
    for module in modules:
        if getattr(module, _PATCHED_FLAG, False):
            continue
        missing = [n for n in HOOKED if not hasattr(module, n)]
        if missing:
            raise RuntimeError(
                f"lerobot-egobridge: lerobot {lerobot.__version__} changed lerobot_train ({', '.join(missing)} "
                f"missing); this plugin supports lerobot=={SUPPORTED_LEROBOT}"
            )
        module.make_train_eval_datasets = _datasets_hook(module.make_train_eval_datasets)
        module.EpisodeAwareSampler = _sampler_hook(module.EpisodeAwareSampler)
        module.make_pre_post_processors = _processors_hook(module.make_pre_post_processors)
        setattr(module, _PATCHED_FLAG, True)
    return bool(modules)


def _wants_cotraining(cfg) -> bool:
    return isinstance(getattr(cfg, "policy", None), EgoBridgeConfig) and bool(cfg.policy.human_repo_id)


def _datasets_hook(original):
    def make_train_eval_datasets(cfg):
        global _pending
        _pending = None  # nothing left by an earlier train() in this process that failed before its sampler
        _unfilled.clear()
        if not _wants_cotraining(cfg):
            if not (isinstance(getattr(cfg, "policy", None), EgoBridgeConfig) and cfg.policy.cache_frames):
                return original(cfg)
            from lerobot_egobridge.cotrain.frame_cache import CachedItems

            _check_cacheable(cfg)
            train, evaluation = original(cfg)  # target-only egobridge with its frames cached
            train = CachedItems(train, list(train.meta.camera_keys))
            _unfilled.append((train, cfg.dataset.repo_id))
            return train, evaluation
        if lerobot.__version__ != SUPPORTED_LEROBOT:
            raise RuntimeError(
                f"lerobot-egobridge co-training supports lerobot=={SUPPORTED_LEROBOT}, found {lerobot.__version__}"
            )
        from lerobot_egobridge.cotrain.dataset import CoTrainingDataset, load_human_dataset

        policy: EgoBridgeConfig = cfg.policy
        if cfg.dataset.root is not None and not Path(cfg.dataset.root).is_dir():
            raise CoTrainingError(f"robot dataset {cfg.dataset.repo_id}: root {cfg.dataset.root} does not exist")
        if cfg.dataset.streaming:
            raise CoTrainingError("egobridge co-training needs map-style datasets; drop --dataset.streaming")
        human = load_human_dataset(
            policy.human_repo_id,
            policy.human_root,
            episodes=policy.human_episodes,
            chunk_size=policy.chunk_size,
            video_backend=cfg.dataset.video_backend,
            tolerance_s=cfg.tolerance_s,
        )
        robot_train, robot_eval = original(cfg)
        if policy.cache_frames:
            from lerobot_egobridge.cotrain.frame_cache import CachedItems

            _check_cacheable(cfg)
            robot_train = CachedItems(robot_train, list(robot_train.meta.camera_keys))
            human = CachedItems(human, list(human.meta.camera_keys))
        try:
            ego = pick_ego_camera(list(robot_train.meta.camera_keys), policy.ego_camera)
        except ValueError as err:
            raise CoTrainingError(f"robot dataset {cfg.dataset.repo_id}: {err}") from None
        dataset = CoTrainingDataset(
            robot_train,
            human,
            ego_camera=ego,
            chunk_size=policy.chunk_size,
            use_imagenet_stats=cfg.dataset.use_imagenet_stats,
        )
        policy.human_features = dataset.human_policy_features()
        robot_action_dim = robot_train.meta.features["action"]["shape"][0]
        _check_action_mapping(policy, robot_action_dim, human.repo_id)
        logging.info(
            "egobridge co-training: robot %s (%d frames) + human %s (%d frames), B robot + B human per step",
            cfg.dataset.repo_id,
            robot_train.num_frames,
            human.repo_id,
            human.num_frames,
        )
        if policy.cache_frames:
            _unfilled.extend([(robot_train, cfg.dataset.repo_id), (human, human.repo_id)])
        _pending = (dataset, cfg.batch_size)  # the sampler needs the batch size to keep a step free of repeats
        return dataset, robot_eval

    return make_train_eval_datasets


def _check_cacheable(cfg) -> None:
    transforms = getattr(cfg.dataset, "image_transforms", None)
    if transforms is not None and getattr(transforms, "enable", False):
        raise CoTrainingError(
            "--policy.cache_frames=true would freeze the random image transforms; drop one of "
            "--policy.cache_frames and --dataset.image_transforms.enable"
        )
    if getattr(cfg.dataset, "streaming", False):
        raise CoTrainingError("--policy.cache_frames=true needs a map-style dataset; drop --dataset.streaming")


def _check_action_mapping(policy: EgoBridgeConfig, robot_action_dim: int, human_name: str) -> None:
    """Fail at start-up, naming the dataset, when the human action cannot be placed on the robot's."""
    from lerobot.configs.types import FeatureType, PolicyFeature

    saved = policy.output_features
    policy.output_features = {"action": PolicyFeature(FeatureType.ACTION, (robot_action_dim,))}
    try:
        policy.resolved_human_action_dims()
    except ValueError as err:
        raise CoTrainingError(f"human dataset {human_name}: key 'action': {err}") from None
    finally:
        policy.output_features = saved


def _sampler_hook(original):
    def episode_aware_sampler(*args, **kwargs):
        sampler = _make_sampler(original, *args, **kwargs)
        for cache, name in _unfilled:  # in this rank's process, before its DataLoader workers start
            cache.fill(f"caching {name}")
        _unfilled.clear()
        return sampler

    return episode_aware_sampler


def _make_sampler(original, *args, **kwargs):
    """LeRobot's sampler, wrapped in a CoTrainingSampler when the last dataset call co-trains."""
    global _pending
    sampler = original(*args, **kwargs)
    if _pending is None:
        return sampler
    from accelerate import PartialState

    from lerobot_egobridge.cotrain.sampler import CoTrainingSampler

    (dataset, batch_size), _pending = _pending, None
    human = dataset.human
    episodes = human.episodes if human.episodes is not None else range(human.meta.total_episodes)
    bounds = human.meta.episodes
    return CoTrainingSampler(
        sampler,
        [bounds["dataset_from_index"][e] for e in episodes],
        [bounds["dataset_to_index"][e] for e in episodes],
        seed=kwargs.get("seed", 0),
        window=batch_size * PartialState().num_processes,
        human_absolute_to_relative=human.absolute_to_relative_idx,
    )


def _processors_hook(original):
    def make_pre_post_processors(policy_cfg, pretrained_path=None, **kwargs):
        stats = kwargs.get("dataset_stats")
        if not (isinstance(policy_cfg, EgoBridgeConfig) and pretrained_path and stats is not None):
            return original(policy_cfg, pretrained_path=pretrained_path, **kwargs)
        # A fine-tune (lerobot-train passes dataset stats with a pretrained path then, never on a resume).
        # LeRobot would load the checkpoint's pipeline and hand the new raw stats and the robot features to
        # both steps registered as normalisers: that undoes the std floor and freeze, leaves every
        # observation.human.* key unnormalised and normalises the robot action twice. The pipeline is a
        # function of the config and the stats alone, so it is built anew, as a first training builds it.
        from lerobot.processor import RenameObservationsProcessorStep

        preprocessor, postprocessor = original(policy_cfg, dataset_stats=stats)
        overrides = (kwargs.get("preprocessor_overrides") or {}).get("rename_observations_processor") or {}
        if overrides.get("rename_map"):  # lerobot-train's --rename_map, set as its override would set it
            for step in preprocessor.steps:
                if isinstance(step, RenameObservationsProcessorStep):
                    step.rename_map = dict(overrides["rename_map"])
        return preprocessor, postprocessor

    return make_pre_post_processors
