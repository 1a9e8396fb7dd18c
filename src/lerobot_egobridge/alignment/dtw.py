"""Batched dynamic time warping between every human and every robot action chunk.

EgoBridge pairs each robot sample with the human sample whose action chunk is
closest under DTW (paper, "Designing OT Cost Function"). The pairing runs on every
training step for a full Bx x By grid, so the recursion is evaluated on all pairs at
once: cells on one anti-diagonal t1 + t2 = k depend only on the two previous
anti-diagonals, which gives T1 + T2 - 1 sequential tensor steps of width T1 x Bx x By
instead of Bx * By * T1 * T2 Python steps.
"""

from __future__ import annotations

import torch
from torch import Tensor


def _check_sequences(x: Tensor, y: Tensor) -> None:
    if x.dim() != 3 or y.dim() != 3:
        raise ValueError(f"expected (B, T, D) tensors, got shapes {tuple(x.shape)} and {tuple(y.shape)}")
    if x.shape[2] != y.shape[2]:
        raise ValueError(f"feature dims differ: {x.shape[2]} vs {y.shape[2]}")
    if x.shape[1] == 0 or y.shape[1] == 0:
        raise ValueError("sequences must have at least one step")


def sakoe_chiba_band(t1: int, t2: int, window: int, device: torch.device | None = None) -> Tensor:
    """Boolean (t1, t2) mask of the cells a warping path may visit.

    The band follows the straight line from (0, 0) to (t1-1, t2-1). A cell (i, j) is
    inside when its distance from that line, measured along the longer sequence's
    axis, is at most ``r = max(window, s / 2)`` with ``s = (L - 1) / (S - 1)`` the
    line's slope (L, S the longer and shorter lengths). For t1 == t2 this is the
    classic ``|i - j| <= window``; the floor ``s / 2`` is the narrowest radius that
    keeps consecutive rows of the band touching, so the end cell is always reachable
    (window=0 on unequal lengths gives the thinnest connected band). Evaluated in
    integers: ``2 |j (t1-1) - i (t2-1)| <= max(2 window (S-1), L-1)``.
    """
    if window < 0:
        raise ValueError(f"window must be >= 0, got {window}")
    longer, shorter = max(t1, t2), min(t1, t2)
    i = torch.arange(t1, device=device).unsqueeze(1)
    j = torch.arange(t2, device=device).unsqueeze(0)
    offset = 2 * (j * (t1 - 1) - i * (t2 - 1)).abs()
    return offset <= max(2 * window * (shorter - 1), longer - 1)


def _local_costs(x: Tensor, y: Tensor) -> Tensor:
    """(T1, Bx, T2, By) squared Euclidean distances between all frames of x and y.

    ``cdist`` without the matrix-product shortcut sums exact squared differences, so
    identical frames cost exactly 0 and the pairing is not perturbed by the
    cancellation of the |x|^2 + |y|^2 - 2xy form.
    """
    t1, t2 = x.shape[1], y.shape[1]
    xt = x.transpose(0, 1).reshape(t1 * x.shape[0], -1)
    yt = y.transpose(0, 1).reshape(t2 * y.shape[0], -1)
    dist = torch.cdist(xt, yt, compute_mode="donot_use_mm_for_euclid_dist")
    return dist.square_().view(t1, x.shape[0], t2, y.shape[0])


def _band_by_diagonal(t1: int, t2: int, window: int, device: torch.device) -> Tensor:
    """(t1 + t2 - 1, t1) mask: is cell (i, k - i) of anti-diagonal k inside the band."""
    band = sakoe_chiba_band(t1, t2, window, device)
    k = torch.arange(t1 + t2 - 1, device=device).unsqueeze(1)
    i = torch.arange(t1, device=device).unsqueeze(0)
    return band[i.expand_as(k - i), (k - i).clamp(0, t2 - 1)]


@torch.no_grad()
def pairwise_dtw(x: Tensor, y: Tensor, window: int | None = None) -> Tensor:
    """DTW cost between every x[i] and every y[j], shape (Bx, By).

    The cost is the sum of squared Euclidean frame distances along the cheapest
    monotone path from (0, 0) to (T1-1, T2-1) with steps (1,0), (0,1), (1,1); no square
    root is taken. ``window`` restricts paths to the Sakoe-Chiba band of
    :func:`sakoe_chiba_band` (None: unconstrained). Runs under ``no_grad``: DTW only
    chooses pseudo-pairs from ground-truth actions, it is never differentiated.
    """
    _check_sequences(x, y)
    if not x.is_floating_point():
        x = x.float()
    y = y.to(dtype=x.dtype, device=x.device)
    bx, t1, _ = x.shape
    by, t2, _ = y.shape
    local = _local_costs(x, y)
    s_i, s_bx, s_j, s_by = local.stride()
    in_band = None if window is None else _band_by_diagonal(t1, t2, window, x.device)

    inf = float("inf")
    # Buffers hold R on one anti-diagonal, indexed by row i + 1; row 0 is a permanent
    # +inf guard so that buf[lo:hi+1] reads row i - 1. Cells never written stay +inf,
    # and the rows lo..hi read on diagonal k were all written on diagonals k-1, k-2
    # (lo grows and hi = min(k, T1-1) by at most one per diagonal).
    older = torch.full((t1 + 1, bx, by), inf, dtype=x.dtype, device=x.device)
    prev = torch.full_like(older, inf)
    cur = torch.full_like(older, inf)
    prev[1] = local[0, :, 0, :]
    for k in range(1, t1 + t2 - 1):
        lo, hi = max(0, k - t2 + 1), min(k, t1 - 1)
        # (i, j-1) is prev[i]; (i-1, j) is prev[i-1]; (i-1, j-1) is older[i-1].
        step = torch.minimum(prev[lo + 1 : hi + 2], prev[lo : hi + 1])
        torch.minimum(step, older[lo : hi + 1], out=step)
        # Cells (i, k - i) for lo <= i <= hi, as a strided view of local (no copy).
        cells = local.as_strided((hi - lo + 1, bx, by), (s_i - s_j, s_bx, s_by), lo * s_i + (k - lo) * s_j)
        step.add_(cells)
        if in_band is not None:
            step.masked_fill_(~in_band[k, lo : hi + 1, None, None], inf)
        cur[lo + 1 : hi + 2] = step
        older, prev, cur = prev, cur, older
    return prev[t1].clone()
