"""The one place LeRobotDatasets are created and their episodes saved, so codec and encoding
choices stay consistent: h264 (CPU-friendly, ~2x faster random-access decode than AV1 here),
frames staged as PNG by writer threads and encoded at save_episode. Not LeRobot's streaming
encoder: it is built for live recording and drops frames when encoding falls behind, which a
converter must never do.

``lossless=True`` stores cameras as PNG images instead of video: the per-worker part datasets
that the main process re-reads and encodes once (see parts.py), and image datasets for tests.

``rendered=True`` is for simulated demos (collect-pusht, collect-viperx): the policy trained on them
is evaluated on the simulator's clean renders, so their video must not carry artefacts the renders
lack. LeRobot's default (4:2:0 chroma, crf 30) costs a 48x64 ViperX ego frame a mean 0.036 of its
[0, 1] range and blurs the green target pad into its neighbours; a policy trained on such frames
chose the target's arm on dataset frames and the same arm on every fresh render. 4:4:4 at crf 0
stays within 0.008 of the render (colour-space rounding only) for ~5x the bytes over three cameras,
small at sim frame sizes (benchmarks/sim_frame_fidelity.py).
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterator
from pathlib import Path

from lerobot.configs.video import RGBEncoderConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset

CONVERSION_RECORD = "meta/egobridge_conversion.json"
"""Where converters record their options and per-recording summaries inside the dataset."""
RENDERED_VIDEO = {"pix_fmt": "yuv444p", "crf": 0}
"""Encoder options for simulated demos, over RGBEncoderConfig's defaults (yuv420p, crf 30) kept for recordings."""


@contextlib.contextmanager
def new_dataset(
    repo_id: str,
    fps: int,
    features: dict,
    root: Path,
    robot_type: str | None = None,
    lossless: bool = False,
    rendered: bool = False,
) -> Iterator[LeRobotDataset]:
    """A new LeRobotDataset at ``root``, finalized when the block ends (:func:`_finalize`).

    On an error its writers are closed at once, while the caller's temp folder still exists: left to the
    garbage collector, LeRobot flushes its buffered episode metadata later and re-creates a folder that
    ``atomic_dir`` has removed. A second error from closing a half-written dataset gives way to the first."""
    if lossless:
        features = {k: {**v, "dtype": "image"} if v["dtype"] == "video" else v for k, v in features.items()}
    dataset = LeRobotDataset.create(
        repo_id,
        fps=fps,
        features=features,
        root=root,
        robot_type=robot_type,
        use_videos=not lossless,
        rgb_encoder=None if lossless else RGBEncoderConfig(vcodec="h264", **(RENDERED_VIDEO if rendered else {})),
        image_writer_threads=4,
    )
    try:
        yield dataset
    except BaseException:
        with contextlib.suppress(Exception):
            dataset.finalize()
        raise
    _finalize(dataset)


def save_episode(dataset: LeRobotDataset) -> None:
    """Encode cameras one after another: LeRobot's parallel path forks the process while its
    image-writer threads are alive (unsafe, and no faster on a 2-core machine)."""
    dataset.save_episode(parallel_encoding=False)


def _finalize(dataset: LeRobotDataset) -> None:
    """Close the dataset's files; drop LeRobot's PNG staging folder once the videos hold its frames."""
    dataset.finalize()
    images = Path(dataset.root) / "images"
    if dataset.meta.video_keys and images.is_dir() and not any(p.is_file() for p in images.rglob("*")):
        shutil.rmtree(images)
