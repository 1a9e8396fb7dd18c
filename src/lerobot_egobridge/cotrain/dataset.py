"""CoTrainingDataset: one item = one robot frame + one human frame (Algorithm 1, lines 3-4).

Robot keys keep LeRobot's names; human keys move under ``observation.human.`` (``human_key``), so
a batch of B items is exactly B robot + B human samples and LeRobot's preprocessor keeps both.
Human action chunks come in two layouts:
- per-frame actions (d,), gathered into k-step chunks at the human dataset's own fps (sim data);
- precomputed chunks (S, d) stored per frame with an optional ``action_is_pad`` (S,) mask (Aria
  data, actions already in the camera frame of timestep t), linearly resampled to k steps here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.datasets import LeRobotDataset
from lerobot.utils.constants import ACTION, IMAGENET_STATS, OBS_STATE

from lerobot_egobridge.errors import CoTrainingError
from lerobot_egobridge.policy.configuration_egobridge import human_key

PAD_SUFFIX = "_is_pad"


def resample_chunk(chunk: torch.Tensor, is_pad: torch.Tensor, steps: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Linearly resample an (S, d) chunk to (steps, d) over the same time span.

    A resampled step is padding when either sample it interpolates between is padding, so a
    missing hand is never filled in from its neighbours.
    """
    s = chunk.shape[0]
    pos = torch.linspace(0, s - 1, steps, dtype=torch.float64)
    lo = pos.floor().long().clamp(max=s - 1)
    hi = (lo + 1).clamp(max=s - 1)
    w = (pos - lo).to(chunk.dtype).unsqueeze(-1)
    out = chunk[lo] * (1 - w) + chunk[hi] * w
    exact = w.squeeze(-1) == 0
    pad = is_pad[lo] | (is_pad[hi] & ~exact)
    return out, pad


def hold_padded_steps(chunk: torch.Tensor, is_pad: torch.Tensor) -> torch.Tensor:
    """Replace padded (possibly NaN) steps of an (S, d) chunk by the nearest earlier valid step
    (the first valid one before it), so losses and DTW stay finite; the mask still marks them."""
    valid = ~is_pad & torch.isfinite(chunk).all(-1)
    if valid.all():
        return chunk
    if not valid.any():
        return torch.zeros_like(chunk)
    steps = torch.arange(chunk.shape[0])
    last_valid = torch.cummax(torch.where(valid, steps, -1), 0).values
    first_valid = int(steps[valid][0])
    return chunk[torch.where(last_valid < 0, first_valid, last_valid)]


def _pooled_chunk_stats(stats: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-dim stats of a (S, d) chunk feature, pooled over its S steps (the chunk is resampled)."""
    out = {}
    for name, value in stats.items():
        value = np.asarray(value)
        if value.ndim < 2 or name == "count":
            out[name] = value
        elif name == "min":
            out[name] = value.min(axis=0)
        elif name == "max":
            out[name] = value.max(axis=0)
        elif name == "std":
            mean = np.asarray(stats["mean"])
            pooled_mean = mean.mean(axis=0)
            out[name] = np.sqrt(np.maximum((value**2 + mean**2).mean(axis=0) - pooled_mean**2, 0.0))
        else:  # mean and quantiles: average over steps
            out[name] = value.mean(axis=0)
    return out


class CoTrainingMeta:
    """The robot dataset's metadata as lerobot-train sees it, plus the human stats and camera.

    ``features`` stay the robot's (they become the policy's inputs); ``stats`` gain the human
    keys under ``observation.human.*`` so the policy's normaliser gets each embodiment's own stats.
    """

    def __init__(self, robot_meta: Any, human_stats: dict[str, dict], human_cameras: list[str]):
        self._robot_meta = robot_meta
        self.stats = {**robot_meta.stats, **human_stats}
        self.camera_keys = list(robot_meta.camera_keys) + human_cameras

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._robot_meta, name)


class CoTrainingDataset(torch.utils.data.Dataset):
    """Pairs a robot LeRobotDataset with a human one; index it with ``(robot_idx, human_idx)``.

    ``CoTrainingSampler`` yields such pairs. A plain int ``i`` pairs robot frame ``i`` with human
    frame ``i % len(human)``, which is only meant for inspection.
    """

    def __init__(
        self,
        robot: LeRobotDataset,
        human: LeRobotDataset,
        *,
        ego_camera: str,
        chunk_size: int,
        use_imagenet_stats: bool = True,
    ):
        self.robot, self.human = robot, human
        self.ego_camera, self.chunk_size = ego_camera, chunk_size
        name = human.repo_id
        features = human.meta.features
        if ego_camera not in features:
            raise CoTrainingError(
                f"human dataset {name}: no ego camera {ego_camera!r} (it has {sorted(human.meta.camera_keys)}); "
                "the robot's ego camera and the human's must share a key"
            )
        if ACTION not in features:
            raise CoTrainingError(f"human dataset {name}: no 'action' feature")
        action_shape = tuple(features[ACTION]["shape"])
        if len(action_shape) not in (1, 2):
            raise CoTrainingError(f"human dataset {name}: 'action' must be (d,) or (S, d), got {action_shape}")
        self.precomputed_chunks = len(action_shape) == 2
        if self.precomputed_chunks and action_shape[0] < 2:
            raise CoTrainingError(
                f"human dataset {name}: 'action' chunk of {action_shape[0]} step(s) cannot be resampled to "
                f"chunk_size={chunk_size} (needs >= 2 steps)"
            )
        self.human_action_dim = action_shape[-1]
        self.human_state = OBS_STATE if OBS_STATE in features else None
        self.stored_pad = ACTION + PAD_SUFFIX if ACTION + PAD_SUFFIX in features else None
        if self.stored_pad is not None and not self.precomputed_chunks:
            raise CoTrainingError(f"human dataset {name}: a stored 'action_is_pad' needs (S, d) action chunks")

        human_stats = {}
        for key in [ego_camera, self.human_state, ACTION]:
            if key is None:
                continue
            stats = {k: np.asarray(v) for k, v in human.meta.stats[key].items()}
            if key == ego_camera and use_imagenet_stats:
                stats.update({k: np.asarray(v, dtype=np.float32) for k, v in IMAGENET_STATS.items()})
            if key == ACTION and self.precomputed_chunks:
                stats = _pooled_chunk_stats(stats)
            human_stats[human_key(key)] = stats
        self.meta = CoTrainingMeta(robot.meta, human_stats, [human_key(ego_camera)])

    # what lerobot-train reads off its dataset
    @property
    def num_frames(self) -> int:
        return self.robot.num_frames

    @property
    def num_episodes(self) -> int:
        return self.robot.num_episodes

    @property
    def episodes(self):
        return self.robot.episodes

    @property
    def absolute_to_relative_idx(self):
        return self.robot.absolute_to_relative_idx

    def __len__(self) -> int:
        return len(self.robot)

    def human_policy_features(self) -> dict[str, PolicyFeature]:
        """Shapes the policy needs to build its human stems (saved in its config)."""
        features = self.human.meta.features
        image_shape = tuple(features[self.ego_camera]["shape"])
        if features[self.ego_camera]["names"][2] in ("channel", "channels"):
            image_shape = (image_shape[2], image_shape[0], image_shape[1])
        out = {human_key(self.ego_camera): PolicyFeature(FeatureType.VISUAL, image_shape)}
        if self.human_state is not None:
            out[human_key(OBS_STATE)] = PolicyFeature(FeatureType.STATE, tuple(features[OBS_STATE]["shape"]))
        out[human_key(ACTION)] = PolicyFeature(FeatureType.ACTION, (self.human_action_dim,))
        return out

    def __getitem__(self, index: int | tuple[int, int]) -> dict[str, Any]:
        robot_idx, human_idx = index if isinstance(index, tuple) else (index, index % len(self.human))
        item = self.robot[int(robot_idx)]
        item.update(self._human_item(int(human_idx)))
        return item

    def _human_item(self, idx: int) -> dict[str, torch.Tensor]:
        frame = self.human[idx]
        out = {human_key(self.ego_camera): frame[self.ego_camera]}
        if self.human_state is not None:
            out[human_key(OBS_STATE)] = frame[OBS_STATE]
        action = frame[ACTION]
        if self.precomputed_chunks:
            pad = frame[self.stored_pad].bool() if self.stored_pad else torch.zeros(action.shape[0], dtype=torch.bool)
            pad = pad | ~torch.isfinite(action).all(-1)
            action, pad = resample_chunk(hold_padded_steps(action, pad), pad, self.chunk_size)
        else:
            pad = frame[ACTION + PAD_SUFFIX]
        out[human_key(ACTION)] = action
        out[human_key(ACTION + PAD_SUFFIX)] = pad
        return out


def load_human_dataset(
    repo_id: str,
    root: str | None,
    *,
    episodes: list[int] | None,
    chunk_size: int,
    video_backend: str | None,
    tolerance_s: float,
) -> LeRobotDataset:
    """The human LeRobotDataset, with k-step action windows for per-frame actions."""
    if root is not None and not Path(root).is_dir():
        raise CoTrainingError(f"human dataset {repo_id}: root {root} does not exist")
    from lerobot.datasets import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    action = meta.features.get(ACTION)
    delta = None
    if action is not None and len(action["shape"]) == 1:
        delta = {ACTION: [i / meta.fps for i in range(chunk_size)]}
    return LeRobotDataset(
        repo_id,
        root=root,
        episodes=episodes,
        delta_timestamps=delta,
        video_backend=video_backend,
        return_uint8=True,
        tolerance_s=tolerance_s,
    )
