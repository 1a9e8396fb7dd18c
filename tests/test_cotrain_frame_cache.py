"""--policy.cache_frames: each item is decoded once and comes back exactly as decoded."""

from __future__ import annotations

import pytest
import torch

from lerobot_egobridge.cotrain.episode_reader import episode_items
from lerobot_egobridge.cotrain.frame_cache import CachedItems


class _Counting(torch.utils.data.Dataset):
    def __init__(self, dataset):
        self.dataset, self.reads, self.meta = dataset, 0, dataset.meta

    def __len__(self):
        return len(self.dataset)

    def __getitem__(self, i):
        self.reads += 1
        return self.dataset[i]


def test_cached_items_equal_the_decoded_ones_and_are_read_once(synthetic_data):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    robot = LeRobotDataset("local/robot", root=synthetic_data["robot"])
    counting = _Counting(robot)
    cached = CachedItems(counting, list(robot.meta.camera_keys))
    assert len(cached) == len(robot) and cached.meta is robot.meta  # the wrapped dataset's face
    for i in (0, 5, 0, 5, 17):
        got, want = cached[i], robot[i]
        assert got.keys() == want.keys()
        for key, value in want.items():
            if isinstance(value, torch.Tensor):
                assert got[key].dtype == value.dtype and torch.equal(got[key], value), key
            else:
                assert got[key] == value
    assert counting.reads == 3  # items 0, 5, 17: each decoded once


def assert_same_item(got: dict, want: dict, where: str) -> None:
    assert got.keys() == want.keys(), where
    for key, value in want.items():
        if isinstance(value, torch.Tensor):
            assert got[key].dtype == value.dtype and torch.equal(got[key], value), f"{where}: {key}"
        else:
            assert got[key] == value, f"{where}: {key}"


@pytest.mark.parametrize(
    ("which", "episodes", "backend"),
    [("robot", None, "pyav"), ("robot", [2, 0], "torchcodec"), ("robot", [2, 0], "pyav"), ("human", [1, 2], None)],
)
def test_episode_reader_builds_exactly_the_items_lerobot_builds_one_by_one(synthetic_data, which, episodes, backend):
    """Bulk reads (one table read, one decode per episode and camera) against LeRobotDataset's own
    __getitem__: the whole dataset and episodes picked out of order, both video decoders, action windows
    that run past episode ends (padding) and, for the human, uint8 frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot.utils.import_utils import get_safe_default_video_backend

    from lerobot_egobridge.cotrain.dataset import load_human_dataset

    if backend == "torchcodec" and get_safe_default_video_backend() != "torchcodec":
        pytest.skip("torchcodec cannot load here (FFmpeg's shared libraries; ./dev.sh setup installs them)")
    root = synthetic_data[which]
    if which == "robot":
        fps = LeRobotDataset("local/robot", root=root).meta.fps
        dataset = LeRobotDataset("local/robot", root=root, episodes=episodes, video_backend=backend,
                                 delta_timestamps={"action": [i / fps for i in range(-2, 7)]})  # fmt: skip
    else:
        dataset = load_human_dataset("local/human", str(root), episodes=episodes, chunk_size=9, video_backend=backend,
                                     tolerance_s=1e-4)  # fmt: skip
    assert dataset.meta.video_keys and dataset.num_episodes == (len(episodes) if episodes else dataset.meta.total_episodes)
    items = list(episode_items(dataset))
    assert [i for i, _ in items] == list(range(len(dataset)))
    for i, item in items:
        assert_same_item(item, dataset[i], f"{which} item {i}")
    assert any(item["action_is_pad"].any() for _, item in items)  # windows reached past an episode's end


def test_episode_reader_decodes_long_episodes_in_runs_of_rows(synthetic_data, monkeypatch):
    """With room for 5.5 rows of frames per run, every episode is decoded in runs of 5 rows per camera (its
    last run shorter), and the items are still LeRobot's own."""
    import math

    import lerobot.datasets.video_utils as video_utils
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_egobridge.cotrain import episode_reader

    dataset = LeRobotDataset("local/robot", root=synthetic_data["robot"])
    meta = dataset.meta
    row_bytes = sum(4 * math.prod(meta.features[key]["shape"]) for key in meta.video_keys)
    monkeypatch.setattr(episode_reader, "DECODE_BYTES", 5 * row_bytes + row_bytes // 2)
    calls = []
    decode = video_utils.decode_video_frames

    def counting(path, timestamps, *args, **kwargs):
        calls.append(len(timestamps))
        return decode(path, timestamps, *args, **kwargs)

    monkeypatch.setattr(video_utils, "decode_video_frames", counting)
    items = list(episode_items(dataset))
    lengths = [ep["dataset_to_index"] - ep["dataset_from_index"] for ep in meta.episodes]
    assert any(n % 5 for n in lengths)  # a last run shorter than the others
    runs = [min(5, n - first) for n in lengths for first in range(0, n, 5)]  # rows per run, every episode
    assert sorted(calls) == sorted(runs * len(meta.video_keys))  # one decode call per run and camera
    for i, item in items:
        assert_same_item(item, dataset[i], f"robot item {i}")


def test_episode_reader_declines_what_it_does_not_reproduce(synthetic_data, monkeypatch):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = synthetic_data["robot"]
    meta = LeRobotDataset("local/robot", root=root).meta
    frames = LeRobotDataset("local/robot", root=root, delta_timestamps={meta.video_keys[0]: [-1 / meta.fps, 0.0]})
    assert episode_items(frames) is None  # windows of frames: item by item
    plain = LeRobotDataset("local/robot", root=root)
    assert episode_items(plain) is not None
    import lerobot

    monkeypatch.setattr(lerobot, "__version__", "0.7.0")  # a reader whose private attributes it does not know
    assert episode_items(plain) is None


def test_fill_reads_everything_once_in_bulk_or_item_by_item(synthetic_data, monkeypatch):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    robot = LeRobotDataset("local/robot", root=synthetic_data["robot"])
    counting = _Counting(robot)  # not a LeRobotDataset: the bulk reader declines, fill reads item by item
    assert episode_items(counting) is None
    cached = CachedItems(counting, list(robot.meta.camera_keys)).fill()
    assert counting.reads == len(robot)
    one_by_one = []
    monkeypatch.setattr(LeRobotDataset, "__getitem__", lambda self, i: one_by_one.append(i))
    bulk = CachedItems(robot, list(robot.meta.camera_keys)).fill()
    assert one_by_one == []  # a LeRobotDataset is filled in bulk, never item by item
    monkeypatch.undo()
    for i in range(len(robot)):
        assert_same_item(cached[i], robot[i], f"item {i}")
        assert_same_item(bulk[i], robot[i], f"bulk item {i}")
    assert counting.reads == len(robot)  # cached reads never reach the dataset again
