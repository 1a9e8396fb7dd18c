"""ACT's temporal ensembling: predict a chunk at every step and act with a weighted mean of every
prediction made so far for this step, so a policy trained on chunks acts smoothly without
committing to one open-loop chunk (ACT, Zhao et al. 2023, section "Action Chunking and Temporal
Ensembling"; LeRobot's ACT offers it as ``temporal_ensemble_coeff``).

The prediction made i chunks ago for this step gets weight exp(-coeff * (n - 1 - i)) among the n
predictions that cover it, i.e. the oldest gets weight 1 and each newer one exp(-coeff) times the
one before, as in ACT: coeff > 0 trusts older plans more, 0 is a plain mean.
"""

from __future__ import annotations

import torch
from torch import Tensor


class TemporalEnsemble:
    """Running weighted means over the next ``chunk_size`` steps, fed one chunk per step."""

    def __init__(self, coeff: float, chunk_size: int):
        if coeff < 0:
            raise ValueError(f"temporal ensembling coefficient must be >= 0, got {coeff}")
        self.weights = torch.exp(-coeff * torch.arange(chunk_size, dtype=torch.float64))
        self.chunk_size = chunk_size
        self.reset()

    def reset(self) -> None:
        self._sum: Tensor | None = None  # (B, k, d) weighted sum of predictions for steps t .. t + k - 1
        self._weight: Tensor | None = None  # (k,) total weight of those predictions
        self._count: Tensor | None = None  # (k,) how many predictions cover each of those steps

    def __call__(self, chunk: Tensor) -> Tensor:
        """Add the chunk predicted now (B, k, d) and return the action for this step (B, d)."""
        if chunk.shape[1] != self.chunk_size:
            raise ValueError(f"expected a chunk of {self.chunk_size} steps, got {tuple(chunk.shape)}")
        k = self.chunk_size
        if self._sum is None:
            self._sum = torch.zeros(chunk.shape, dtype=torch.float64, device=chunk.device)
            self._weight = torch.zeros(k, dtype=torch.float64, device=chunk.device)
            self._count = torch.zeros(k, dtype=torch.long)
        w = self.weights[self._count].to(chunk.device)  # the n-th prediction of a step gets weights[n]
        self._sum += w[None, :, None] * chunk.to(torch.float64)
        self._weight += w
        self._count += 1
        action = (self._sum[:, 0] / self._weight[0]).to(chunk.dtype)
        # Step t is done: slide the window one step on; the new last step has no prediction yet.
        self._sum = torch.cat([self._sum[:, 1:], torch.zeros_like(self._sum[:, :1])], dim=1)
        self._weight = torch.cat([self._weight[1:], self._weight.new_zeros(1)])
        self._count = torch.cat([self._count[1:], self._count.new_zeros(1)])
        return action
