"""Numbers that say whether two latent sets are aligned (the paper's hypothesis H3).

Each is a plain function of two point clouds, so tests can check them against cases with a
known answer; :mod:`lerobot_egobridge.analysis.report` computes them on a checkpoint's latents.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from lerobot_egobridge.alignment import find_pseudo_pairs


def exact_w2(x: np.ndarray, y: np.ndarray) -> float:
    """W2 between two equal-size empirical measures, exactly: the optimal assignment's RMS distance.

    With n = m uniform weights an optimal plan is a permutation (Birkhoff), so the Hungarian
    algorithm gives the exact value: 0 for a set against itself, |t| against its translate by t.
    """
    x, y = np.asarray(x, np.float64).reshape(len(x), -1), np.asarray(y, np.float64).reshape(len(y), -1)
    if len(x) != len(y) or len(x) == 0:
        raise ValueError(f"exact_w2 needs two non-empty sets of one size, got {len(x)} and {len(y)}")
    cost = cdist(x, y, "sqeuclidean")
    rows, cols = linear_sum_assignment(cost)
    return float(np.sqrt(cost[rows, cols].mean()))


def standardize_pooled(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both sets shifted and scaled by the pooled per-dimension mean and std, so that a distance
    between them no longer falls when every latent merely shrinks."""
    x, y = np.asarray(x, np.float64).reshape(len(x), -1), np.asarray(y, np.float64).reshape(len(y), -1)
    pooled = np.concatenate([x, y])
    mean, std = pooled.mean(0), pooled.std(0)
    std = np.where(std > 1e-12, std, 1.0)
    return (x - mean) / std, (y - mean) / std


def scale_free_w2(x: np.ndarray, y: np.ndarray) -> float:
    """:func:`exact_w2` of the pooled-standardised sets: unchanged when both are scaled alike."""
    return exact_w2(*standardize_pooled(x, y))


def knn_mixing(robot: np.ndarray, human: np.ndarray, k: int = 10) -> dict[str, float]:
    """Share of each robot latent's k nearest neighbours (in the pooled, standardised set, itself
    excluded) that are human, against the share expected if the two sets were one distribution.
    ``mixing`` = observed / expected: ~1 mixed, ~0 separated."""
    from sklearn.neighbors import NearestNeighbors

    zr, zh = standardize_pooled(robot, human)
    pooled = np.concatenate([zr, zh])
    is_human = np.r_[np.zeros(len(zr), bool), np.ones(len(zh), bool)]
    k = min(k, len(pooled) - 1)
    _, idx = NearestNeighbors(n_neighbors=k + 1).fit(pooled).kneighbors(zr)
    neighbours = np.array([row[row != i][:k] for i, row in enumerate(idx)])
    observed = float(is_human[neighbours].mean())
    expected = len(zh) / (len(pooled) - 1)
    return {"k": k, "human_share": observed, "expected_share": expected, "mixing": observed / expected}


def pseudo_pair_agreement(
    robot: np.ndarray,
    human: np.ndarray,
    a_r: torch.Tensor,
    a_h: torch.Tensor,
    pairing: str = "dtw",
    window: int | None = None,
) -> dict[str, float]:
    """Share of robot samples whose nearest human latent (pooled-standardised, as the kNN figure)
    is their DTW (or MSE) pseudo-pair, i.e. the human chunk whose motion matches best; ``chance``
    is what random latents would give."""
    pairs = find_pseudo_pairs(a_h, a_r, pairing=pairing, window=window).numpy()
    zr, zh = standardize_pooled(robot, human)
    nearest = cdist(zr, zh, "sqeuclidean").argmin(axis=1)
    return {"agreement": float((nearest == pairs).mean()), "chance": 1.0 / len(zh)}
