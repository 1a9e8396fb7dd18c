"""The one place converters create a LeRobotDataset, so codec and encoding choices stay
consistent: h264 (CPU-friendly, ~2x faster random-access decode than AV1 here), frames
staged as PNG by writer threads and encoded at save_episode. Not LeRobot's streaming
encoder: it is built for live recording and drops frames when encoding falls behind,
which a converter must never do.

``lossless=True`` stores cameras as PNG images instead of video: used for the per-worker
part datasets that the main process re-reads and encodes once (see parts.py).
"""

from __future__ import annotations

from pathlib import Path

from lerobot.configs.video import RGBEncoderConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset


def create_dataset(
    repo_id: str, fps: int, features: dict, root: Path, robot_type: str, lossless: bool = False
) -> LeRobotDataset:
    if lossless:
        features = {k: {**v, "dtype": "image"} if v["dtype"] == "video" else v for k, v in features.items()}
    return LeRobotDataset.create(
        repo_id,
        fps=fps,
        features=features,
        root=root,
        robot_type=robot_type,
        use_videos=not lossless,
        rgb_encoder=None if lossless else RGBEncoderConfig(vcodec="h264"),
        image_writer_threads=4,
    )


def save_episode(dataset: LeRobotDataset) -> None:
    """Encode cameras one after another: LeRobot's parallel path forks the process while its
    image-writer threads are alive (unsafe, and no faster on a 2-core machine)."""
    dataset.save_episode(parallel_encoding=False)
