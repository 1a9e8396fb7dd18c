"""Every item of a LeRobotDataset, read episode by episode instead of item by item.

LeRobotDataset builds one item at a time: a row lookup plus an Arrow window query per action key
and a seek-and-decode per camera. Filling the frame cache that way was the first epoch of a CPU run,
~10 of a 53-minute ViperX training. Here the table is read once per episode and each episode's video
decoded per camera in runs of rows (``DECODE_BYTES``), giving the same items (tested equal to
``dataset[i]``, key by key) at ~1/13 of the cost per item (docs/benchmarks.md). It follows the item
recipe of lerobot 0.6.1's ``DatasetReader.get_item`` (rows, clamped delta windows with ``*_is_pad``, each item's frame,
the task string) and declines, returning None, what it does not cover: another lerobot version (its
reader's private attributes may differ), image transforms (the cache refuses them anyway), depth video
and windows of frames; callers then read item by item.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from typing import Any

import torch

from lerobot_egobridge.cotrain.lerobot_pin import SUPPORTED_LEROBOT

# One run of rows' video frames, all cameras together, counted as float32: a CPU preset's episode in one run
# (48x64, three cameras: ~1200 rows), ~12 rows at 480x640. The last item handed out keeps its run alive while
# the next one decodes, so by count up to two runs' frames (256 MiB) are held at once (a bound, not a
# measurement), never a long full-size episode's.
DECODE_BYTES = 128 * 2**20


def episode_items(dataset: Any) -> Iterator[tuple[int, dict[str, Any]]] | None:
    """(index, item) for every item of ``dataset`` in index order, or None when it is not a plain
    LeRobotDataset this reader reproduces."""
    import lerobot
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if type(dataset) is not LeRobotDataset:
        return None
    if lerobot.__version__ != SUPPORTED_LEROBOT:
        logging.warning("frame cache: lerobot %s is not %s, so it is filled item by item (slower)",
                        lerobot.__version__, SUPPORTED_LEROBOT)  # fmt: skip
        return None
    reader = dataset._ensure_reader()
    if reader.hf_dataset is None:
        reader.load_and_activate()
    meta = reader._meta
    if reader._image_transforms is not None or meta.depth_keys or set(reader.delta_indices or ()) & set(meta.video_keys):
        return None  # transforms, depth, or frame windows (egobridge asks for none of them)
    return _items(reader, meta)


def _items(reader: Any, meta: Any) -> Iterator[tuple[int, dict[str, Any]]]:
    from lerobot.datasets.video_utils import decode_video_frames

    table = reader.hf_dataset
    episode = torch.stack(table.select_columns(["episode_index"])[:]["episode_index"]).tolist()
    to_relative = reader._absolute_to_relative_idx
    relative = (lambda idx: idx) if to_relative is None else to_relative.__getitem__  # absolute -> table row
    deltas = reader.delta_indices or {}
    row_bytes = sum(4 * math.prod(meta.features[key]["shape"]) for key in meta.video_keys)  # float32 frames
    rows_per_decode = max(1, DECODE_BYTES // max(1, row_bytes))
    start, n = 0, len(table)
    while start < n:  # one episode's rows are contiguous, and every window stays inside its episode
        ep_idx, stop = episode[start], start
        while stop < n and episode[stop] == ep_idx:
            stop += 1
        ep = meta.episodes[ep_idx]
        ep_from, ep_to = ep["dataset_from_index"], ep["dataset_to_index"]
        if (relative(ep_from), relative(ep_to - 1)) != (start, stop - 1):
            raise RuntimeError(f"{reader.root}: episode {ep_idx}'s rows are not rows {start}-{stop - 1} of the table")
        rows = table[start:stop]  # {column: list of per-row tensors}
        items = [{key: rows[key][i] for key in rows} for i in range(stop - start)]
        absolute = torch.stack(rows["index"])
        for key, key_deltas in deltas.items():  # LeRobot's windows: clamped into the episode, padding flagged
            window = absolute[:, None] + torch.tensor(key_deltas)[None, :]
            pad = (window < ep_from) | (window >= ep_to)
            values = torch.stack(rows[key])[window.clamp(ep_from, ep_to - 1) - ep_from] if key in rows else None
            for i, item in enumerate(items):
                item[f"{key}_is_pad"] = pad[i]
                if values is not None:
                    item[key] = values[i]
        shown = torch.stack(rows["timestamp"]).tolist()  # the one frame each item shows
        for first in range(0, len(items), rows_per_decode):  # each camera's frames in runs of consecutive rows
            run = range(first, min(first + rows_per_decode, len(items)))
            wanted = sorted({shown[i] for i in run})
            position = {t: j for j, t in enumerate(wanted)}
            for key in meta.video_keys:
                offset = ep[f"videos/{key}/from_timestamp"]
                frames = decode_video_frames(
                    reader.root / meta.get_video_file_path(ep_idx, key),
                    [offset + t for t in wanted],
                    reader._tolerance_s,
                    reader._video_backend,
                    return_uint8=reader._return_uint8,
                )
                for i in run:
                    items[i][key] = frames[position[shown[i]]]
            for i in run:
                item, items[i] = items[i], None  # handed over: its decoded frames are the caller's to keep or drop
                item["task"] = meta.tasks.iloc[item["task_index"].item()].name
                yield start + i, item
        start = stop
