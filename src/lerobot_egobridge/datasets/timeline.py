"""Recordings onto a fixed-rate grid: bracketing a query time between samples (with a gap limit),
and contiguous runs of usable ticks — converters split a recording into episodes where data is
missing instead of bridging the hole."""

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


def bracket(
    times_ns: np.ndarray, query_ns: np.ndarray, max_gap_ns: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each query: lower/upper sample index, weight of the upper one, and validity.

    Valid when the query hits a sample exactly, or falls strictly between two samples
    whose spacing is at most ``max_gap_ns``. Outside the sampled range is never valid.
    """
    query_ns = np.asarray(query_ns, dtype=np.int64)
    n = times_ns.shape[0]
    hi = np.searchsorted(times_ns, query_ns, side="left")
    exact = (hi < n) & (times_ns[np.minimum(hi, n - 1)] == query_ns)
    lo = np.clip(hi - 1, 0, n - 1)
    hi_c = np.clip(hi, 0, n - 1)
    inside = (hi > 0) & (hi < n)
    gap = times_ns[hi_c] - times_ns[lo]
    span = np.where(gap > 0, gap, 1)
    weight = np.where(exact, 1.0, (query_ns - times_ns[lo]) / span)
    lo = np.where(exact, hi_c, lo)
    valid = exact | (inside & (gap <= max_gap_ns))
    return lo, hi_c, weight, valid
