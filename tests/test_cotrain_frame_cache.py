"""--policy.cache_frames: each item is decoded once and comes back exactly as decoded."""

from __future__ import annotations

import torch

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
