"""One encoding pass: a checkpoint's latents of N robot and N human frames, as training sees them.

Frames come through the co-training dataset (robot frame + human frame under
``observation.human.*``, human chunks resampled to the policy's chunk size) and the checkpoint's
own preprocessor (per-embodiment normalisation), then through the acting weights (the EMA copy
when there is one) of the shared encoder in eval mode (centre crop, no dropout): the latents the
policy acts from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.policy.configuration_egobridge import human_key

ACTION = "action"


@dataclass
class Latents:
    """z of both embodiments with what the figures draw: (N, F) latents, (N, k, d) action chunks
    on the human dims (normalised, as DTW pairs them; and raw, as drawn), ego frames (N, H, W, 3)
    uint8, task strings."""

    robot: np.ndarray
    human: np.ndarray
    robot_chunks: torch.Tensor
    human_chunks: torch.Tensor
    robot_raw_chunks: np.ndarray
    human_raw_chunks: np.ndarray
    robot_frames: np.ndarray
    human_frames: np.ndarray
    robot_tasks: list[str]
    human_tasks: list[str]
    pairing: str = "dtw"
    dtw_window: int | None = None


def _to_uint8(image: torch.Tensor) -> np.ndarray:
    array = image.permute(1, 2, 0).numpy()
    return array if array.dtype == np.uint8 else np.round(np.clip(array, 0, 1) * 255).astype(np.uint8)


def encode(
    policy_path: Path, robot_root: Path, human_root: Path, samples: int = 256, seed: int = 0, batch_size: int = 32
) -> Latents:
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    from lerobot_egobridge.cotrain.dataset import CoTrainingDataset, load_human_dataset
    from lerobot_egobridge.evaluation import load_checkpoint
    from lerobot_egobridge.policy.configuration_egobridge import pick_ego_camera

    for what, path in (("checkpoint", policy_path / "config.json"), ("robot dataset", robot_root / "meta/info.json"),
                       ("human dataset", human_root / "meta/info.json")):  # fmt: skip
        if not path.is_file():
            raise EgoBridgeError(f"{path.parent}: not a {what} folder (no {path.name})")
    cfg = PreTrainedConfig.from_pretrained(policy_path)
    if cfg.type != "egobridge" or not cfg.human_features:
        raise EgoBridgeError(f"{policy_path}: not an egobridge checkpoint co-trained with a human dataset")
    meta = LeRobotDatasetMetadata(f"local/{robot_root.name}", root=robot_root)
    robot = LeRobotDataset(
        f"local/{robot_root.name}", root=robot_root, delta_timestamps={ACTION: [i / meta.fps for i in range(cfg.chunk_size)]}
    )
    human = load_human_dataset(f"local/{human_root.name}", str(human_root), episodes=None, chunk_size=cfg.chunk_size,
                               video_backend=None, tolerance_s=1e-4)  # fmt: skip
    ego = pick_ego_camera(list(robot.meta.camera_keys), cfg.ego_camera)
    pairs = CoTrainingDataset(robot, human, ego_camera=ego, chunk_size=cfg.chunk_size)
    policy, cfg, pre, _ = load_checkpoint(str(policy_path), ds_meta=robot.meta)
    model = policy.ema.average if policy.ema is not None else policy.model
    dims = policy.human_dims
    tasks = human.meta.tasks.sort_values("task_index").index.tolist()

    n = min(samples, len(robot), len(human))
    rng = np.random.default_rng(seed)
    robot_idx, human_idx = rng.choice(len(robot), n, replace=False), rng.choice(len(human), n, replace=False)
    out: dict[str, list] = {k: [] for k in ("zr", "zh", "ar", "ah", "rr", "rh", "fr", "fh", "tr", "th")}
    for start in tqdm(range(0, n, batch_size), desc="encoding", unit="batch"):
        items = [pairs[(int(r), int(h))] for r, h in zip(robot_idx[start : start + batch_size],
                                                          human_idx[start : start + batch_size], strict=True)]  # fmt: skip
        batch = {k: torch.stack([it[k] for it in items]) for k in items[0] if isinstance(items[0][k], torch.Tensor)}
        out["fr"] += [_to_uint8(im) for im in batch[ego]]
        out["fh"] += [_to_uint8(im) for im in batch[human_key(ego)]]
        out["rr"].append(batch[ACTION][..., dims].numpy())
        out["rh"].append(batch[human_key(ACTION)].numpy())
        for key in (ego, human_key(ego)):
            if batch[key].dtype == torch.uint8:
                batch[key] = batch[key].float() / 255.0
        batch["task"] = [it.get("task", "") for it in items]
        out["tr"] += batch["task"]
        out["th"] += [str(tasks[int(human.hf_dataset[int(h)]["task_index"])]) for h in
                      human_idx[start : start + batch_size]]  # fmt: skip
        with torch.no_grad():
            normed = pre(batch)
            out["zr"].append(model.encode_robot(normed).flatten(1).numpy())
            out["zh"].append(model.encode_human(normed).flatten(1).numpy())
        out["ar"].append(normed[ACTION][..., dims])
        out["ah"].append(normed[human_key(ACTION)])
    return Latents(
        robot=np.concatenate(out["zr"]),
        human=np.concatenate(out["zh"]),
        robot_chunks=torch.cat(out["ar"]).float(),
        human_chunks=torch.cat(out["ah"]).float(),
        robot_raw_chunks=np.concatenate(out["rr"]),
        human_raw_chunks=np.concatenate(out["rh"]),
        robot_frames=np.stack(out["fr"]),
        human_frames=np.stack(out["fh"]),
        robot_tasks=out["tr"],
        human_tasks=out["th"],
        pairing=cfg.pairing,
        dtw_window=cfg.dtw_window,
    )
