"""Masked behaviour-cloning losses of the paper (table hyperparam_real)."""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor


def _masked_mean(per_step: Tensor, valid: Tensor) -> Tensor:
    """Mean of (B, k) per-step losses over valid steps; 0 when nothing is valid."""
    valid = valid.to(per_step.dtype)
    return (per_step * valid).sum() / valid.sum().clamp(min=1.0)


def robot_bc_loss(pred: Tensor, target: Tensor, is_pad: Tensor | None, layout: str) -> Tensor:
    """Robot loss on (B, k, d_a) chunks.

    ``arms``: per 7-d arm block [xyz, euler, gripper]: SmoothL1(xyz) + SmoothL1(gripper) +
    0.5 * MSE(euler), each a mean over its own dims. ``plain``: SmoothL1 over all dims.
    """
    valid = ~is_pad if is_pad is not None else pred.new_ones(pred.shape[:2], dtype=bool)
    if layout == "plain":
        return _masked_mean(F.smooth_l1_loss(pred, target, reduction="none").mean(-1), valid)
    arms_pred = pred.unflatten(-1, (-1, 7))
    arms_target = target.unflatten(-1, (-1, 7))
    xyz = F.smooth_l1_loss(arms_pred[..., :3], arms_target[..., :3], reduction="none").mean((-1, -2))
    euler = F.mse_loss(arms_pred[..., 3:6], arms_target[..., 3:6], reduction="none").mean((-1, -2))
    grip = F.smooth_l1_loss(arms_pred[..., 6], arms_target[..., 6], reduction="none").mean(-1)
    return _masked_mean(xyz, valid) + _masked_mean(grip, valid) + 0.5 * _masked_mean(euler, valid)


def human_bc_loss(pred_on_human_dims: Tensor, target: Tensor, is_pad: Tensor | None) -> Tensor:
    """Human loss: SmoothL1 on the xyz dims the human recorded, masked where the hand was missing."""
    valid = ~is_pad if is_pad is not None else target.new_ones(target.shape[:2], dtype=bool)
    per_step = F.smooth_l1_loss(pred_on_human_dims, target, reduction="none").mean(-1)
    return _masked_mean(per_step, valid)
