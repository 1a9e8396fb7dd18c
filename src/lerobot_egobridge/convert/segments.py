"""Contiguous runs of usable samples: converters split a recording into episodes where
data is missing instead of bridging the hole."""

from __future__ import annotations

import numpy as np


def runs(mask: np.ndarray, labels: np.ndarray | None = None) -> list[tuple[int, int]]:
    """[start, stop) runs where ``mask`` holds and ``labels`` (if given) stays constant."""
    labels = np.zeros(len(mask), dtype=np.int64) if labels is None else labels
    out, start = [], None
    for i in range(len(mask) + 1):
        keep = i < len(mask) and bool(mask[i]) and (start is None or labels[i] == labels[start])
        if start is not None and not keep:
            out.append((start, i))
            start = None
        if i < len(mask) and mask[i] and start is None:
            start = i
    return out
