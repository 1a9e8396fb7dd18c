"""Exponential moving average of the network weights (paper, sim: "EMA power 0.75").

The decay follows the warm-up schedule of diffusers' ``EMAModel`` with ``inv_gamma=1``:
decay_t = min(1 - (1 + t) ** -power, max_decay), so early steps track the weights closely and the
average lengthens as training goes on. The average lives in a frozen copy of the network that is
saved with the checkpoint and used for acting.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


class EMA(nn.Module):
    def __init__(self, model: nn.Module, power: float, max_decay: float = 0.9999):
        super().__init__()
        self.power, self.max_decay = power, max_decay
        self.average = copy.deepcopy(model).requires_grad_(False).eval()
        self.register_buffer("step", torch.zeros((), dtype=torch.long))

    def decay(self) -> float:
        return min(1.0 - (1.0 + float(self.step)) ** -self.power, self.max_decay)

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        d = self.decay()
        for avg, p in zip(self.average.parameters(), model.parameters(), strict=True):
            avg.lerp_(p.detach(), 1.0 - d)
        for avg, b in zip(self.average.buffers(), model.buffers(), strict=True):
            avg.copy_(b)
        self.step += 1
