"""Decode each frame once: a dataset whose items are kept in memory after their first read.

On a CPU, decoding video costs about as much as a small network's training step, and a run of
thousands of steps reads every frame many times. ``CachedItems`` keeps each item (images as
uint8, exactly recoverable since they were decoded from uint8) in the process that read it. It
is opt-in (``--policy.cache_frames=true``) because a large multi-camera dataset does not fit; it is
filled in the main process, so forked DataLoader workers share it copy-on-write and spawned ones
each get a pickled copy (the CPU presets load in the main process, ``num_workers=0``). It refuses
random image transforms, which must differ on every read.
``fill`` reads everything up front, in bulk for a LeRobotDataset (``episode_reader``): ~13x
cheaper per item than the first epoch's item-by-item reads.
"""

from __future__ import annotations

from typing import Any

import torch
from tqdm import tqdm

from lerobot_egobridge.cotrain.episode_reader import episode_items


class CachedItems(torch.utils.data.Dataset):
    """Wraps a map-style dataset; everything but ``__getitem__`` is the wrapped dataset's."""

    def __init__(self, dataset: Any, image_keys: list[str]):
        self.dataset = dataset
        self.image_keys = set(image_keys)
        self._items: dict[int, dict[str, Any]] = {}

    def __len__(self) -> int:
        return len(self.dataset)

    def __getattr__(self, name: str) -> Any:
        if name == "dataset":  # not set yet (unpickling): never recurse
            raise AttributeError(name)
        return getattr(self.dataset, name)

    def _pack(self, item: dict[str, Any]) -> dict[str, Any]:
        packed = dict(item)
        for key in self.image_keys & item.keys():
            value = item[key]
            if value.is_floating_point():
                packed[key] = (value * 255.0).round_().to(torch.uint8)
                packed.setdefault("_float_images", []).append(key)
        return packed

    @staticmethod
    def _unpack(packed: dict[str, Any]) -> dict[str, Any]:
        # Copies, so that nothing downstream can change the cache in place.
        item = {k: v.clone() if isinstance(v, torch.Tensor) else v for k, v in packed.items() if k != "_float_images"}
        for key in packed.get("_float_images", ()):
            item[key] = packed[key].to(torch.float32) / 255.0
        return item

    def fill(self, desc: str = "caching frames") -> CachedItems:
        """Read and keep every item now, with a progress bar on stderr; returns self."""
        if len(self._items) < len(self):
            items = episode_items(self.dataset)
            if items is None:  # not a dataset the bulk reader covers: item by item
                items = ((i, self.dataset[i]) for i in range(len(self)))
            for index, item in tqdm(items, total=len(self), desc=desc, leave=False):
                self._items[index] = self._pack(item)
        return self

    def __getitem__(self, index: int) -> dict[str, Any]:
        index = int(index)
        if index not in self._items:
            self._items[index] = self._pack(self.dataset[index])
        return self._unpack(self._items[index])
