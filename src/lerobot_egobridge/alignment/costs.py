"""Pairwise cost matrices between a human batch and a robot batch.

``pairwise_mse`` is the pairing cost of the paper's MSE ablation (DTW's alternative);
``squared_distances`` is the latent cost D_ij = ||z_h_i - z_r_j||^2 of the OT losses.
"""

from __future__ import annotations

import torch
from torch import Tensor


def pairwise_mse(x: Tensor, y: Tensor) -> Tensor:
    """Mean squared error (over time and features) between every x[i] and y[j].

    x is (Bx, T, D), y is (By, T, D); the result is (Bx, By). Unlike DTW it compares
    frames at the same time index only, so both chunks must have the same length.
    """
    if x.dim() != 3 or y.dim() != 3:
        raise ValueError(f"expected (B, T, D) tensors, got shapes {tuple(x.shape)} and {tuple(y.shape)}")
    if x.shape[1:] != y.shape[1:]:
        raise ValueError(f"pairwise_mse needs equal (T, D), got {tuple(x.shape[1:])} and {tuple(y.shape[1:])}")
    diff = x.unsqueeze(1) - y.unsqueeze(0)
    return diff.pow(2).mean(dim=(2, 3))


def squared_distances(x: Tensor, y: Tensor) -> Tensor:
    """Differentiable (n, m) matrix of ||x_i - y_j||^2 for x (n, d), y (m, d).

    Uses the Gram form (memory n*m, not n*m*d, which matters for d in the thousands)
    after centring both sets on their pooled mean: distances are translation
    invariant, and centring removes most of the float cancellation the Gram form has
    for latents with a large common offset. Clamped at 0 against rounding.
    """
    centre = torch.cat([x, y]).mean(dim=0, keepdim=True).detach()  # shift-invariant: no grad needed
    x = x - centre
    y = y - centre
    sq = x.pow(2).sum(1, keepdim=True) + y.pow(2).sum(1).unsqueeze(0) - 2.0 * x @ y.T
    return sq.clamp_min(0.0)
