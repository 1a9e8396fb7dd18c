"""Latent alignment for human/robot co-training: DTW pairing, Sinkhorn OT, MMD.

``AlignmentLoss(name, ...)`` is what the policy uses: it picks one routine from one table
(``ALIGNMENTS`` lists the names); the functions below are its parts, usable on their own.
"""

from lerobot_egobridge.alignment.costs import pairwise_mse, squared_distances
from lerobot_egobridge.alignment.diagnostics import latent_w2, pair_agreement, scale_free_latent_w2
from lerobot_egobridge.alignment.dtw import pairwise_dtw, sakoe_chiba_band
from lerobot_egobridge.alignment.losses import (
    ALIGNMENTS,
    PAIRINGS,
    AlignmentLoss,
    AlignmentResult,
    find_pseudo_pairs,
    joint_ot_loss,
    median_bandwidth,
    mmd_loss,
    ot_loss,
)
from lerobot_egobridge.alignment.sinkhorn import blur_to_epsilon, sinkhorn_plan

__all__ = [
    "ALIGNMENTS",
    "PAIRINGS",
    "AlignmentLoss",
    "AlignmentResult",
    "blur_to_epsilon",
    "find_pseudo_pairs",
    "joint_ot_loss",
    "latent_w2",
    "median_bandwidth",
    "mmd_loss",
    "ot_loss",
    "pair_agreement",
    "pairwise_dtw",
    "pairwise_mse",
    "sakoe_chiba_band",
    "scale_free_latent_w2",
    "sinkhorn_plan",
    "squared_distances",
]
