"""Domain-alignment losses on shared-encoder latents: joint OT, standard OT, MMD.

``joint_ot_loss`` is EgoBridge (Algorithm 1, lines 6-20); ``ot_loss`` and ``mmd_loss``
are the paper's Sim PushT baselines (marginal OT and Gaussian MMD).

Scale: the OT losses use GeomLoss's p=2 ground cost |x - y|^2 / 2, so a weight set for
``geomloss.SamplesLoss("sinkhorn", p=2)`` (the paper's alpha) means the same here. Plans are
computed on |x - y|^2 with ``epsilon = blur_to_epsilon(blur)``, which is the same plan.

Gradients of the OT losses: the loss is sum_ij T_ij C~_ij / 2 with T the entropic plan of
C~ computed without autograd. By the envelope theorem the derivative of the entropic
OT value min_T <T, C> - eps H(T) with respect to C is T* itself, so holding T fixed in
backward gives that value's gradient; it reaches the latents only through C~.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

from lerobot_egobridge.alignment.costs import pairwise_mse, squared_distances
from lerobot_egobridge.alignment.dtw import pairwise_dtw
from lerobot_egobridge.alignment.sinkhorn import blur_to_epsilon, sinkhorn_plan

PAIRINGS = ("dtw", "mse")


@dataclass
class AlignmentResult:
    """Outcome of an alignment loss, with what the training log shows about it."""

    loss: Tensor  # scalar, differentiable w.r.t. the latents
    plan: Tensor | None = None  # (n, m) transport plan, OT losses only
    pseudo_pairs: Tensor | None = None  # (m,) long: human index i*(j) per robot j


def _flatten_latents(z_h: Tensor, z_r: Tensor) -> tuple[Tensor, Tensor]:
    """(B, ...) latents as (B, features): token latents (B, M, d) become (B, M*d)."""
    if z_h.dim() < 2 or z_r.dim() < 2:
        raise ValueError(f"latents need a batch dim and features, got {tuple(z_h.shape)} and {tuple(z_r.shape)}")
    if z_h.shape[1:] != z_r.shape[1:]:
        raise ValueError(f"human and robot latent shapes differ: {tuple(z_h.shape[1:])} vs {tuple(z_r.shape[1:])}")
    return z_h.flatten(1), z_r.flatten(1)


@torch.no_grad()
def find_pseudo_pairs(a_h: Tensor, a_r: Tensor, pairing: str = "dtw", window: int | None = None) -> Tensor:
    """i*(j) = argmin_i A_ij for each robot chunk j, A the DTW (or MSE) action cost."""
    if pairing == "dtw":
        cost = pairwise_dtw(a_h, a_r, window=window)
    elif pairing == "mse":
        cost = pairwise_mse(a_h, a_r)
    else:
        raise ValueError(f"pairing must be one of {PAIRINGS}, got {pairing!r}")
    return cost.argmin(dim=0)


def joint_ot_loss(
    z_h: Tensor,
    z_r: Tensor,
    a_h: Tensor,
    a_r: Tensor,
    *,
    discount: float,
    epsilon: float,
    pairing: str = "dtw",
    window: int | None = None,
) -> AlignmentResult:
    """EgoBridge joint OT loss sum_ij T_ij C~_ij / 2 on n human and m robot samples.

    a_h (n, T1, D) and a_r (m, T2, D) are ground-truth action chunks in a shared
    space (the caller picks and normalises the dims). C~ is ||z_h_i - z_r_j||^2, times
    ``discount`` (lambda, 0 < lambda <= 1) on the pseudo-pairs (i*(j), j); T is the
    Sinkhorn plan of C~ at absolute ``epsilon`` (see ``blur_to_epsilon``).
    """
    if not 0.0 < discount <= 1.0:
        raise ValueError(f"discount must be in (0, 1], got {discount}")
    zh, zr = _flatten_latents(z_h, z_r)
    if a_h.shape[0] != zh.shape[0] or a_r.shape[0] != zr.shape[0]:
        raise ValueError(
            f"batch sizes of latents and actions differ: human {zh.shape[0]} vs {a_h.shape[0]}, "
            f"robot {zr.shape[0]} vs {a_r.shape[0]}"
        )
    pairs = find_pseudo_pairs(a_h, a_r, pairing=pairing, window=window)
    dist = squared_distances(zh, zr)
    weight = torch.ones_like(dist)
    weight[pairs, torch.arange(zr.shape[0], device=dist.device)] = discount
    shaped = dist * weight
    plan = sinkhorn_plan(shaped.detach(), epsilon)
    return AlignmentResult(loss=0.5 * (plan * shaped).sum(), plan=plan, pseudo_pairs=pairs)


def ot_loss(z_h: Tensor, z_r: Tensor, *, epsilon: float) -> AlignmentResult:
    """Standard (marginal) OT baseline: joint OT without pairing, C = D."""
    zh, zr = _flatten_latents(z_h, z_r)
    dist = squared_distances(zh, zr)
    plan = sinkhorn_plan(dist.detach(), epsilon)
    return AlignmentResult(loss=0.5 * (plan * dist).sum(), plan=plan)


@torch.no_grad()
def median_bandwidth(z_h: Tensor, z_r: Tensor) -> Tensor:
    """Median heuristic: median Euclidean distance over distinct pooled pairs.

    Floored at float eps so that a degenerate batch (all latents equal) gives a finite
    kernel (and MMD 0) instead of 0/0.
    """
    pooled = torch.cat([z_h, z_r])
    dist = squared_distances(pooled, pooled).sqrt()
    upper = torch.triu_indices(len(pooled), len(pooled), offset=1, device=pooled.device)
    return dist[upper[0], upper[1]].median().clamp_min(torch.finfo(dist.dtype).eps)


def mmd_loss(z_h: Tensor, z_r: Tensor, *, sigma: float | None = None) -> AlignmentResult:
    """Biased MMD^2 with a Gaussian kernel exp(-|x - y|^2 / (2 sigma^2)) (paper eq.).

    mean k(h, h') + mean k(r, r') - 2 mean k(h, r), all means over every pair,
    diagonal included (the biased V-statistic of the paper's formula, always >= 0).
    ``sigma=None`` uses :func:`median_bandwidth` on the detached pooled batch.
    """
    zh, zr = _flatten_latents(z_h, z_r)
    if sigma is None:
        bandwidth = median_bandwidth(zh.detach(), zr.detach())
    elif sigma > 0:
        bandwidth = torch.tensor(sigma, dtype=zh.dtype, device=zh.device)
    else:
        raise ValueError(f"sigma must be > 0, got {sigma}")
    scale = -0.5 / bandwidth.pow(2)
    k_hh = (squared_distances(zh, zh) * scale).exp().mean()
    k_rr = (squared_distances(zr, zr) * scale).exp().mean()
    k_hr = (squared_distances(zh, zr) * scale).exp().mean()
    return AlignmentResult(loss=k_hh + k_rr - 2.0 * k_hr)


@dataclass(frozen=True)
class AlignmentLoss:
    """The alignment term of the objective, chosen once by name (as GeomLoss's ``SamplesLoss``
    picks its routine): ``joint_ot`` (EgoBridge), ``ot`` (Standard OT), ``mmd``, or ``none``
    (plain co-training, no term). Calling it returns an :class:`AlignmentResult`, or None for
    ``none``.

    alpha: weight of the OT losses in the objective; mmd_weight: weight of MMD (the paper's
    baselines appendix gives MMD its own lambda_MMD = 1.0); ``weight`` is the one that applies.
    discount: lambda on the pseudo-pair costs (joint_ot). blur: GeomLoss-style blur of the OT
    losses (epsilon = ``blur_to_epsilon(blur)``). pairing / window: how pseudo-pairs are found
    (joint_ot). mmd_sigma: RBF bandwidth, None = median heuristic (mmd).
    """

    name: str = "joint_ot"
    alpha: float = 0.7
    mmd_weight: float = 1.0
    discount: float = 0.1
    blur: float = 0.05
    pairing: str = "dtw"
    window: int | None = None
    mmd_sigma: float | None = None

    def __post_init__(self) -> None:
        if self.name not in ALIGNMENTS:
            raise ValueError(f"alignment must be one of {', '.join(ALIGNMENTS)}, got {self.name!r}")
        if self.pairing not in PAIRINGS:
            raise ValueError(f"pairing must be one of {', '.join(PAIRINGS)}, got {self.pairing!r}")

    @property
    def weight(self) -> float:
        """The weight of this loss in the objective (0 for ``none``)."""
        return getattr(self, _ROUTINES[self.name][1]) if _ROUTINES[self.name] else 0.0

    def __call__(self, z_h: Tensor, z_r: Tensor, a_h: Tensor, a_r: Tensor) -> AlignmentResult | None:
        """z_h (n, ...), z_r (m, ...) latents; a_h, a_r their action chunks in a shared space."""
        routine = _ROUTINES[self.name]
        return None if routine is None else routine[0](self, z_h, z_r, a_h, a_r)


def _joint_ot(loss: AlignmentLoss, z_h: Tensor, z_r: Tensor, a_h: Tensor, a_r: Tensor) -> AlignmentResult:
    epsilon = blur_to_epsilon(loss.blur)
    return joint_ot_loss(
        z_h, z_r, a_h, a_r, discount=loss.discount, epsilon=epsilon, pairing=loss.pairing, window=loss.window
    )


def _ot(loss: AlignmentLoss, z_h: Tensor, z_r: Tensor, a_h: Tensor, a_r: Tensor) -> AlignmentResult:
    return ot_loss(z_h, z_r, epsilon=blur_to_epsilon(loss.blur))


def _mmd(loss: AlignmentLoss, z_h: Tensor, z_r: Tensor, a_h: Tensor, a_r: Tensor) -> AlignmentResult:
    return mmd_loss(z_h, z_r, sigma=loss.mmd_sigma)


# The one table from a config name to its routine and the name of its weight.
_ROUTINES: dict[str, tuple[Callable[..., AlignmentResult], str] | None] = {
    "joint_ot": (_joint_ot, "alpha"),
    "ot": (_ot, "alpha"),
    "mmd": (_mmd, "mmd_weight"),
    "none": None,
}
ALIGNMENTS: tuple[str, ...] = tuple(_ROUTINES)
