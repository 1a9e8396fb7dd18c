"""Batched DTW and MSE pairing costs against plain per-pair references."""

from __future__ import annotations

from fractions import Fraction

import pytest
import torch

from lerobot_egobridge.alignment import pairwise_dtw, pairwise_mse, sakoe_chiba_band


def in_band_reference(i: int, j: int, t1: int, t2: int, window: int) -> bool:
    """The documented band rule, evaluated in exact fractions along the longer axis."""
    if min(t1, t2) == 1:
        return True
    if t2 >= t1:
        slope = Fraction(t2 - 1, t1 - 1)
        distance = abs(j - i * slope)
    else:
        slope = Fraction(t1 - 1, t2 - 1)
        distance = abs(i - j * slope)
    return distance <= max(Fraction(window), slope / 2)


def dtw_reference(x: torch.Tensor, y: torch.Tensor, window: int | None) -> float:
    """Textbook O(T1 T2) DTW recursion on Python floats, one pair at a time."""
    t1, t2 = len(x), len(y)
    xs, ys = x.tolist(), y.tolist()
    inf = float("inf")
    acc = [[inf] * (t2 + 1) for _ in range(t1 + 1)]
    acc[0][0] = 0.0
    for i in range(1, t1 + 1):
        for j in range(1, t2 + 1):
            if window is not None and not in_band_reference(i - 1, j - 1, t1, t2, window):
                continue
            local = sum((a - b) ** 2 for a, b in zip(xs[i - 1], ys[j - 1]))
            acc[i][j] = local + min(acc[i - 1][j], acc[i][j - 1], acc[i - 1][j - 1])
    return acc[t1][t2]


@pytest.mark.parametrize("t1,t2", [(6, 6), (7, 4), (4, 9), (1, 5), (5, 1), (3, 8)])
@pytest.mark.parametrize("window", [None, 0, 1, 3])
def test_dtw_matches_reference(t1: int, t2: int, window: int | None) -> None:
    gen = torch.Generator().manual_seed(t1 * 100 + t2)
    for d in (1, 2, 5):
        x = torch.randn(3, t1, d, generator=gen, dtype=torch.float64)
        y = torch.randn(2, t2, d, generator=gen, dtype=torch.float64)
        got = pairwise_dtw(x, y, window=window)
        want = [[dtw_reference(x[a], y[b], window) for b in range(2)] for a in range(3)]
        want = torch.tensor(want, dtype=torch.float64)
        assert got.shape == (3, 2) and got.dtype == torch.float64
        torch.testing.assert_close(got, want, rtol=1e-12, atol=1e-12)


def test_band_mask_is_documented_rule() -> None:
    for t1, t2 in [(5, 5), (4, 11), (11, 4), (2, 9), (9, 2), (1, 3), (7, 8)]:
        for window in (0, 1, 2, 5):
            mask = sakoe_chiba_band(t1, t2, window)
            want = [[in_band_reference(i, j, t1, t2, window) for j in range(t2)] for i in range(t1)]
            assert mask.tolist() == want, (t1, t2, window)


def test_band_always_reaches_end_cell() -> None:
    gen = torch.Generator().manual_seed(0)
    for t1 in range(1, 12):
        for t2 in range(1, 12):
            x = torch.randn(1, t1, 2, generator=gen)
            y = torch.randn(1, t2, 2, generator=gen)
            assert torch.isfinite(pairwise_dtw(x, y, window=0)).all(), (t1, t2)


def test_dtw_float32_long_sequence_matches_reference() -> None:
    gen = torch.Generator().manual_seed(1)
    x = torch.randn(2, 40, 3, generator=gen)
    y = torch.randn(1, 33, 3, generator=gen)
    got = pairwise_dtw(x, y, window=4)
    want = torch.tensor([[dtw_reference(x[a], y[0], 4)] for a in range(2)])
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-4)


def test_dtw_zero_for_time_stretched_copy() -> None:
    gen = torch.Generator().manual_seed(2)
    x = torch.randn(4, 10, 3, generator=gen)
    stretched = x.repeat_interleave(2, dim=1)  # every frame shown twice: half speed
    cost = pairwise_dtw(x, stretched)
    assert torch.equal(cost.diagonal(), torch.zeros(4))
    off_diagonal = cost[~torch.eye(4, dtype=torch.bool)]
    assert (off_diagonal > 1.0).all()
    # The scaled band follows the slope, so even window=0 keeps the stretched path.
    assert torch.equal(pairwise_dtw(x, stretched, window=0).diagonal(), torch.zeros(4))
    # MSE cannot compare chunks of different length at all.
    with pytest.raises(ValueError):
        pairwise_mse(x, stretched)


@pytest.mark.parametrize("window", [None, 2])
def test_dtw_symmetric_for_equal_lengths(window: int | None) -> None:
    gen = torch.Generator().manual_seed(3)
    x = torch.randn(5, 12, 2, generator=gen, dtype=torch.float64)
    y = torch.randn(4, 12, 2, generator=gen, dtype=torch.float64)
    torch.testing.assert_close(pairwise_dtw(x, y, window), pairwise_dtw(y, x, window).T)


def test_no_band_equals_wide_band_and_band_only_adds_cost() -> None:
    gen = torch.Generator().manual_seed(4)
    x = torch.randn(3, 9, 2, generator=gen, dtype=torch.float64)
    y = torch.randn(3, 13, 2, generator=gen, dtype=torch.float64)
    free = pairwise_dtw(x, y)
    torch.testing.assert_close(pairwise_dtw(x, y, window=13), free, rtol=0, atol=0)
    torch.testing.assert_close(pairwise_dtw(x, y, window=50), free, rtol=0, atol=0)
    narrow = pairwise_dtw(x, y, window=0)
    assert (narrow >= free).all() and (narrow > free).any()


def test_dtw_not_differentiated_and_validates() -> None:
    x = torch.randn(2, 5, 3, requires_grad=True)
    assert not pairwise_dtw(x, torch.randn(2, 5, 3)).requires_grad
    with pytest.raises(ValueError):
        pairwise_dtw(torch.randn(2, 5, 3), torch.randn(2, 5, 2))
    with pytest.raises(ValueError):
        pairwise_dtw(torch.randn(5, 3), torch.randn(2, 5, 3))
    with pytest.raises(ValueError):
        pairwise_dtw(torch.randn(2, 5, 3), torch.randn(2, 5, 3), window=-1)


def test_mse_matches_loop_reference() -> None:
    gen = torch.Generator().manual_seed(5)
    x = torch.randn(3, 6, 4, generator=gen, dtype=torch.float64)
    y = torch.randn(5, 6, 4, generator=gen, dtype=torch.float64)
    flat_x, flat_y = x.flatten(1).tolist(), y.flatten(1).tolist()
    want = [[sum((a - b) ** 2 for a, b in zip(p, q)) / 24 for q in flat_y] for p in flat_x]
    want = torch.tensor(want, dtype=torch.float64)
    torch.testing.assert_close(pairwise_mse(x, y), want)
