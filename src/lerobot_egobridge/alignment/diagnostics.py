"""Alignment diagnostics for the training log (paper Fig. t-SNE: mean latent W2).

They let a user watch alignment happen: the latent W2 distance between the human and
robot batches should fall, and the plan should come to follow the DTW pseudo-pairs.
"""

from __future__ import annotations

import torch
from torch import Tensor

from lerobot_egobridge.alignment.costs import squared_distances
from lerobot_egobridge.alignment.sinkhorn import sinkhorn_plan

# Epsilon of the W2 estimate, relative to the largest squared distance in the batch.
# The entropic bias of <T, D> is at most about eps * log(n * m), i.e. under 1% of
# max(D) for batches of 32 against 32 at this setting.
W2_RELATIVE_EPSILON = 1e-3
# A logged number needs 3-4 digits, not 1e-5 marginals: at L1 marginal error 1e-3 the
# estimate agrees with the tol=1e-5 plan to ~5 digits in a tenth of the iterations.
W2_MARGINAL_TOL = 1e-3


@torch.no_grad()
def latent_w2(z_h: Tensor, z_r: Tensor) -> Tensor:
    """Scalar W2 distance estimate sqrt(<T, D>) between the human and robot latents.

    D is the unshaped squared distance (no pseudo-pair discount, so the number is
    comparable across methods); T its Sinkhorn plan at epsilon
    ``W2_RELATIVE_EPSILON * max(D)``, solved to ``W2_MARGINAL_TOL``. Latents of
    shape (B, ...) are flattened.
    """
    zh, zr = z_h.flatten(1), z_r.flatten(1)
    dist = squared_distances(zh, zr)
    scale = float(dist.max())
    if scale == 0.0:
        return dist.new_zeros(())
    plan = sinkhorn_plan(dist, W2_RELATIVE_EPSILON * scale, tol=W2_MARGINAL_TOL)
    return (plan * dist).sum().sqrt()


@torch.no_grad()
def pair_agreement(plan: Tensor, pseudo_pairs: Tensor) -> float:
    """Share of robot samples j whose heaviest plan entry argmax_i T_ij is i*(j)."""
    if plan.dim() != 2 or pseudo_pairs.shape != (plan.shape[1],):
        raise ValueError(
            f"plan (n, m) and pseudo_pairs (m,) expected, got {tuple(plan.shape)}, {tuple(pseudo_pairs.shape)}"
        )
    return float((plan.argmax(dim=0) == pseudo_pairs.to(plan.device)).float().mean())


@torch.no_grad()
def scale_free_latent_w2(z_h: Tensor, z_r: Tensor) -> Tensor:
    """:func:`latent_w2` of the latents standardised by their pooled per-dimension mean and std.

    Raw W2 falls when every latent merely shrinks (the trunk ends in a LayerNorm with a learnable
    scale); this one does not change when both sets are scaled alike, so it only falls when the
    two sets come together relative to their spread.
    """
    zh, zr = z_h.flatten(1), z_r.flatten(1)
    pooled = torch.cat([zh, zr])
    mean, std = pooled.mean(0), pooled.std(0, unbiased=False).clamp_min(1e-12)
    return latent_w2((zh - mean) / std, (zr - mean) / std)
